#!/usr/bin/env bash
# Set up .venv/ (if needed) plus the benchmark-only packages, and run every benchmark in one go (about 10 minutes):
# core throughput (with a numba reference), forward kinematics vs scipy, Jacobian vs finite differences, and the
# nodes at 100 / 500 / 1000 Hz beside an echo node (median of 3 runs of 10 s). Tables go to stdout, JSON to
# benchmarks/results/.
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
cd "$ROOT"
python -m pip install -q --disable-pip-version-check -r requirements-bench.txt
set -x
python benchmarks/bench_core.py
python benchmarks/bench_fk.py
python benchmarks/bench_jacobian.py
python benchmarks/bench_nodes.py --rates 100 500 1000 --duration 10 --repeat 3
