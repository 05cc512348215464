#!/usr/bin/env bash
# Set up .venv/ (if needed) and run the whole test suite, DDS isolated to loopback with a domain id of its own.
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
cd "$ROOT"
exec python -m pytest -q -p no:cacheprovider --timeout=300 test "$@"
