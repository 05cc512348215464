"""ros2 launch upu5dof_ros bringup.launch.py [params_file:=FILE] [prefix:=P] [controllers_file:=FILE]

The machine behind ros2_control, as ROS 2 Jazzy starts it (docs/nodes.md "Driving ros2_control controllers", its
paragraph "Behind controller_manager", gives the same as plain commands): robot_state_publisher with the generated URDF
(`upu5dof urdf --ros2-control topic` for params_file), ros2_control_node with the controllers file (it reads
robot_description from robot_state_publisher's topic), spawners for joint_state_broadcaster and
joint_trajectory_controller, upu5dof_sim as the hardware behind joint_state_topic_hardware_interface, and the inverse
and forward nodes on the controllers' topics. upu5dof_ros/bringup.py is the one source of the processes, parameters and
remaps.

params_file: default the package's msg_config/upu5dof.yaml. prefix: one of several machines (`upu5dof urdf
--prefix`): every name prefixed, the whole stack in the namespace /NS (the prefix without its trailing '_').
controllers_file: default generated for params_file and prefix (`upu5dof controllers`) into a temporary file.
Needs a ROS 2 Jazzy install with ros2_control, ros2_controllers, joint_state_topic_hardware_interface and
robot_state_publisher (not on PyPI: test/test_bringup.py checks this file against stand-ins of launch).
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from upu5dof_ros.bringup import bringup_nodes


def _nodes(context, *args, **kwargs):
    value = {name: LaunchConfiguration(name).perform(context) for name in ("params_file", "prefix",
                                                                           "controllers_file")}
    specs = bringup_nodes(value["params_file"] or None, value["prefix"], value["controllers_file"] or None)
    return [Node(package=s.package, executable=s.executable, namespace=s.namespace or None, output="screen",
                 parameters=s.parameters, remappings=s.remappings, arguments=s.arguments) for s in specs]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value="", description="ROS 2 parameter file of the machine "
                              "(default: the package's msg_config/upu5dof.yaml)"),
        DeclareLaunchArgument("prefix", default_value="", description="name prefix of one of several machines "
                              "(its stack runs in the namespace /NS, the prefix without its trailing '_')"),
        DeclareLaunchArgument("controllers_file", default_value="", description="controllers file (default: "
                              "generated for params_file and prefix, as `upu5dof controllers` prints it)"),
        OpaqueFunction(function=_nodes),
    ])
