"""What launch/bringup.launch.py starts: the machine behind ros2_control as ROS 2 Jazzy starts it, as plain data
(NodeSpec: package, executable, parameters, remappings, arguments, namespace), so that the launch file only turns
each into a launch_ros Node and the tests and docs/nodes.md read the same list. No launch or rclpy import.

- robot_state_publisher with the URDF of `upu5dof urdf --ros2-control topic` for the parameter file (generated
  here, upu5dof_ros.description): it publishes robot_description (latched), which Jazzy's controller_manager reads
  from that topic (ros2_control_node gets no robot_description parameter: it would wait for the topic all the
  same), and the TF tree from the forward node's platform/joint_states (every URDF joint, the passive ones too);
- ros2_control_node with the controllers file (upu5dof_ros.controllers, generated for the same settings unless
  one is given) and a spawner each for joint_state_broadcaster and joint_trajectory_controller;
- upu5dof_sim as the hardware behind joint_state_topic_hardware_interface: it takes sim/joint_commands and
  publishes its joint_states on sim/joint_states (the URDF's topics); its own controller inputs and its truth
  outputs move under sim/, so that only the plugin drives it and each topic has one publisher;
- upu5dof_inverse, its controller/joint_trajectory on the JTC's topic (controller/commands on the
  forward_position_controller example's), and upu5dof_forward on the broadcaster's joint_states, with
  tf.publish false (robot_state_publisher owns the tree).
A prefix (`upu5dof urdf --prefix`) prefixes every name and runs the whole stack in the machine's namespace
(description.hardware_namespace); the nodes get the prefixed description.prefix, joint_names and frames.
"""
from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass, field
from typing import Any, List, Optional, Tuple

from .config import Settings, default_params_file, load_settings
from .controllers import SPAWNED, controllers_yaml
from .description import hardware_namespace, prefixed, urdf
from .launch import EXECUTABLES, SETPOINT_REMAPS, SIM_REMAPS, split_ros_args

#: The simulator's own command inputs, moved out of the way: behind ros2_control only the plugin commands it.
SIM_INPUT_REMAPS = [("controller/commands", "sim/controller/commands"),
                    ("controller/joint_trajectory", "sim/controller/joint_trajectory")]


@dataclass(frozen=True)
class NodeSpec:
    """One process of the bring-up, in launch_ros Node's terms."""

    package: str
    executable: str
    parameters: List[Any] = field(default_factory=list)      # parameter files (str) and dicts, in order
    remappings: List[Tuple[str, str]] = field(default_factory=list)
    arguments: List[str] = field(default_factory=list)
    namespace: str = ""                                      # "" = the root namespace


def machine_settings(params_file: Optional[str], prefix: str = "") -> Settings:
    """The settings the bring-up describes: the parameter file's (the nodes' sections included, as the CLI reads
    them), prefixed by `prefix`."""
    settings = load_settings(params_file or None, node_names=("upu5dof_inverse", "upu5dof_forward"))
    return prefixed(settings, prefix) if prefix else settings


def write_controllers_file(settings: Settings) -> str:
    """controllers_yaml(settings) in a new temporary file (left in the temporary folder: ros2_control_node and the
    spawners read it after this returns); its path."""
    fd, path = tempfile.mkstemp(prefix="upu5dof_controllers_", suffix=".yaml")
    with os.fdopen(fd, "w") as f:
        f.write(controllers_yaml(settings))
    return path


def bringup_nodes(params_file: Optional[str] = None, prefix: str = "",
                  controllers_file: Optional[str] = None) -> List[NodeSpec]:
    """The processes of the bring-up for this parameter file (default: the package's msg_config/upu5dof.yaml),
    prefix and controllers file (default: generated, write_controllers_file). ValueError for a prefix that gives
    no ROS namespace; ConfigError for a bad parameter file."""
    params_file = params_file or str(default_params_file())
    machine = machine_settings(params_file, prefix)
    ns = hardware_namespace(machine.description_prefix)
    controllers_file = controllers_file or write_controllers_file(machine)
    files: List[Any] = [params_file]
    if prefix:                    # the nodes describe the prefixed machine, as `upu5dof urdf --prefix` does
        files.append({"description.prefix": machine.description_prefix, "joint_names": list(machine.joint_names),
                      "base_frame": machine.base_frame, "platform_frame": machine.platform_frame})
    _, setpoint = split_ros_args(SETPOINT_REMAPS)
    _, truth = split_ros_args(SIM_REMAPS)
    cm = f"{ns}/controller_manager"
    nodes = [NodeSpec("robot_state_publisher", "robot_state_publisher",
                      [{"robot_description": urdf(machine, "topic")}], [("joint_states", "platform/joint_states")]),
             NodeSpec("controller_manager", "ros2_control_node", [controllers_file])]
    nodes += [NodeSpec("controller_manager", "spawner",
                       arguments=[name, "--controller-manager", cm, "--param-file", controllers_file])
              for name in SPAWNED]
    nodes += [NodeSpec("upu5dof_ros", EXECUTABLES["sim_node"], list(files),
                       [("joint_states", "sim/joint_states"), *truth, *SIM_INPUT_REMAPS]),
              NodeSpec("upu5dof_ros", EXECUTABLES["inverse_node"], list(files),
                       [("controller/joint_trajectory", f"{ns}/joint_trajectory_controller/joint_trajectory"),
                        ("controller/commands", f"{ns}/forward_position_controller/commands"), *setpoint]),
              NodeSpec("upu5dof_ros", EXECUTABLES["forward_node"], [*files, {"tf.publish": False}],
                       [("joint_states", f"{ns}/joint_states")])]
    return [NodeSpec(n.package, n.executable, n.parameters, n.remappings, n.arguments, ns) for n in nodes]
