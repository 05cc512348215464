"""`python -m upu5dof_ros.warm`: compile (or load) every registered kernel signature (core.warm_up.warm_kernels:
each entry point registers the argument types it is called with, next to its definition, kernels.jit.warm_with)
into this copy's numba cache, so that no node start, simulator, planned path or jog pays for compiling (tens of
seconds on a cold cache). scripts/venv.sh runs it for the installed copy; scripts/test.sh for the checkout's, which
the test suite and its subprocesses import. test/test_warm_up.py fails when anything compiles after it."""
from __future__ import annotations

import time


def main() -> None:
    t0 = time.perf_counter()
    from .core.warm_up import warm_kernels
    n = warm_kernels()
    print(f"[setup] kernels ready in {time.perf_counter() - t0:.1f} s ({n} signatures)")


if __name__ == "__main__":
    main()
