"""The jog tests' harness (test_jog_frames, test_jog_status, test_actuator_jog): one InverseNode with servo.enabled
through real DDS, its actuator/command and servo/status recorded in-process as published (with the monotonic time
of each), and message helpers. Every wait is bounded by a deadline."""
from __future__ import annotations

import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from ros_harness import Harness
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from upu5dof_ros.config import load_settings
from upu5dof_ros.nodes.common.messages import fill_twist

SETTINGS = load_settings()
DT = 1.0 / SETTINGS.servo.rate
V_LIM, A_LIM = SETTINGS.actuator_limits.array("velocity"), SETTINGS.actuator_limits.array("acceleration")
HOME = np.array(SETTINGS.home)


class Recorder(list):
    """(time.monotonic(), message) of everything a publisher publishes, in order (a busy harness cannot lose one;
    subscribers still get every message through DDS)."""

    def __init__(self, publisher, convert=lambda msg: msg):
        super().__init__()
        self._publish, self._convert = publisher.publish, convert
        publisher.publish = self._record

    def _record(self, msg):
        self.append((time.monotonic(), self._convert(msg)))
        self._publish(msg)


def jog_node(parameters=()):
    """A module fixture's body: rclpy, an InverseNode with servo.enabled (and `parameters`) in a Harness with
    `node`, `sent` (actuator/command points) and `states` (servo/status strings); ended after the module."""
    from upu5dof_ros.nodes.inverse.node import InverseNode
    rclpy.init()
    node = InverseNode(parameter_overrides=[Parameter("servo.enabled", value=True), *parameters])
    h = Harness(node)
    h.node = node
    h.sent = Recorder(node.command_pub, lambda raw: deserialize_message(raw, JointTrajectory).points[0])
    h.states = Recorder(node.servo_status_pub, lambda msg: msg.data)
    h.diags = h.collect(DiagnosticArray, "/diagnostics")
    try:
        yield h
    finally:
        h.close()
        rclpy.shutdown()


def twist_msg(v, frame="base_link") -> TwistStamped:
    msg = TwistStamped()
    msg.header.frame_id = frame
    fill_twist(msg.twist, np.asarray(v, dtype=float))
    return msg


def jog_msg(names, velocities, **fields) -> JointState:
    return JointState(name=list(names), velocity=[float(v) for v in velocities], **fields)


def stream(h, topic: str, msg, seconds: float, period: float = 0.02) -> None:
    """Publish msg every `period` s for `seconds` (a teleop device's stream, well within servo.timeout)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        h.publish(topic, msg)
        h.spin_for(period)


def stream_until(h, topic: str, msg, cond, timeout: float = 10.0, period: float = 0.02) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        h.publish(topic, msg)
        h.spin_for(period)
    return cond()


def points(h, start: int = 0):
    """(positions, velocities, monotonic times) of the actuator/command set-points from index `start`."""
    rec = h.sent[start:]
    return (np.array([p.positions for _, p in rec]).reshape(-1, 5),
            np.array([p.velocities for _, p in rec]).reshape(-1, 5), np.array([t for t, _ in rec]))


def settle(h, timeout: float = 5.0) -> None:
    """Wait (no command streamed) until the jog is at rest and sends nothing."""
    assert h.spin_until(lambda: h.node.jogger.at_rest, timeout), "the jog did not come to rest"
    h.spin_for(2 * SETTINGS.servo.timeout)


def reset(h) -> None:
    """At rest, then ~/reset: the next jog starts from home, at rest, with nothing refused."""
    settle(h)
    h.call(Trigger, "/upu5dof_inverse/reset", Trigger.Request())
    assert h.spin_until(lambda: h.node.jog_status.state == "stopped", 2.0)


def statuses(h, start: int = 0):
    """The inverse node's diagnostic statuses received from index `start`: [(level byte, message)]."""
    return [(s.level, s.message) for d in h.diags[start:] for s in d.status if "upu5dof_inverse" in s.name]
