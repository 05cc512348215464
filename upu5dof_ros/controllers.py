"""The ros2_control controllers file (msg_config/ros2_controllers.yaml), generated from the settings: the URDF's
actuated joint names (joint_names, prefixed for a prefixed machine) and, for one of several machines, its
namespace (description.hardware_namespace). `upu5dof controllers [--config FILE] [--prefix P]` prints it; the
shipped file is its output for the defaults (test/test_controllers_yaml.py holds them equal), and
launch/bringup.launch.py writes one for its params_file and prefix.

Every key set under a controller is one that Jazzy's controller declares (the test checks them against
joint_trajectory_controller_parameters.yaml and forward_command_controller_parameters.yaml of ros2_controllers'
jazzy branch); JTC's `state_publish_rate` is gone there, so it is not set.
"""
from __future__ import annotations

from typing import Any, Sequence

import yaml

from .config import Settings
from .description import hardware_namespace

#: controller_manager's update rate (Hz): the drives' servo period (the simulator's sim.rate default).
UPDATE_RATE = 1000
#: The JTC's per-joint tolerances: constraints.<joint>.trajectory while moving is limits.following_error (the forward
#: node's following-error check, settings.stop.following_error: beyond it JTC holds position and aborts an action
#: goal; 0 would disable the check), constraints.<joint>.goal at the last point (an action goal succeeds only
#: inside it) is this, (legs r1 r2 r3 in m, angles alpha lambda in rad).
GOAL_TOLERANCE = (0.001, 0.002)
#: The controllers and their plugins, in the file's order; the first two are what the bring-up spawns, the forward
#: position controller is an example to switch to (it claims the same position interfaces as the JTC).
CONTROLLERS = {"joint_state_broadcaster": "joint_state_broadcaster/JointStateBroadcaster",
               "joint_trajectory_controller": "joint_trajectory_controller/JointTrajectoryController",
               "forward_position_controller": "position_controllers/JointGroupPositionController"}
SPAWNED = ("joint_state_broadcaster", "joint_trajectory_controller")


def _flow(value: Any) -> str:
    """A YAML scalar or flow sequence (quoted where YAML needs it: a joint called `on` stays a string)."""
    return yaml.safe_dump([value], default_flow_style=True, width=10 ** 6).strip()[1:-1]


def node_key(settings: Settings, node: str) -> str:
    """The parameter file's key for `node` of this machine: the plain name, or /<namespace>/<name> for a prefixed
    machine (whose stack runs in its namespace)."""
    ns = hardware_namespace(settings.description_prefix)
    return f"{ns}/{node}" if ns else node


def _tolerances(names: Sequence[str], path: Sequence[float]) -> list[str]:
    return [f"      {_flow(name)}: {{trajectory: {_flow(float(path[k]))}, goal: {_flow(GOAL_TOLERANCE[k >= 3])}}}"
            for k, name in enumerate(names)]


def controllers_yaml(settings: Settings) -> str:
    """The controllers file for these settings (joint_names in order: r1 r2 r3 alpha lambda)."""
    names = list(settings.joint_names)
    joints = _flow(names)
    cm = [f"{node_key(settings, 'controller_manager')}:", "  ros__parameters:",
          f"    update_rate: {UPDATE_RATE}                  # Hz: the drives' servo period (sim.rate's default)"]
    for name, plugin in CONTROLLERS.items():
        cm += [f"    {name}:", f"      type: {plugin}"]
    jtc = [f"{node_key(settings, 'joint_trajectory_controller')}:", "  ros__parameters:",
           f"    joints: {joints}",
           "    command_interfaces: [position]     # the URDF also offers velocity: see the velocity variant below",
           "    state_interfaces: [position, velocity]",
           "    # upu5dof_inverse streams one-point set-points (stamp 0, time_from_start = controller.time_from_start) "
           "that are",
           "    # still moving: JTC's default refuses a last point with non-zero velocity when velocities are sent.",
           "    allow_nonzero_velocity_at_trajectory_end: true",
           "    interpolation_method: splines",
           "    action_monitor_rate: 20.0",
           "    constraints:",
           "      stopped_velocity_tolerance: 0.01  # m/s, rad/s",
           "      goal_time: 0.0                    # s: no limit on reaching the last point",
           "      # per joint (m for r1 r2 r3, rad for alpha lambda): `trajectory` = limits.following_error; farther",
           "      # from the reference while moving, JTC holds position (an action goal aborts:",
           "      # PATH_TOLERANCE_VIOLATED); `goal` at the last point",
           *_tolerances(names, settings.stop.following_error),
           "    # Velocity command interface instead (a drive in speed mode): command_interfaces: [velocity] and",
           "    #   gains: {r1: {p: 50.0, i: 0.0, d: 0.0, ff_velocity_scale: 1.0}, r2: ..., lambda: ...}",
           "    # ff_velocity_scale: 1.0 feeds the trajectory's velocity forward (upu5dof_inverse sends it with",
           "    # controller.fields: [positions, velocities]); without it JTC commands only p * (position error)."]
    fpc = [f"{node_key(settings, 'forward_position_controller')}:", "  ros__parameters:",
           f"    joints: {joints}",
           "    # upu5dof_inverse -r controller/commands:=/forward_position_controller/commands (controller.commands:",
           "    # positions); switch to it from the JTC (both claim the position interfaces)"]
    head = ["# ros2_control set-up for the 2SPS+UPU (docs/nodes.md \"Driving ros2_control controllers\"), generated by",
            "# `upu5dof controllers` (upu5dof_ros/controllers.py) from the URDF's actuated joints: edit the generator,",
            "# not this file. controller_manager, joint_state_broadcaster, a joint_trajectory_controller on the five",
            "# drives r1 r2 r3 (m) alpha lambda (rad) with per-joint following-error tolerances, and a",
            "# forward_position_controller example, for the URDF of `upu5dof urdf --ros2-control mock|topic`",
            "# (position and velocity command interfaces; position, velocity, effort states)."]
    return "\n".join(head + cm + [""] + jtc + [""] + fpc) + "\n"
