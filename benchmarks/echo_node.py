"""Echo nodes for the transport floor: the same executor, runner, QoS and output message types as the project's
nodes, and no kinematics.

echo/pose (PoseStamped) -> echo/command (JointTrajectory, one point with positions, velocities, accelerations and
effort of 5 joints, as actuator/command); echo/joint_states (JointState) -> echo/pose_out (PoseStamped, as
platform/pose). The input's header stamp is copied; the output objects are preallocated, as in our nodes.
"""
from __future__ import annotations

import array
import sys
from pathlib import Path

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from upu5dof_ros.nodes.common import qos  # noqa: E402
from upu5dof_ros.nodes.common.runner import run_node  # noqa: E402

NAMES = ["r1", "r2", "r3", "alpha", "lambda"]


class EchoNode(Node):
    def __init__(self) -> None:
        super().__init__("upu5dof_echo")
        self.command = JointTrajectory(joint_names=NAMES, points=[JointTrajectoryPoint()])
        self.command.header.frame_id = "base_link"
        self.pose = PoseStamped()
        self.pose.header.frame_id = "base_link"
        self.command_pub = self.create_publisher(JointTrajectory, "echo/command", qos.OUT)
        self.pose_pub = self.create_publisher(PoseStamped, "echo/pose_out", qos.OUT)
        self.create_subscription(PoseStamped, "echo/pose", self.on_pose, qos.STREAM_IN)
        self.create_subscription(JointState, "echo/joint_states", self.on_joints, qos.STREAM_IN)

    def on_pose(self, msg: PoseStamped) -> None:
        p, o = msg.pose.position, msg.pose.orientation
        values = array.array("d", (p.x, p.y, p.z, o.x, o.y))
        self.command.header.stamp = msg.header.stamp
        point = self.command.points[0]
        point.positions = point.velocities = point.accelerations = point.effort = values
        self.command_pub.publish(self.command)

    def on_joints(self, msg: JointState) -> None:
        v = msg.position
        self.pose.header.stamp = msg.header.stamp
        self.pose.pose.position.x, self.pose.pose.position.y, self.pose.pose.position.z = v[0], v[1], v[2]
        self.pose.pose.orientation.x, self.pose.pose.orientation.w = 0.0, 1.0
        self.pose_pub.publish(self.pose)


if __name__ == "__main__":
    sys.exit(run_node(EchoNode))
