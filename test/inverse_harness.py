"""The inverse node's test harness: one InverseNode per test module through real DDS, and the message helpers
the inverse-node tests share (test_inverse_node.py, test_inverse_plans.py, test_tool_path.py)."""

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from helpers import GEOM
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from ros_harness import Harness
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.nodes.inverse.node import InverseNode
from upu5dof_ros.nodes.common.messages import fill_pose, fill_twist, fill_wrench

HOME = np.array([0.15, 0.0, 0.2, 0.0, 1.1])
QD = np.array([0.1, -0.05, 0.08, 0.02, -0.01])
QDD = np.array([-0.05, 0.04, 0.02, -0.01, 0.01])


@pytest.fixture(scope="module")
def h():
    rclpy.init()
    harness = Harness(InverseNode())
    yield harness
    harness.close()
    rclpy.shutdown()


@pytest.fixture(autouse=True)
def fresh(h):
    h.call(SetBool, "/upu5dof_inverse/enable", SetBool.Request(data=True))
    set_params(h, [Parameter("constraint_policy", value="reject")])
    h.call(Trigger, "/upu5dof_inverse/reset", Trigger.Request())
    yield


def set_params(h, params):
    req = SetParameters.Request(parameters=[p.to_parameter_msg() for p in params])
    return h.call(SetParameters, "/upu5dof_inverse/set_parameters", req).results


def pose_msg(q, stamp_sec=1, frame="base_link", position=None, quat=None, geom=GEOM):
    pos, qx = q_to_position_quaternion(geom, q)
    msg = PoseStamped()
    msg.header.stamp, msg.header.frame_id = Time(sec=stamp_sec, nanosec=500), frame
    fill_pose(msg.pose, pos if position is None else position, qx if quat is None else quat)
    return msg


def stamped(cls, field, values, frame="base_link"):
    msg = cls()
    msg.header.frame_id = frame
    target = getattr(msg, field)
    if cls is WrenchStamped:
        fill_wrench(target, values[:3], values[3:])
    else:
        fill_twist(target, values)
    return msg


def send_pose(h, msg, topic="actuator/command"):
    box = h.collect(JointTrajectory, topic)
    n = len(box)
    h.publish("target/pose", msg)
    return h.wait_new(box, n)[-1]


def expect_rejection(h, msg, match, topic="target/pose"):
    """Publish a bad message: no command comes out, diagnostics say ERROR with the reason, rejected grows."""
    cmds = h.collect(JointTrajectory, "actuator/command")
    diags = h.collect(DiagnosticArray, "/diagnostics")
    n_cmd, n_diag = len(cmds), len(diags)
    h.publish(topic, msg)

    def seen():
        return any(d.status[0].level == b"\x02" and match in d.status[0].message for d in diags[n_diag:]
                   if d.status and "upu5dof_inverse" in d.status[0].name)
    assert h.spin_until(seen, 5.0), f"no ERROR diagnostics containing {match!r}"
    h.spin_for(0.1)
    assert len(cmds) == n_cmd
    status = [d for d in diags if d.status and "upu5dof_inverse" in d.status[0].name][-1].status[0]
    assert int(dict((v.key, v.value) for v in status.values)["rejected"]) >= 1
