"""msg_config/ros2_controllers.yaml: generated from the URDF's joint names (upu5dof_ros.controllers,
`upu5dof controllers`), the shipped file equal to the generator's output, every key it sets one that the Jazzy
controller declares, per-joint path and goal tolerances, prefixed names, a forward_position_controller example.

controller_manager and the controllers do not run here (not on PyPI): the keys are checked against the parameter
definitions of ros-controls/ros2_controllers, branch jazzy @ ed360c97d6e9e74cb884e3e39a949d987cd15c11 (2026-08-16,
joint_trajectory_controller 4.42.1), copied below, and the real rcl parameter-file parser (rclpy) shows which
nodes get which section."""
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import rclpy
import yaml

from upu5dof_ros.config import load_settings
from upu5dof_ros.controllers import controllers_yaml
from upu5dof_ros.description import prefixed, urdf

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "msg_config" / "ros2_controllers.yaml"

#: joint_trajectory_controller/src/joint_trajectory_controller_parameters.yaml (jazzy @ ed360c97): every parameter;
#: `__map_joints` stands for each joint name. No `state_publish_rate` (dropped from JTC).
JTC_DECLARED = {
    "joints", "command_joints", "command_interfaces", "state_interfaces",
    "speed_scaling.initial_scaling_factor", "speed_scaling.state_interface", "speed_scaling.command_interface",
    "allow_partial_joints_goal", "open_loop_control", "interpolate_from_desired_state",
    "allow_integration_in_goal_trajectories", "set_last_command_interface_value_as_state_on_activation",
    "action_monitor_rate", "interpolation_method", "allow_nonzero_velocity_at_trajectory_end", "cmd_timeout",
    *(f"gains.__map_joints.{k}" for k in ("p", "i", "d", "i_clamp", "i_clamp_max", "i_clamp_min",
                                          "ff_velocity_scale", "u_clamp_max", "u_clamp_min", "antiwindup_strategy",
                                          "tracking_time_constant", "error_deadband")),
    "constraints.stopped_velocity_tolerance", "constraints.goal_time", "constraints.decelerate_on_cancel",
    "constraints.__map_joints.trajectory", "constraints.__map_joints.goal",
    "constraints.__map_joints.max_deceleration_on_cancel",
}
#: Validations there: command_interfaces subset_of, state_interfaces subset_of, interpolation_method one_of.
JTC_COMMAND_INTERFACES = {"position", "velocity", "acceleration", "effort"}
JTC_STATE_INTERFACES = {"position", "velocity", "acceleration"}
#: forward_command_controller/src/forward_command_controller_parameters.yaml (jazzy @ ed360c97); position_controllers/
#: JointGroupPositionController sets interface_name to position itself.
FORWARD_DECLARED = {"joints", "interface_name"}
#: ros2_control's controller_manager (jazzy @ 9ffbf97f, 4.46.0): controller_manager_parameters.yaml's update_rate
#: and, per controller (doc/userdoc.rst), <controller_name>.type / .params_file / .fallback_controllers.
CM_PER_CONTROLLER = {"type", "params_file", "fallback_controllers"}


def flat(tree: dict, joints, prefix: str = "") -> set:
    """Dotted parameter names of a ros__parameters tree, each joint name under gains/constraints as __map_joints."""
    out = set()
    for key, value in tree.items():
        part = "__map_joints" if prefix in ("gains.", "constraints.") and key in joints else key
        if isinstance(value, dict):
            out |= flat(value, joints, f"{prefix}{part}.")
        else:
            out.add(f"{prefix}{part}")
    return out


def sections(text: str, ns: str = ""):
    doc = yaml.safe_load(text)
    key = (lambda n: f"{ns}/{n}") if ns else (lambda n: n)
    return (*(doc[key(n)]["ros__parameters"] for n in ("controller_manager", "joint_trajectory_controller",
                                                        "forward_position_controller")), doc)


def test_the_shipped_file_is_the_generators_output():
    out = subprocess.run([sys.executable, "-m", "upu5dof_ros.cli", "controllers"], capture_output=True, text=True,
                         timeout=120, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout == SHIPPED.read_text() == controllers_yaml(load_settings())


@pytest.mark.parametrize("prefix", ["", "m1_"])
def test_every_key_is_declared_by_the_jazzy_controllers(prefix):
    settings = prefixed(load_settings(), prefix) if prefix else load_settings()
    cm, jtc, fpc, doc = sections(controllers_yaml(settings), "/m1" if prefix else "")
    assert len(doc) == 3
    joints = list(settings.joint_names)
    assert set(cm) - {"update_rate"} == {"joint_state_broadcaster", "joint_trajectory_controller",
                                         "forward_position_controller"}
    assert all(set(cm[c]) <= CM_PER_CONTROLLER for c in cm if c != "update_rate")
    assert isinstance(cm["update_rate"], int) and cm["update_rate"] > 0
    undeclared = flat(jtc, joints) - JTC_DECLARED
    assert not undeclared and "state_publish_rate" not in jtc, undeclared
    assert set(jtc["command_interfaces"]) <= JTC_COMMAND_INTERFACES and set(jtc["state_interfaces"]) <= \
        JTC_STATE_INTERFACES and jtc["interpolation_method"] in ("splines", "none")
    assert set(fpc) <= FORWARD_DECLARED
    assert cm["forward_position_controller"]["type"] == "position_controllers/JointGroupPositionController"


@pytest.mark.parametrize("prefix", ["", "m1_"])
def test_joints_are_the_urdfs_and_each_has_path_and_goal_tolerances(prefix):
    settings = prefixed(load_settings(), prefix) if prefix else load_settings()
    cm, jtc, fpc, _ = sections(controllers_yaml(settings), "/m1" if prefix else "")
    block = ET.fromstring(urdf(settings, "topic")).find("ros2_control")
    joints = [j.get("name") for j in block.findall("joint")]
    assert jtc["joints"] == joints == fpc["joints"] and all(j.startswith(prefix) for j in joints)
    following = settings.stop.following_error          # the forward node's following-error check, one value
    for k, name in enumerate(joints):
        tol = jtc["constraints"][name]
        assert set(tol) == {"trajectory", "goal"}
        assert tol["trajectory"] == following[k] > tol["goal"] > 0.0       # 0 would switch the check off
    interfaces = {c.get("name") for c in block.find("joint").findall("command_interface")}
    assert set(jtc["command_interfaces"]) <= interfaces


def test_the_tolerances_follow_the_parameter_file(tmp_path):
    cfg = tmp_path / "tight.yaml"
    cfg.write_text("/**:\n  ros__parameters:\n    limits:\n      following_error: [0.001, 0.002, 0.003, 0.004, "
                   "0.005]\n    joint_names: [a1, a2, a3, b1, b2]\n")
    out = subprocess.run([sys.executable, "-m", "upu5dof_ros.cli", "controllers", "--config", str(cfg)],
                         capture_output=True, text=True, timeout=120, cwd=ROOT)
    _, jtc, _, _ = sections(out.stdout)
    assert jtc["joints"] == ["a1", "a2", "a3", "b1", "b2"]
    assert [jtc["constraints"][j]["trajectory"] for j in jtc["joints"]] == [0.001, 0.002, 0.003, 0.004, 0.005]


@pytest.mark.parametrize("prefix, ns", [("", ""), ("m1_", "/m1")])
def test_each_node_gets_its_section_from_the_rcl_parser(tmp_path, prefix, ns):
    """The file as ros2_control_node passes it on (--params-file): controller_manager and the controllers of that
    machine's namespace get their sections; a node of another namespace gets none."""
    settings = prefixed(load_settings(), prefix) if prefix else load_settings()
    path = tmp_path / "controllers.yaml"
    path.write_text(controllers_yaml(settings))
    args = ["--ros-args", "--params-file", str(path)]
    rclpy.init()
    try:
        def node(name, namespace):
            return rclpy.create_node(name, namespace=namespace or "/", cli_args=args,
                                     automatically_declare_parameters_from_overrides=True)
        cm, jtc, other = node("controller_manager", ns), node("joint_trajectory_controller", ns), \
            node("joint_trajectory_controller", "/m2")
        assert cm.get_parameter("update_rate").value == 1000
        assert cm.get_parameter("joint_trajectory_controller.type").value == \
            "joint_trajectory_controller/JointTrajectoryController"
        first = settings.joint_names[0]
        assert list(jtc.get_parameter("joints").value) == list(settings.joint_names)
        assert jtc.get_parameter(f"constraints.{first}.trajectory").value == settings.stop.following_error[0]
        assert not other.has_parameter("joints")
        for n in (cm, jtc, other):
            n.destroy_node()
    finally:
        rclpy.shutdown()
