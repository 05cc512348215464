"""The simulator node's inputs as arrays, checked: controller/commands, sim/joint_commands, controller/joint_trajectory,
sim/set_state.
Bad input raises InputRejected with the reason (the node counts and reports it); nothing here needs a node."""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np
from numpy.typing import NDArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from ...core.errors import InputRejected
from ...sim.interpolation import TrajectorySpline
from ..common.messages import finite, joint_state, joint_vector


def command_vector(msg: Float64MultiArray, names: Sequence[str]) -> NDArray[np.float64]:
    """The 5 values of a forward_command_controller command, in joint_names order."""
    if len(msg.data) != len(names):
        raise InputRejected(f"controller/commands has {len(msg.data)} values, {len(names)} expected "
                            f"({', '.join(names)})")
    return np.array(finite(msg.data, "controller/commands"), dtype=float)


#: sim/joint_commands: the JointState field that each sim.command_interface reads (topic_based_ros2_control fills
#: the fields of the command interfaces its URDF block declares).
JOINT_COMMAND_FIELD = {"position": "position", "velocity": "velocity", "effort": "effort"}


def joint_command(msg: JointState, names: Sequence[str], interface: str) -> NDArray[np.float64]:
    """The 5 values of a sim/joint_commands JointState (topic_based_ros2_control's joint_commands_topic) in
    joint_names order, from the field of sim.command_interface; the other fields are ignored."""
    field = JOINT_COMMAND_FIELD[interface]
    values = getattr(msg, field)
    if len(values) != len(msg.name):
        raise InputRejected(f"sim/joint_commands: {len(values)} {field} values for {len(msg.name)} names "
                            f"(sim.command_interface is '{interface}')")
    return np.array(joint_vector(msg.name, values, names, f"sim/joint_commands {field}"), dtype=float)


def _field(msg: JointTrajectory, order, attr: str, n: int) -> Optional[NDArray[np.float64]]:
    """(points, 5) of one JointTrajectoryPoint field in joint_names order, None when no point has it; every point
    must then have it, with one value per joint."""
    sizes = {len(getattr(p, attr)) for p in msg.points}
    if sizes == {0}:
        return None
    if sizes != {n}:
        raise InputRejected(f"controller/joint_trajectory: {attr} must have {n} values in every point or be empty "
                            f"in all, got sizes {sorted(sizes)}")
    rows = np.array([finite(getattr(p, attr), f"controller/joint_trajectory {attr}") for p in msg.points])
    return rows[:, order]


def trajectory_spline(msg: JointTrajectory, names: Sequence[str], start: float, x0: NDArray[np.float64],
                    v0: NDArray[np.float64]) -> TrajectorySpline:
    """The spline of a joint_trajectory_controller command: it starts at `start` (the header stamp as
    simulated time; now when the stamp is 0) from the current state; times must increase from a first point after
    the start."""
    if not msg.points:
        raise InputRejected("controller/joint_trajectory has no points")
    index = {n: k for k, n in enumerate(msg.joint_names)}
    if len(index) != len(msg.joint_names) or set(index) != set(names):
        raise InputRejected(f"controller/joint_trajectory joint_names {list(msg.joint_names)} must be "
                            f"{list(names)} (any order)")
    order = [index[n] for n in names]
    n = len(names)
    times = np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points])
    if not (times[0] > 0.0 and np.all(np.diff(times) > 0.0)):
        raise InputRejected("controller/joint_trajectory: time_from_start must increase, from a first point "
                            "after the start (the simulator interpolates from its current state)")
    pos = _field(msg, order, "positions", n)
    if pos is None:
        raise InputRejected("controller/joint_trajectory: points need positions")
    vel, acc = _field(msg, order, "velocities", n), _field(msg, order, "accelerations", n)
    if acc is not None and vel is None:
        raise InputRejected("controller/joint_trajectory: accelerations need velocities")
    return TrajectorySpline.build(start, x0, v0, start + times, pos, vel, acc, _field(msg, order, "effort", n))


def set_state(msg: JointState, names: Sequence[str]):
    """(positions, rates) of a sim/set_state message: positions of every joint; velocities optional (zero)."""
    pos, vel, notes = joint_state(msg, names)
    if notes:
        raise InputRejected(f"sim/set_state: {'; '.join(notes)}")
    return pos, np.zeros(len(names)) if vel is None else vel


__all__ = ["command_vector", "joint_command", "set_state", "trajectory_spline"]
