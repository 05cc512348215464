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
    from .core.pose import q_to_position_quaternion
    from .core.planning.plan import plan_path
    from .core.solve import solve_inverse
    from .core.warm_up import warm_up
    from .sim import machine
    s = load_settings(default_params_file(DYNAMICS_EXAMPLE_NAME))
    warm_up(s.geometry)
    machine.warm_up(s.geometry, s.mass, s.limits, s.sim, s.home)
    home = np.array(s.home)
    plan_path(s.geometry, s.limits, s.actuator_limits, s.mass, [home, home + [0.02, 0.0, 0.0, 0.0, 0.01]],
              grid_per_segment=4).sample(100.0)
    # what the inverse node and its planner worker run for a target/path (numba compiles one specialisation per
    # argument type: a read-only or differently laid-out array at run time would compile mid-run)
    from .core.clearance import check_for
    from .nodes.inverse.path_worker import PathJob, plan_job
    from .nodes.common.targets import solve_targets, solver_for
    from .core.trajectories import DEMO_PATH, DEMO_PATH_WRENCH
    many = np.tile(DEMO_PATH[::-1], (2, 1))              # more than constants.SERIAL_MAX: the parallel kernels
    for settings in (s, load_settings()):
        for path in (many, many[:1]):                     # ... and the serial loop a one-point target takes
            pos, quat = q_to_position_quaternion(settings.geometry, path)
            nan = np.full((len(path), 6), np.nan)
            solve_targets(settings, solver_for(settings), pos, quat, nan, nan, None, 0)
        plan_job(PathJob(settings.geometry, settings.limits, settings.actuator_limits, settings.mass,
                         np.array(DEMO_PATH[:3]), np.array(DEMO_PATH_WRENCH), settings.plan_rate, (0, 0),
                         settings.base_frame, tuple(settings.joint_names), tuple(settings.controller_fields),
                         check_for(settings)))
    warm_calibrated(s)
    sol = solve_inverse(s.geometry, home)
    jog_step(s.limits, s.actuator_limits, home, sol.J, sol.actuators, sol.condition, np.zeros(5),
             np.zeros(6), 0.01, s.servo.slowdown_condition)
    print(f"[setup] kernels ready in {time.perf_counter() - t0:.1f} s")


def warm_calibrated(s) -> None:
    """The calibrated machine's kernels (core.calibration), through what the nodes and `upu5dof calibrate` call."""
    from dataclasses import replace

    from .core.calibration.identify import Measurements, predict, residual_jacobian
    from .core.calibration.model import CalibratedModel
    from .core.calibration.parameters import SIZE
    from .core.pose import q_to_position_quaternion
    from .core.solve import solve_inverse
    from .nodes.common.targets import solve_targets, solver_for
    from .nodes.forward.tracking import BranchTracker
    model = CalibratedModel(s.geometry, np.full(SIZE, 1e-4))
    settings = replace(s, calibration=model)
    home = np.array(s.home)
    act = solve_inverse(s.geometry, home).actuators
    pos, quat = q_to_position_quaternion(s.geometry, np.array([home, home + 0.01]))
    modes = model.forward(act)
    k = modes.nearest(pos[0])
    model.track(act, modes.passive[k])
    model.inverse(modes.position[k], modes.quaternion[k])
    model.actuator_jacobian(act, modes.passive[k])
    model.prefixes(model.joints(act, modes.passive[k]))
    data = Measurements(np.array([act, act]), pos, quat)
    residual_jacobian(model, data, predict(model, data))
    BranchTracker(settings).update(act, np.zeros(5))
    solver = solver_for(settings)                          # one target: kernels.calibrated_ik's fused chain
    solver.solve(modes.position[k], modes.quaternion[k])
    solver.solve(modes.position[k], modes.quaternion[k], None, None, np.ones(6))
    solver.solve(modes.position[k], modes.quaternion[k], np.zeros(6), None, np.ones(6))
    for n in (1, 12):
        nan = np.full((n, 6), np.nan)
        solve_targets(settings, solver_for(settings), np.repeat(modes.position[k:k + 1], n, 0),
                      np.repeat(modes.quaternion[k:k + 1], n, 0), nan, nan, None, 0)


if __name__ == "__main__":
    main()
