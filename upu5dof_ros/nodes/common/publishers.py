"""Every topic the three nodes publish on, declared once (the base node adds /diagnostics and markers): one class per
node whose constants are its topics (message type, name, QoS profile of nodes.common.qos). Each node creates its
publishers
as explicit attributes, `self.command_pub = InverseTopics.COMMAND.create(self)`, so that an editor or a type
checker sees every one of them."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

from geometry_msgs.msg import AccelStamped, PoseArray, PoseStamped, TwistStamped, WrenchStamped
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from . import qos


@dataclass(frozen=True)
class Topic:
    """One output: its message type, its (relative) topic name and its QoS profile."""

    msg_type: type
    name: str
    profile: QoSProfile

    def create(self, node) -> Publisher:
        """The publisher of this topic on `node`."""
        return node.create_publisher(self.msg_type, self.name, self.profile)


class InverseTopics:
    """upu5dof_inverse's outputs (a plan's outputs have publishers of their own on the same topics: PLAN_OUT)."""

    COMMAND = Topic(JointTrajectory, "actuator/command", qos.OUT)
    SETPOINT = Topic(JointState, "actuator/setpoint", qos.OUT)
    CONSTRAINT = Topic(WrenchStamped, "constraint/wrench", qos.OUT)
    CONTROLLER = Topic(JointTrajectory, "controller/joint_trajectory", qos.OUT)
    COMMANDS = Topic(Float64MultiArray, "controller/commands", qos.OUT)
    PLAN_COMMAND = Topic(JointTrajectory, "actuator/command", qos.PLAN_OUT)
    PLAN_CONTROLLER = Topic(JointTrajectory, "controller/joint_trajectory", qos.PLAN_OUT)
    CLEARANCE = Topic(Float64, "platform/clearance", qos.OUT)
    SERVO_STATUS = Topic(String, "servo/status", qos.LATCHED)
    DEFLECTION = Topic(TwistStamped, "tool/deflection", qos.OUT)            # nodes.common.tool_outputs


class ForwardTopics:
    """upu5dof_forward's outputs (tf: nodes.common.tf_output, /tf_static: nodes.common.tool_outputs)."""

    POSE = Topic(PoseStamped, "platform/pose", qos.OUT)
    TWIST = Topic(TwistStamped, "platform/twist", qos.OUT)
    ACCEL = Topic(AccelStamped, "platform/accel", qos.OUT)
    TRAJECTORY = Topic(MultiDOFJointTrajectory, "platform/trajectory", qos.OUT)
    MODES = Topic(PoseArray, "platform/assembly_modes", qos.OUT)
    JOINTS = Topic(JointState, "platform/joint_states", qos.OUT)
    TOOL_POSE = Topic(PoseStamped, "tool/pose", qos.OUT)                      # nodes.common.tool_outputs
    STOP = Topic(Bool, "emergency_stop", qos.OUT)                             # motion.stop_on_following_error


class SimTopics:
    """upu5dof_sim's outputs."""

    JOINTS = Topic(JointState, "joint_states", qos.OUT)
    PLATFORM = Topic(JointState, "platform/joint_states", qos.OUT)
    CLOCK = Topic(Clock, "/clock", qos.OUT)


def topics(node_topics: type) -> Tuple[Tuple[str, Topic], ...]:
    """(constant name, Topic) of every output a node's class above declares, in declaration order."""
    return tuple((k, v) for k, v in vars(node_topics).items() if isinstance(v, Topic))
