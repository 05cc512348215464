"""Into ros2_control: the URDF's <ros2_control> block and joint limits, the controllers file, several
prefixed machines in one tree, the mass model's inertials and collision shapes; and the simulator behind
topic_based_ros2_control through DDS (this test plays the hardware plugin: commands by name on sim/joint_commands
with its QoS, states read from sim/joint_states with SensorDataQoS, the loop closed on them)."""
import io
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import rclpy
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from helpers import independent_actuators, pose_elementary, random_poses
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, qos_profile_sensor_data
from ros_harness import Harness
from sensor_msgs.msg import JointState

from upu5dof_ros.config import load_settings, read_parameter_file
from upu5dof_ros.description import joint_values, platform_joint_names, prefixed, urdf
from upu5dof_ros.nodes.sim.node import SimNode

yourdfpy = pytest.importorskip("yourdfpy")
ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "msg_config" / "upu5dof_dynamics_example.yaml"


def cli(*args):
    return subprocess.run([sys.executable, "-m", "upu5dof_ros.cli", *args], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)


@pytest.mark.parametrize("system, plugin", [("mock", "mock_components/GenericSystem"),
                                            ("topic", "joint_state_topic_hardware_interface/JointStateTopicSystem")])
def test_ros2_control_block_and_joint_limits(system, plugin):
    settings = load_settings()
    out = cli("urdf", "--ros2-control", system)
    assert out.returncode == 0, out.stderr
    root = ET.fromstring(out.stdout)
    block = root.find("ros2_control")
    assert block.get("type") == "system" and block.find("hardware/plugin").text == plugin
    params = {p.get("name"): p.text for p in block.findall("hardware/param")}
    if system == "topic":
        assert params["joint_commands_topic"] == "/sim/joint_commands"
        assert params["joint_states_topic"] == "/sim/joint_states"
    joints = block.findall("joint")
    assert [j.get("name") for j in joints] == list(settings.joint_names)
    for j in joints:
        assert {c.get("name") for c in j.findall("command_interface")} == {"position", "velocity"}
        assert {c.get("name") for c in j.findall("state_interface")} == {"position", "velocity", "effort"}
    # the initial states are home (topic_based_ros2_control's first commands): the actuators of settings.home
    home = independent_actuators(settings.geometry, np.array([settings.home]))[0]
    initial = [float(j.find("state_interface[@name='position']/param").text) for j in joints]
    np.testing.assert_allclose(initial, home, atol=1e-12)
    # joint limits: positions from the stroke and angle limits, velocity and effort from the drives (were 0)
    act, lim = settings.actuator_limits, settings.limits
    urdf_joints = {j.get("name"): j.find("limit") for j in root.findall("joint")}
    lower = [lim.leg_min] * 3 + [lim.alpha[0], lim.lambda_[0]]
    upper = [lim.leg_max] * 3 + [lim.alpha[1], lim.lambda_[1]]
    for k, name in enumerate(settings.joint_names):
        limit = urdf_joints[name]
        assert float(limit.get("velocity")) == act.velocity[k] > 0 and float(limit.get("effort")) == act.effort[k] > 0
        assert (float(limit.get("lower")), float(limit.get("upper"))) == (lower[k], upper[k])
    for name in platform_joint_names(settings)[5:]:                   # passive: unactuated, but a velocity bound
        assert float(urdf_joints[name].get("velocity")) > 0 and float(urdf_joints[name].get("effort")) == 0.0
    load = yourdfpy.URDF.load(io.StringIO(out.stdout), build_scene_graph=True, load_meshes=False)
    assert set(load.actuated_joint_names) == set(platform_joint_names(settings))


def test_controllers_file_matches_the_description():
    cfg = yaml.safe_load((ROOT / "msg_config" / "ros2_controllers.yaml").read_text())
    cm = cfg["controller_manager"]["ros__parameters"]
    assert cm["joint_state_broadcaster"]["type"] == "joint_state_broadcaster/JointStateBroadcaster"
    assert cm["joint_trajectory_controller"]["type"] == "joint_trajectory_controller/JointTrajectoryController"
    jtc = cfg["joint_trajectory_controller"]["ros__parameters"]
    settings = load_settings()
    assert jtc["joints"] == list(settings.joint_names)
    block = ET.fromstring(urdf(settings, "mock")).find("ros2_control")
    commands = {c.get("name") for c in block.find("joint").findall("command_interface")}
    states = {c.get("name") for c in block.find("joint").findall("state_interface")}
    assert set(jtc["command_interfaces"]) <= commands and set(jtc["state_interfaces"]) <= states
    # the inverse node streams moving set-points: JTC's default would refuse their non-zero last velocity
    assert jtc["allow_nonzero_velocity_at_trajectory_end"] is True


def test_bad_ros2_control_or_prefix_is_one_line():
    out = cli("urdf", "--ros2-control", "gazebo")
    assert out.returncode == 2 and "invalid choice" in out.stderr and "Traceback" not in out.stderr
    out = cli("urdf", "--prefix", "robot 1")
    assert out.returncode == 2 and out.stderr.strip().count("\n") == 0 and "--prefix must be" in out.stderr


def test_two_prefixed_machines_share_one_tree_without_collisions():
    """Regression: the passive joints and inner links kept fixed names, so two machines collided.
    Every name of each is prefixed, both load, and each one's loop closures hold with its own joint values."""
    settings = load_settings()
    texts = {p: cli("urdf", "--prefix", p).stdout for p in ("m1_", "m2_")}
    names = {}
    for p, text in texts.items():
        root = ET.fromstring(text)
        names[p] = {e.get("name") for e in root if e.tag in ("link", "joint")}
        assert all(n.startswith(p) for n in names[p]), sorted(n for n in names[p] if not n.startswith(p))
    assert not names["m1_"] & names["m2_"]
    s1 = prefixed(settings, "m1_")
    robot = yourdfpy.URDF.load(io.StringIO(texts["m1_"]), build_scene_graph=True, load_meshes=False)
    assert set(robot.actuated_joint_names) == set(platform_joint_names(s1))
    g = settings.geometry
    for q in random_poses(np.random.default_rng(5), 5):
        o, R = pose_elementary(g, q)
        robot.update_cfg(joint_values(s1, q))
        T = robot.get_transform("m1_platform", "m1_base_link")
        np.testing.assert_allclose(T[:3, 3], o, atol=1e-9)
        tip = robot.get_transform("m1_sps1_rod", "m1_base_link")[:3, 3]
        np.testing.assert_allclose(tip, o + R @ g.platform_joints[0], atol=1e-9)


def test_inertials_from_the_mass_model_and_collision_shapes():
    settings = load_settings(EXAMPLE)
    mass = settings.mass
    root = ET.fromstring(cli("urdf", "--config", str(EXAMPLE)).stdout)
    links = {link.get("name"): link for link in root.findall("link")}
    masses = {n: float(link.find("inertial/mass").get("value")) for n, link in links.items()
              if link.find("inertial") is not None}
    assert sum(masses.values()) == pytest.approx(mass.platform_mass + 3 * (mass.lower_mass + mass.upper_mass),
                                                 rel=1e-12)
    assert masses["platform"] == mass.platform_mass and masses["upu_cylinder"] == mass.lower_mass
    inertia = links["platform"].find("inertial/inertia")
    got = [float(inertia.get(k)) for k in ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")]
    assert got == list(mass.platform_inertia)
    com = links["sps1_rod"].find("inertial/origin").get("xyz").split()
    assert float(com[2]) == -mass.upper_com                       # from a_i back towards A_i, along the leg
    for link in links.values():                                   # every visual has its collision shape
        assert len(link.findall("collision")) == len(link.findall("visual"))
    static = ET.fromstring(urdf(load_settings()))                 # no mass model: no inertials
    assert static.find("link/inertial") is None


@pytest.fixture()
def sim():
    rclpy.init()
    params = [Parameter(k, value=v) for k, v in read_parameter_file(EXAMPLE).items()]
    node = SimNode(parameter_overrides=params, cli_args=["--ros-args", "-r", "joint_states:=sim/joint_states"])
    harness = Harness(node)
    yield harness
    harness.close()
    rclpy.shutdown()


def test_simulator_behind_topic_based_ros2_control(sim):
    """This test is the hardware plugin: it reads sim/joint_states (SensorDataQoS) and writes sim/joint_commands
    (QoS(1), names in its own order, position and velocity fields as the plugin fills them) stepping towards a
    target from the measured state, as a controller behind it would; the simulated drives end at the target."""
    h = sim
    settings = load_settings(EXAMPLE)
    names = list(settings.joint_names)
    states = []
    h.client.create_subscription(JointState, "sim/joint_states", states.append, qos_profile_sensor_data)
    pub = h.client.create_publisher(JointState, "sim/joint_commands", QoSProfile(depth=1))
    assert h.spin_until(lambda: pub.get_subscription_count() > 0 and len(states) > 3, 10.0)
    x0 = np.array(states[-1].position)
    target = x0 + np.array([0.02, -0.015, 0.01, 0.03, -0.02])
    order = [4, 2, 0, 3, 1]                                       # the plugin's joint order need not be ours
    step = 0.0005                                                 # per 10 ms: 5 cm/s, 0.05 rad/s
    for _ in range(400):
        x = np.array(states[-1].position)
        cmd = x + np.clip(target - x, -step, step)
        pub.publish(JointState(name=[names[k] for k in order], position=[float(cmd[k]) for k in order],
                               velocity=[0.0] * 5))
        h.spin_for(0.01)
        if np.abs(np.array(states[-1].position) - target).max() < 2e-4:
            break
    h.spin_for(0.3)
    np.testing.assert_allclose(states[-1].position, target, atol=1e-3)
    assert list(states[-1].name) == names and len(states[-1].effort) == 5


def test_bad_joint_commands_are_rejected_and_the_drives_hold(sim):
    h = sim
    diags = h.collect(DiagnosticArray, "/diagnostics")
    states = []
    h.client.create_subscription(JointState, "sim/joint_states", states.append, qos_profile_sensor_data)
    assert h.spin_until(lambda: len(states) > 3, 10.0)
    x0 = np.array(states[-1].position)
    names = list(load_settings(EXAMPLE).joint_names)
    for msg, match in ((JointState(name=names[:4], position=[1.1] * 4), "lacks joint(s) lambda"),
                       (JointState(name=names, position=[1.1, float("nan"), 1.1, 0.1, 0.1]), "NaN"),
                       (JointState(name=names, velocity=[0.0] * 5), "0 position values for 5 names")):
        h.spin_for(0.2)                                           # past the rejections' diagnostics throttle
        n = len(diags)
        h.publish("sim/joint_commands", msg)
        assert h.spin_until(lambda: any(d.status and "upu5dof_sim" in d.status[0].name and match in
                                        d.status[0].message for d in diags[n:]), 5.0), match
    np.testing.assert_allclose(states[-1].position, x0, atol=1e-4)


def test_readme_recipes_are_current():
    """Regression: the README's JTC velocity recipe lacked ff_velocity_scale, the launcher usage
    lacked --sim, the console scripts lacked upu5dof_sim, and the Quick start's offline pose was outside the
    limits."""
    import re
    from importlib.metadata import entry_points
    readme = (ROOT / "README.md").read_text()
    manual = (ROOT / "docs" / "nodes.md").read_text()                  # the recipes moved there from the README
    velocity_row = next(line for line in manual.splitlines() if line.startswith("| velocity |"))
    assert "ff_velocity_scale: 1.0" in velocity_row
    usage = re.search(r"`upu5dof_launch \[--params-file FILE\] \[([^\]]*)\]", readme).group(1)
    assert usage == "--demo | --sim | --plan | --machine PROGRAM"
    scripts = {e.name for e in entry_points(group="console_scripts") if e.value.startswith("upu5dof_ros.nodes.")}
    listed = re.search(r"also console scripts of their own: (.*?)\. With", readme, re.S).group(1)
    assert set(re.findall(r"`(upu5dof_\w+)`", listed)) == scripts
    offline = re.search(r"Offline, without ROS: `\.venv/bin/upu5dof (inverse [^`]*)`", readme).group(1)
    out = cli(*offline.split())
    assert out.returncode == 0 and "outside limits" not in out.stdout, out.stdout
