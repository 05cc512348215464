#!/usr/bin/env bash
# Set up .venv/ (if needed), lint the code (ruff) and run the whole test suite, DDS isolated to loopback with a
# domain id of its own;
# then the core tests (marker `core`) once more with the kernels interpreted (UPU5DOF_JIT=0), the path a machine
# without numba takes. Extra arguments go to both pytest runs.
# The venv gets the test set (requirements-test.txt) on top of the runtime set: UPU5DOF_TEST_DEPS=1 for venv.sh.
set -euo pipefail
export UPU5DOF_TEST_DEPS=1
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
cd "$ROOT"
# The suite (and the nodes it starts as subprocesses) imports this checkout, whose numba cache is its own: compile it
# first, so that no node in a timed launch test compiles mid-run.
python -m upu5dof_ros.warm >&2
# ... and keep a copy of what the warm-up alone compiled: test_warm_up.py runs the nodes' workload on that copy and
# fails on any file compiled after it (without the copy it compiles a fresh cache itself: two minutes more).
UPU5DOF_WARM_SNAPSHOT="$(mktemp -d)"
export UPU5DOF_WARM_SNAPSHOT
trap 'rm -rf "$UPU5DOF_WARM_SNAPSHOT"' EXIT
cp -r "$(python -c 'from upu5dof_ros.core.kernels.jit import CACHE_DIR; print(CACHE_DIR)')" "$UPU5DOF_WARM_SNAPSHOT/"
echo "[test] lint (ruff.toml)" >&2
python -m ruff check .
echo "[test] whole suite, compiled kernels" >&2
python -m pytest -q -p no:cacheprovider --timeout=300 test "$@"
echo "[test] core tests again, kernels interpreted (UPU5DOF_JIT=0)" >&2
UPU5DOF_JIT=0 python -m pytest -q -p no:cacheprovider --timeout=600 -m core test "$@"
