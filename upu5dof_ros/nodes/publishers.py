"""Every topic the three nodes publish on, in one table (the base node adds /diagnostics and markers): the node's
name, the attribute that holds the publisher, the message type, the topic and its QoS profile (nodes.qos)."""
from __future__ import annotations

from geometry_msgs.msg import AccelStamped, PoseArray, PoseStamped, TwistStamped, WrenchStamped
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray, String
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from . import qos

PUBLISHERS = (
    ("upu5dof_inverse", "command_pub", JointTrajectory, "actuator/command", qos.OUT),
    ("upu5dof_inverse", "setpoint_pub", JointState, "actuator/setpoint", qos.OUT),
    ("upu5dof_inverse", "constraint_pub", WrenchStamped, "constraint/wrench", qos.OUT),
    ("upu5dof_inverse", "controller_pub", JointTrajectory, "controller/joint_trajectory", qos.OUT),
    ("upu5dof_inverse", "commands_pub", Float64MultiArray, "controller/commands", qos.OUT),
    ("upu5dof_inverse", "plan_command_pub", JointTrajectory, "actuator/command", qos.PLAN_OUT),
    ("upu5dof_inverse", "plan_controller_pub", JointTrajectory, "controller/joint_trajectory", qos.PLAN_OUT),
    ("upu5dof_inverse", "clearance_pub", Float64, "platform/clearance", qos.OUT),
    ("upu5dof_inverse", "servo_status_pub", String, "servo/status", qos.LATCHED),
    ("upu5dof_inverse", "deflection_pub", TwistStamped, "tool/deflection", qos.OUT),   # nodes.tool_outputs
    ("upu5dof_forward", "pose_pub", PoseStamped, "platform/pose", qos.OUT),
    ("upu5dof_forward", "twist_pub", TwistStamped, "platform/twist", qos.OUT),
    ("upu5dof_forward", "accel_pub", AccelStamped, "platform/accel", qos.OUT),
    ("upu5dof_forward", "traj_pub", MultiDOFJointTrajectory, "platform/trajectory", qos.OUT),
    ("upu5dof_forward", "modes_pub", PoseArray, "platform/assembly_modes", qos.OUT),
    ("upu5dof_forward", "joints_pub", JointState, "platform/joint_states", qos.OUT),
    ("upu5dof_forward", "tool_pose_pub", PoseStamped, "tool/pose", qos.OUT),           # nodes.tool_outputs
    ("upu5dof_forward", "stop_pub", Bool, "emergency_stop", qos.OUT),       # motion.stop_on_following_error
    ("upu5dof_sim", "joints_pub", JointState, "joint_states", qos.OUT),
    ("upu5dof_sim", "platform_pub", JointState, "platform/joint_states", qos.OUT),
    ("upu5dof_sim", "clock_pub", Clock, "/clock", qos.OUT),
)


def create_publishers(node, node_name: str) -> None:
    """The publishers of node_name's rows, as the node's attributes."""
    for name, attribute, msg_type, topic, profile in PUBLISHERS:
        if name == node_name:
            setattr(node, attribute, node.create_publisher(msg_type, topic, profile))
