#!/usr/bin/env bash
# Set up .venv/ (if needed) plus the benchmark-only packages, and run every benchmark in one go (about 20 minutes):
# core throughput (with a numba reference), forward kinematics vs scipy, Jacobian vs finite differences, node
# start-up, the nodes at 1 kHz for 60 s beside echo nodes, and both nodes chained at 500 Hz for 90 s. Tables go to
# stdout, JSON to benchmarks/results/. Check `ps aux --sort=-%cpu` first: a busy neighbour skews every figure.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
cd "$ROOT"
python -m pip install -q --disable-pip-version-check -r requirements-bench.txt
set -x
python benchmarks/bench_core.py
python benchmarks/bench_fk.py
python benchmarks/bench_jacobian.py
python benchmarks/bench_dynamics.py
python benchmarks/bench_sim.py --duration 60
python benchmarks/bench_startup.py
python benchmarks/bench_nodes.py --rates 1000 --duration 60
python benchmarks/bench_nodes.py --chain --rates 500 --duration 90
