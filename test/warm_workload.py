"""What the nodes, the simulator, the planner and the jog run, once each (test_warm_up.py runs it after the warm-up,
in a process of its own, and fails when it compiled anything): the inverse node's target and path code (its batch
solve of a Path, the planner worker's job after a pickle round trip, as in the worker process), the single-pose
chains, the forward chain and tracker, the calibrated machine, the jog with and without clearance, one simulator
step, the clearance model and stiffness. `python test/warm_workload.py` runs it."""
from __future__ import annotations

import pickle
from dataclasses import replace

import numpy as np

from upu5dof_ros.config import DYNAMICS_EXAMPLE_NAME, default_params_file, load_settings
from upu5dof_ros.core.calibration.identify import Measurements, predict, residual_jacobian
from upu5dof_ros.core.calibration.model import CalibratedModel
from upu5dof_ros.core.calibration.parameters import SIZE
from upu5dof_ros.core.calibration.solver import measured_mode
from upu5dof_ros.core.clearance import Bodies, ClearanceModel, check_for, clearance_batch
from upu5dof_ros.core.forward import forward_displacement
from upu5dof_ros.core.jog import JogClearance, jog_step
from upu5dof_ros.core.motion import NO_LIMITS, mode_motion, track_motion
from upu5dof_ros.core.planning.plan import plan_path
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.core.solve import PoseSolver, solve_inverse, solve_pose
from upu5dof_ros.core.stiffness import stiffness, stiffness_batch
from upu5dof_ros.core.tool import Tool, Workpiece
from upu5dof_ros.core.trajectories import DEMO_PATH, DEMO_PATH_WRENCH
from upu5dof_ros.nodes.inverse.path_worker import PathJob, plan_job
from upu5dof_ros.nodes.common.targets import solve_targets, solver_for
from upu5dof_ros.nodes.forward.tracking import BranchTracker
from upu5dof_ros.sim.machine import Simulator


def chains(s) -> None:
    """The single-pose chains, the forward chain and the jog at home (with the settings' mass model)."""
    home = np.array(s.home)
    sol = solve_inverse(s.geometry, home, np.zeros(6), np.zeros(6), np.ones(6), mass=s.mass)
    pos, quat = q_to_position_quaternion(s.geometry, home)
    solve_pose(s.geometry, pos, quat, limits=s.limits, mass=s.mass)
    PoseSolver(s.geometry, limits=s.limits, mass=s.mass).solve(pos, quat, np.zeros(6), None, np.ones(6))
    track_motion(s.geometry, sol.actuators, home, np.zeros(5), np.zeros(5), s.limits)
    track_motion(s.geometry, sol.actuators, home, None, None, NO_LIMITS)
    mode_motion(s.geometry, home, None, None)
    forward_displacement(s.geometry, sol.actuators)
    BranchTracker(s).update(sol.actuators, np.zeros(5))
    model = ClearanceModel(s.geometry, s.bodies)
    for clearance in (None, JogClearance(model, s.limits_min_clearance, s.servo.clearance_slowdown)):
        for twist in (None, np.array([0.0, 0.01, 0.0, 0.0, 0.0, 0.02])):
            jog_step(s.limits, s.actuator_limits, home, sol.J, sol.actuators, sol.condition, np.zeros(5), twist,
                     0.01, s.servo.slowdown_condition, clearance)


def targets_and_paths(s) -> None:
    """The inverse node's target and path code: one point and more than SERIAL_MAX points, and the planner's job
    (in the worker process: a pickled PathJob)."""
    many = np.tile(DEMO_PATH[::-1], (2, 1))
    for path in (many, many[:1]):
        pos, quat = q_to_position_quaternion(s.geometry, path)
        nan = np.full((len(path), 6), np.nan)
        solve_targets(s, solver_for(s), pos, quat, nan, nan, None, 0)
        solve_targets(s, solver_for(s), pos, quat, nan, nan, list(DEMO_PATH_WRENCH), 0)
    job = PathJob(s.geometry, s.limits, s.actuator_limits, s.mass, np.array(DEMO_PATH[:3]),
                  np.array(DEMO_PATH_WRENCH), s.plan_rate, (0, 0), s.base_frame, tuple(s.joint_names),
                  tuple(s.controller_fields), check_for(s))
    plan_job(pickle.loads(pickle.dumps(job)))
    home = np.array(s.home)
    plan_path(s.geometry, s.limits, s.actuator_limits, s.mass, [home, home + [0.02, 0.0, 0.0, 0.0, 0.01]],
              grid_per_segment=4).sample(100.0)


def simulator(s) -> None:
    machine = Simulator(s.geometry, s.mass, s.limits, s.sim, s.home)
    machine.step(3, machine.hold(3), np.zeros(6))


def clearance_and_stiffness(s) -> None:
    home = np.array(s.home)
    for bodies in (s.bodies, Bodies(workpiece=Workpiece(size=(0.1, 0.1, 0.1)))):
        model = ClearanceModel(s.geometry, bodies)
        model.distance(home), model.clearance(home), model.pair_distances(home)
        clearance_batch(s.geometry, bodies, np.repeat(home[None, :], 3, 0))
        clearance_batch(s.geometry, bodies, np.repeat(home[None, :], 40, 0))
    check = check_for(s)
    if check is not None:
        check.first_below(np.repeat(home[None, :], 3, 0))
    stiffness(s.geometry, s.stiffness, Tool(), home, np.ones(6))
    stiffness_batch(s.geometry, s.stiffness, Tool(), np.repeat(home[None, :], 3, 0))


def calibrated(s) -> None:
    """The calibrated machine's kernels, through what the nodes and `upu5dof calibrate` call."""
    model = CalibratedModel(s.geometry, np.full(SIZE, 1e-4))
    settings = replace(s, calibration=model)
    home = np.array(s.home)
    sol = solve_inverse(s.geometry, home)
    act = sol.actuators
    pos, quat = q_to_position_quaternion(s.geometry, np.array([home, home + 0.01]))
    modes = model.forward(act)
    k = modes.nearest(pos[0])
    model.track(act, modes.passive[k])
    model.inverse(modes.position[k], modes.quaternion[k])
    model.actuator_jacobian(act, modes.passive[k])
    model.prefixes(model.joints(act, modes.passive[k]))
    data = Measurements(np.array([act, act]), pos, quat)
    residual_jacobian(model, data, predict(model, data))
    tracker = BranchTracker(settings)
    tracker.update(act, np.zeros(5))
    solver = solver_for(settings)
    solver.solve(modes.position[k], modes.quaternion[k])
    solver.solve(modes.position[k], modes.quaternion[k], None, None, np.ones(6))
    solver.solve(modes.position[k], modes.quaternion[k], np.zeros(6), None, np.ones(6))
    for n in (1, 12):
        nan = np.full((n, 6), np.nan)
        solve_targets(settings, solver_for(settings), np.repeat(modes.position[k:k + 1], n, 0),
                      np.repeat(modes.quaternion[k:k + 1], n, 0), nan, nan, None, 0)
    mode = mode_motion(s.geometry, np.array(home), np.zeros(5), None)
    measured_mode(model, mode, act, np.zeros(5))


def main() -> None:
    for s in (load_settings(default_params_file(DYNAMICS_EXAMPLE_NAME)), load_settings()):
        chains(s)
        targets_and_paths(s)
        if not s.mass.is_static:
            simulator(s)
        clearance_and_stiffness(s)
        calibrated(s)
    print("workload done")


if __name__ == "__main__":
    main()
