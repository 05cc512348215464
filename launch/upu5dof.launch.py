"""ros2 launch upu5dof_ros upu5dof.launch.py [mode:=nodes|demo|sim|plan|machine] [params_file:=FILE] [program:=P]

For a full ROS install: the same processes, parameters and remaps as `upu5dof_launch` (upu5dof_ros/launch.py is
the one source: its node_args, mode_files and EXECUTABLES), as launch_ros Nodes. mode: `nodes` (the inverse and
forward nodes), `demo` (+ the demo targets, the forward node on actuator/setpoint), `sim` (the closed loop through
upu5dof_sim on simulated time), `plan` (the simulator executing planned paths), `machine` (the simulator running the
CAM program `program`: a file or a shipped program's name, default cone_frustum). params_file: default the
package's msg_config/upu5dof.yaml.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from upu5dof_ros.config import default_params_file
from upu5dof_ros.launch import EXECUTABLES, MODES, mode_files, node_args, split_ros_args
from upu5dof_ros.nodes.demo.programs import DEFAULT_PROGRAM


def _nodes(context, *args, **kwargs):
    mode = LaunchConfiguration("mode").perform(context)
    if mode not in MODES:
        raise RuntimeError(f"mode must be one of {MODES}, got {mode!r}")
    params = LaunchConfiguration("params_file").perform(context) or str(default_params_file())
    files = [params] + mode_files(mode)
    nodes = []
    for module, extra in node_args(mode):
        overrides, remaps = split_ros_args(extra)
        if module == "demo_machine":
            overrides = {**(overrides or {}), "program": LaunchConfiguration("program").perform(context)}
        nodes.append(Node(package="upu5dof_ros", executable=EXECUTABLES[module], name=None, output="screen",
                          parameters=[*files, overrides] if overrides else files, remappings=remaps))
    return nodes


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("mode", default_value="nodes", choices=list(MODES),
                              description="nodes | demo | sim | plan | machine (as upu5dof_launch --demo/--sim/--plan/"
                                          "--machine)"),
        DeclareLaunchArgument("program", default_value=DEFAULT_PROGRAM,
                              description="mode:=machine's CAM program: an APT CL or CSV file, or a shipped name"),
        DeclareLaunchArgument("params_file", default_value="", description="ROS 2 parameter file"),
        OpaqueFunction(function=_nodes),
    ])
