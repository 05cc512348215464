"""joint_trajectory_controller's check of an incoming JointTrajectory, ported line by line to Python for the tests.

Source: ros-controls/ros2_controllers, branch jazzy, commit ed360c97d6e9e74cb884e3e39a949d987cd15c11,
joint_trajectory_controller/src/joint_trajectory_controller.cpp: JointTrajectoryController::validate_trajectory_msg
and validate_trajectory_point_field; defaults from joint_trajectory_controller_parameters.yaml of the same commit
(allow_partial_joints_goal, allow_nonzero_velocity_at_trajectory_end and allow_integration_in_goal_trajectories
all false). Returns the controller's error text instead of logging it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

FLOAT_EPSILON = 1.1920928955078125e-07          # std::numeric_limits<float>::epsilon()


@dataclass
class JtcParams:
    joints: Sequence[str]
    command_interfaces: Sequence[str] = ("position",)
    allow_partial_joints_goal: bool = False
    allow_nonzero_velocity_at_trajectory_end: bool = False
    allow_integration_in_goal_trajectories: bool = False


def _seconds(t) -> float:
    return t.sec + t.nanosec * 1e-9


def _field(joint_count: int, values, name: str, i: int, allow_empty: bool) -> Optional[str]:
    if allow_empty and len(values) == 0:
        return None
    if joint_count != len(values):
        return f"Mismatch between joint_names size ({joint_count}) and {name} ({len(values)}) at point #{i}."
    return None


def validate_trajectory_msg(traj, params: JtcParams, now: float) -> Optional[str]:
    """None if the controller accepts traj at ROS time `now` (s), else the reason it logs."""
    if not params.allow_partial_joints_goal and len(traj.joint_names) != len(params.joints):
        return "Joints on incoming trajectory don't match the controller joints."
    if not traj.joint_names:
        return "Empty joint names on incoming trajectory."
    if not traj.points:
        return "Empty trajectory received."
    for name in traj.joint_names:
        if name not in params.joints:
            return f"Incoming joint {name} doesn't match the controller's joints."
    if not params.allow_nonzero_velocity_at_trajectory_end:
        for i, v in enumerate(traj.points[-1].velocities):
            if abs(v) > FLOAT_EPSILON:
                return f"Velocity of last trajectory point of joint {traj.joint_names[i]} is not zero: {v:.15f}"
    start = _seconds(traj.header.stamp)
    if start != 0.0:
        end = start + _seconds(traj.points[-1].time_from_start)
        if end < now:
            return f"Received trajectory with non-zero start time ({start:f}) that ends in the past ({end:f})"
    previous = 0.0
    n = len(traj.joint_names)
    has_effort = "effort" in params.command_interfaces
    for i, p in enumerate(traj.points):
        t = _seconds(p.time_from_start)
        if i > 0 and t <= previous:
            return (f"Time between points {i - 1} and {i} is not strictly increasing, it is {previous:f} and "
                    f"{t:f} respectively")
        previous = t
        if params.allow_integration_in_goal_trajectories:
            if not p.positions and not p.velocities and not p.accelerations:
                return "The given trajectory has no position, velocity, or acceleration points."
            for values, name in ((p.positions, "positions"), (p.velocities, "velocities"),
                                 (p.accelerations, "accelerations")):
                if len(values) and _field(n, values, name, i, False):
                    return _field(n, values, name, i, False)
        else:
            for values, name, allow_empty in ((p.positions, "positions", False), (p.velocities, "velocities", True),
                                              (p.accelerations, "accelerations", True)):
                reason = _field(n, values, name, i, allow_empty)
                if reason:
                    return reason
        if not has_effort and len(p.effort):
            return ("Trajectories with effort fields are only supported for controllers using the 'effort' "
                    "command interface.")
    return None
