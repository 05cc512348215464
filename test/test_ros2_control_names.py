"""Several machines behind ros2_control: `upu5dof urdf --prefix m1_` prefixes the robot's and
the ros2_control system's names with the links and joints, and puts the hardware's topics in the machine's
namespace /m1; the hardware is Jazzy's joint_state_topic_hardware_interface/JointStateTopicSystem with a
trigger_joint_command_threshold that lets every command through. controller_manager and the plugin do not run here
(not on PyPI): the plugin's parameters are checked against its documented interface (README and write() of
ros-controls/topic_based_hardware_interfaces main @ d115f23, joint_state_topic_hardware_interface 1.1.0), and the
simulator is shown to meet the topics the URDF names, through DDS."""
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import rclpy
from ros_harness import Harness

from upu5dof_ros.config import load_settings
from upu5dof_ros.description import hardware_namespace, prefixed, urdf

ROOT = Path(__file__).resolve().parent.parent
PLUGIN = "joint_state_topic_hardware_interface/JointStateTopicSystem"
#: The plugin's default trigger_joint_command_threshold (its README) and its rule (write(): the command is not
#: published when the summed |state - command| over the command interfaces is <= the threshold).
DEFAULT_THRESHOLD = 1e-5


def plugin_skips(summed_difference: float, threshold: float) -> bool:
    return summed_difference <= threshold


def cli(*args):
    return subprocess.run([sys.executable, "-m", "upu5dof_ros.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=120, cwd=ROOT)


def hardware(text: str) -> tuple:
    root = ET.fromstring(text)
    block = root.find("ros2_control")
    return root, block, {p.get("name"): p.text for p in block.findall("hardware/param")}


def test_the_topic_hardware_is_jazzys_plugin_and_sends_every_command():
    out = cli("urdf", "--ros2-control", "topic")
    assert out.returncode == 0, out.stderr
    root, block, params = hardware(out.stdout)
    assert root.get("name") == "upu5dof" and block.get("name") == "upu5dof"
    assert block.find("hardware/plugin").text == PLUGIN
    assert params["joint_commands_topic"] == "/sim/joint_commands"
    assert params["joint_states_topic"] == "/sim/joint_states"
    threshold = float(params["trigger_joint_command_threshold"])
    for step in (1e-9, 1e-6, 0.0):                 # a 1 um (or 1 nrad) step, and a command equal to the state
        assert not plugin_skips(step, threshold)
    assert plugin_skips(1e-6, DEFAULT_THRESHOLD)    # what the default did to a 1 um step
    # commands start as ros2_control's NaN (no initial_value): JTC's set_last_command_interface_value_as_state_on_
    # activation (default true) would otherwise take a stale command for the machine's state when it activates
    for joint in block.findall("joint"):
        assert all(c.find("param[@name='initial_value']") is None for c in joint.findall("command_interface"))
        assert joint.find("state_interface[@name='position']/param[@name='initial_value']") is not None


def test_a_prefix_names_the_robot_the_system_and_namespaces_the_topics():
    texts = {p: cli("urdf", "--prefix", p, "--ros2-control", "topic").stdout for p in ("m1_", "m2_")}
    names, topics = {}, {}
    for p, text in texts.items():
        root, block, params = hardware(text)
        assert root.get("name") == f"{p}upu5dof" and block.get("name") == f"{p}upu5dof"
        ns = "/" + p.rstrip("_")
        assert params["joint_commands_topic"] == f"{ns}/sim/joint_commands"
        assert params["joint_states_topic"] == f"{ns}/sim/joint_states"
        every = [root.get("name"), block.get("name")] + [e.get("name") for e in root if e.tag in ("link", "joint")]
        every += [j.get("name") for j in block.findall("joint")]
        assert all(n.startswith(p) for n in every), [n for n in every if not n.startswith(p)]
        names[p] = set(every)
        topics[p] = {params["joint_commands_topic"], params["joint_states_topic"]}
        # the block's joints are the URDF's actuated joints of that machine
        assert [j.get("name") for j in block.findall("joint")] == list(prefixed(load_settings(), p).joint_names)
    assert not names["m1_"] & names["m2_"] and not topics["m1_"] & topics["m2_"]
    mock = hardware(cli("urdf", "--prefix", "m1_", "--ros2-control", "mock").stdout)[1]
    assert mock.get("name") == "m1_upu5dof" and mock.find("hardware/plugin").text == "mock_components/GenericSystem"


@pytest.mark.parametrize("prefix, ns", [("", ""), ("m1_", "/m1"), ("m1", "/m1"), ("cell/m2_", "/cell/m2"),
                                        ("robot1/", "/robot1"), ("_a_", "/_a")])
def test_hardware_namespace(prefix, ns):
    assert hardware_namespace(prefix) == ns


@pytest.mark.parametrize("prefix", ["1m_", "_", "a//b_", "/", "m-1_", "m 1"])
def test_a_prefix_without_a_namespace_is_refused(prefix):
    with pytest.raises(ValueError, match="gives no valid ROS namespace"):
        hardware_namespace(prefix)


def test_cli_refuses_such_a_prefix_in_one_line():
    for args in (("urdf", "--prefix", "1m_", "--ros2-control", "topic"), ("controllers", "--prefix", "1m_")):
        out = cli(*args)
        assert out.returncode == 2 and out.stdout == "" and out.stderr.count("\n") == 1, out.stderr
        assert "no valid ROS namespace" in out.stderr and "Traceback" not in out.stderr
    assert cli("urdf", "--prefix", "1m_").returncode == 0      # without ros2_control no topic is named


def test_the_description_prefix_parameter_namespaces_too(tmp_path):
    """description.prefix from a parameter file (no --prefix) gives the same names and topics."""
    cfg = tmp_path / "m3.yaml"
    cfg.write_text("/**:\n  ros__parameters:\n    description:\n      prefix: m3_\n")
    root, block, params = hardware(urdf(load_settings(cfg), "topic"))
    assert root.get("name") == block.get("name") == "m3_upu5dof"
    assert params["joint_states_topic"] == "/m3/sim/joint_states"


def test_the_simulator_in_the_namespace_meets_the_urdfs_topics():
    """upu5dof_sim run as the bring-up runs it for m1_ (namespace /m1, joint_states on sim/joint_states) publishes
    on the URDF's joint_states_topic and subscribes its joint_commands_topic."""
    from upu5dof_ros.nodes.sim.node import SimNode
    params = hardware(urdf(prefixed(load_settings(), "m1_"), "topic"))[2]
    rclpy.init()
    try:
        node = SimNode(cli_args=["--ros-args", "-r", "__ns:=/m1", "-r", "joint_states:=sim/joint_states"])
        h = Harness(node)
        try:
            graph = h.client
            assert h.spin_until(lambda: graph.get_publishers_info_by_topic(params["joint_states_topic"]) and
                                graph.get_subscriptions_info_by_topic(params["joint_commands_topic"]), 10.0)
            pubs = graph.get_publishers_info_by_topic(params["joint_states_topic"])
            subs = graph.get_subscriptions_info_by_topic(params["joint_commands_topic"])
            assert {(i.node_namespace, i.node_name) for i in pubs + subs} == {("/m1", "upu5dof_sim")}
        finally:
            h.close()
    finally:
        rclpy.shutdown()
