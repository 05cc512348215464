"""A trivial echo node for the transport floor: same QoS, executor and runner as the project's nodes.

echo/pose (PoseStamped) -> echo/pose_out; echo/joint_states (JointState) -> echo/joint_states_out (header copied).
"""
from __future__ import annotations

import sys
from pathlib import Path

from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from upu5dof_ros.nodes import qos  # noqa: E402
from upu5dof_ros.nodes.runner import run_node  # noqa: E402


class EchoNode(Node):
    def __init__(self) -> None:
        super().__init__("upu5dof_echo")
        for kind, typ in (("pose", PoseStamped), ("joint_states", JointState)):
            pub = self.create_publisher(typ, f"echo/{kind}_out", qos.OUT)
            self.create_subscription(typ, f"echo/{kind}", lambda msg, pub=pub: pub.publish(msg), qos.STREAM_IN)


if __name__ == "__main__":
    sys.exit(run_node(EchoNode))
