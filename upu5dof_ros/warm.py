"""`python -m upu5dof_ros.warm`: compile (or load) every kernel family that the nodes, the simulator, the planner
and the jog use, into this copy's numba cache, so that no node start, simulator or first planned path pays for
compiling (tens of seconds on a cold cache). scripts/venv.sh runs it for the installed copy; scripts/test.sh for
the checkout's, which the test suite and its subprocesses import."""
from __future__ import annotations

import time

import numpy as np


def main() -> None:
    t0 = time.perf_counter()
    from .config import DYNAMICS_EXAMPLE_NAME, default_params_file, load_settings
    from .core.jog import jog_step
    from .core.planning.plan import plan_path
    from .core.solve import solve_inverse, warm_up
    from .sim import machine
    s = load_settings(default_params_file(DYNAMICS_EXAMPLE_NAME))
    warm_up(s.geometry)
    machine.warm_up(s.geometry, s.mass, s.limits, s.sim, s.home)
    home = np.array(s.home)
    plan_path(s.geometry, s.limits, s.actuator_limits, s.mass, [home, home + [0.02, 0.0, 0.0, 0.0, 0.01]],
              grid_per_segment=4).sample(100.0)
    sol = solve_inverse(s.geometry, home)
    jog_step(s.limits, s.actuator_limits, home, sol.J, sol.actuators, sol.condition, np.zeros(5),
             np.zeros(6), 0.01, s.servo.slowdown_condition)
    print(f"[setup] kernels ready in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
