"""The tool's outputs through real DDS (machining, stiffness): the forward node's tool/pose in the part frame and the
inverse node's tool/deflection under target/wrench, each only while subscribed; the tool frame's axes."""
import contextlib
import math

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from helpers import GEOM, PAPER_WRENCH
from rclpy.parameter import Parameter
from ros_harness import RELIABLE, Harness
from sensor_msgs.msg import JointState
from std_msgs.msg import Header
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from upu5dof_ros.core.inverse import actuator_positions
from upu5dof_ros.core.pose import matrix_from_quaternion, q_to_position_quaternion, rotation_matrix
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.core.stiffness import StiffnessModel, stiffness
from upu5dof_ros.core.tool import Tool
from upu5dof_ros.core.tool_frame import tool_rotation
from upu5dof_ros.core.tool_kinematics import tool_pose
from upu5dof_ros.nodes.forward.node import ForwardNode
from upu5dof_ros.nodes.inverse.node import InverseNode
from upu5dof_ros.nodes.common.messages import fill_pose, fill_wrench

HOME = np.array([0.15, 0.0, 0.2, 0.0, 1.1])
Q = HOME + np.array([0.08, -0.06, 0.1, 0.03, -0.02])
NAMES = ["r1", "r2", "r3", "alpha", "lambda"]
AXIS = np.array([0.1, 0.2, -1.0]) / np.linalg.norm([0.1, 0.2, -1.0])
OFFSET = [0.02, -0.01, 0.12]
PART_AXIS, PART_ANGLE = np.array([1.0, 0.2, -0.1]) / np.linalg.norm([1.0, 0.2, -0.1]), 2.9   # rad
PART_POSITION = [0.05, 0.1, 1.25]


def _part_quaternion():
    return [*(PART_AXIS * math.sin(PART_ANGLE / 2)).tolist(), math.cos(PART_ANGLE / 2)]


@pytest.fixture(scope="module")
def h():
    rclpy.init()
    fwd = ForwardNode(parameter_overrides=[Parameter("tool.offset", value=OFFSET),
                                           Parameter("tool.axis", value=AXIS.tolist()),
                                           Parameter("workpiece.position", value=PART_POSITION),
                                           Parameter("workpiece.orientation", value=_part_quaternion())])
    harness = Harness(fwd, InverseNode())
    harness.fwd, harness.inv = harness.nodes
    yield harness
    harness.close()
    rclpy.shutdown()


@pytest.fixture(autouse=True)
def fresh(h):
    h.call(Trigger, "/upu5dof_forward/reset", Trigger.Request())
    h.call(Trigger, "/upu5dof_inverse/reset", Trigger.Request())


@contextlib.contextmanager
def subscribed(h, node, publisher, msg_type, topic):
    """A subscription of the test's own to topic, held until the block ends; waits (on the node's state) until the
    node counts it, and after the block until the node no longer does."""
    box = []
    sub = h.client.create_subscription(msg_type, topic, box.append, RELIABLE)
    assert h.spin_until(lambda: node.wanted(publisher), 5.0), f"{node.get_name()} does not see a {topic} subscriber"
    try:
        yield box
    finally:
        h.client.destroy_subscription(sub)
        assert h.spin_until(lambda: not node.wanted(publisher), 5.0)


def joint_state(q, stamp):
    return JointState(header=Header(stamp=Time(sec=stamp)), name=NAMES, position=actuator_positions(GEOM, q).tolist())


def send_state(h, q, stamp):
    poses = h.collect(PoseStamped, "platform/pose")
    n = len(poses)
    h.publish("joint_states", joint_state(q, stamp))
    return h.wait_new(poses, n)[-1]


def target(q, stamp):
    msg = PoseStamped()
    msg.header.stamp, msg.header.frame_id = Time(sec=stamp), "base_link"
    fill_pose(msg.pose, *q_to_position_quaternion(GEOM, q))
    return msg


def send_target(h, q, stamp):
    cmds = h.collect(JointTrajectory, "actuator/command")
    n = len(cmds)
    h.publish("target/pose", target(q, stamp))
    return h.wait_new(cmds, n)[-1]


def rodrigues(u, angle):
    K = np.array([[0.0, -u[2], u[1]], [u[2], 0.0, -u[0]], [-u[1], u[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


def test_nothing_is_built_while_nobody_subscribes(h):
    fwd, inv = h.fwd, h.inv
    assert fwd.tool_pose_pub.get_subscription_count() == 0 and inv.deflection_pub.get_subscription_count() == 0
    count, defl_count, defl_last = fwd.tool_output.count, inv.deflection.count, inv.deflection.last
    h.publish("target/wrench", wrench_msg(PAPER_WRENCH))
    assert h.spin_until(lambda: "wrench" in inv._latest)
    for k in range(3):
        send_state(h, Q, 30 + k)
        send_target(h, Q, 30 + k)
    assert fwd.tool_output.count == count
    assert inv.deflection.count == defl_count and inv.deflection.last == defl_last      # not even looked at


def test_tool_pose_is_the_tip_and_axis_in_the_part_frame(h):
    tool = Tool(offset=OFFSET, axis=AXIS)
    R_wp, t_wp = rodrigues(PART_AXIS, PART_ANGLE), np.array(PART_POSITION)
    with subscribed(h, h.fwd, h.fwd.tool_pose_pub, PoseStamped, "tool/pose") as box:
        for k, q in enumerate((HOME, Q)):
            n = len(box)
            send_state(h, q, 40 + k)
            msg = h.wait_new(box, n)[-1]
            assert msg.header.frame_id == "workpiece" and msg.header.stamp.sec == 40 + k
            tip, axis = tool_pose(GEOM, tool, q)
            p, o = msg.pose.position, msg.pose.orientation
            np.testing.assert_allclose([p.x, p.y, p.z], R_wp.T @ (tip - t_wp), atol=1e-12)
            R_msg = matrix_from_quaternion(np.array([o.x, o.y, o.z, o.w]))
            np.testing.assert_allclose(R_msg[:, 2], R_wp.T @ axis, atol=1e-12)       # z: the tool axis
            R = rotation_matrix(*q[:3])
            x = np.array([1.0, 0.0, 0.0]) - AXIS[0] * AXIS        # the platform's x, perpendicular to the axis
            np.testing.assert_allclose(R_msg[:, 0], R_wp.T @ R @ (x / np.linalg.norm(x)), atol=1e-12)
            np.testing.assert_allclose(R_msg.T @ R_msg, np.eye(3), atol=1e-12)
            assert np.linalg.det(R_msg) == pytest.approx(1.0, abs=1e-12)
    count = h.fwd.tool_output.count
    send_state(h, Q, 50)
    assert h.fwd.tool_output.count == count                    # unsubscribed again: not built


def wrench_msg(values):
    msg = WrenchStamped()
    msg.header.frame_id = "base_link"
    fill_wrench(msg.wrench, values[:3], values[3:])
    return msg


def vec6(t):
    return np.array([t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z])


def deflection_of(h, box, q, first_stamp):
    """Send q until a tool/deflection of one of those set-points comes (it is rate-limited): that message."""
    for k in range(50):
        n = len(box)
        send_target(h, q, first_stamp + k)
        if h.spin_until(lambda: len(box) > n, 0.2):
            assert box[-1].header.stamp.sec >= first_stamp
            return box[-1]
    raise AssertionError("no tool/deflection arrived")


def test_tool_deflection_is_the_stiffness_models_under_the_present_wrench(h):
    inv = h.inv
    settings = inv.settings
    assert settings.stiffness == StiffnessModel() and settings.bodies.tool == Tool()
    with subscribed(h, inv, inv.deflection_pub, TwistStamped, "tool/deflection") as box:
        msg = deflection_of(h, box, Q, 100)                     # no wrench yet: no deflection
        assert msg.header.frame_id == "base_link"
        np.testing.assert_array_equal(vec6(msg.twist), np.zeros(6))
        h.publish("target/wrench", wrench_msg(PAPER_WRENCH))
        assert h.spin_until(lambda: "wrench" in inv._latest)
        msg = deflection_of(h, box, Q, 200)
        # target/wrench acts at o: the same load at the tip p = o + R d has the torque T - (R d) x F
        F, T = PAPER_WRENCH[:3], PAPER_WRENCH[3:]
        r = rotation_matrix(*Q[:3]) @ np.asarray(Tool().offset)
        ref = stiffness(GEOM, StiffnessModel(), Tool(), Q, np.concatenate([F, T - np.cross(r, F)])).deflection
        got = vec6(msg.twist)
        assert np.all(np.isfinite(got)) and np.linalg.norm(ref[:3]) > 1e-6
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-12 * np.linalg.norm(ref))
        h.publish("target/wrench", wrench_msg(np.zeros(6)))      # a zero wrench: zero deflection
        assert h.spin_until(lambda: not np.any(inv._latest["wrench"][0]))
        np.testing.assert_array_equal(vec6(deflection_of(h, box, Q, 300).twist), np.zeros(6))


def test_no_deflection_at_a_singular_pose(h):
    sol = solve_inverse(GEOM, np.array([0.0, 0.2, 0.0, 0.0, 1.1]))       # alpha = lambda = 0: the singular slice
    assert not sol.regular
    assert h.inv.deflection.deflection(sol, PAPER_WRENCH) is None
    assert "singular" in h.inv.deflection.skipped


def test_the_tool_frames_axes():
    rng = np.random.default_rng(28)
    for axis in [*rng.normal(size=(20, 3)), [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]]:
        a = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
        Rt = tool_rotation(Tool(axis=a.tolist()))
        np.testing.assert_allclose(Rt.T @ Rt, np.eye(3), atol=1e-12)
        assert np.linalg.det(Rt) == pytest.approx(1.0, abs=1e-12)
        np.testing.assert_allclose(Rt[:, 2], a, atol=1e-12)
        ref = np.array([0.0, 1.0, 0.0]) if abs(a[0]) > 1.0 - 1e-6 else np.array([1.0, 0.0, 0.0])
        assert np.dot(Rt[:, 0], ref) > 0.0 and abs(np.dot(np.cross(ref, a), Rt[:, 0])) < 1e-12   # in span(ref, a)
    np.testing.assert_allclose(tool_rotation(Tool()), np.diag([1.0, -1.0, -1.0]), atol=1e-15)


def test_static_frames_with_a_stand_in_for_tf2_msgs(monkeypatch):
    """tf2_msgs is not on PyPI: the /tf_static message is checked with a stand-in type and a stand-in node."""
    from upu5dof_ros.config import load_settings
    from upu5dof_ros.nodes.common import tool_outputs

    class TFMessage:
        def __init__(self, transforms):
            self.transforms = transforms

    class Node:
        settings = load_settings()
        sent = []

        def create_publisher(self, msg_type, topic, profile):
            assert msg_type is TFMessage and topic == "/tf_static" and profile is tool_outputs.TF_STATIC
            return type("Pub", (), {"publish": lambda _, msg: self.sent.append(msg)})()

        def get_clock(self):
            return rclpy.clock.Clock()

    monkeypatch.setattr(tool_outputs, "TFMessage", TFMessage)
    node = Node()
    out = tool_outputs.ToolPoseOutput(node)
    out.configure(node.settings)                                  # unchanged: not sent again
    assert len(node.sent) == 1
    (part, tool) = node.sent[0].transforms
    assert (part.header.frame_id, part.child_frame_id) == ("base_link", "workpiece")
    assert (tool.header.frame_id, tool.child_frame_id) == ("platform", "tool")
    r = part.transform.rotation
    np.testing.assert_allclose([r.x, r.y, r.z, r.w], [1.0, 0.0, 0.0, 0.0])        # half a turn about x
    t, r = tool.transform.translation, tool.transform.rotation
    np.testing.assert_allclose([t.x, t.y, t.z], Tool().offset)
    np.testing.assert_allclose(matrix_from_quaternion(np.array([r.x, r.y, r.z, r.w])), np.diag([1.0, -1.0, -1.0]),
                               atol=1e-15)
