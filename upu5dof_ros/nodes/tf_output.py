"""base_frame -> platform_frame on /tf where tf2_msgs is importable (every apt or source ROS install; it is not
on PyPI, so a PyPI-only install logs one INFO line and sends nothing)."""
from __future__ import annotations

from typing import Sequence

from geometry_msgs.msg import TransformStamped

from . import qos
from .messages import fill_transform

try:
    from tf2_msgs.msg import TFMessage
except ImportError:                     # ROS 2 from PyPI wheels: no tf2_msgs
    TFMessage = None


class TfOutput:
    """Broadcasts the tracked platform pose as a transform (like tf2_ros.TransformBroadcaster, without tf2_ros)."""

    def __init__(self, node) -> None:
        self.node = node
        self.pub = None
        if TFMessage is None:
            node.get_logger().info("tf2_msgs is not installed: no /tf broadcast (platform/pose and "
                                   "platform/joint_states carry the pose)")
            return
        self.pub = node.create_publisher(TFMessage, "/tf", qos.OUT)
        self.msg = TFMessage(transforms=[TransformStamped()])

    def send(self, stamp, position: Sequence[float], quaternion: Sequence[float]) -> None:
        if self.pub is None or not self.node.wanted(self.pub):
            return
        t = self.msg.transforms[0]
        t.header.stamp = stamp
        t.header.frame_id, t.child_frame_id = self.node.settings.base_frame, self.node.settings.platform_frame
        fill_transform(t.transform, position, quaternion)
        self.pub.publish(self.msg)
