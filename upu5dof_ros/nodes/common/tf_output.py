"""base_frame -> platform_frame on /tf, when `tf.publish` is true and tf2_msgs is importable (every apt or source
ROS install; it is not on PyPI, so a PyPI-only install logs one INFO line and sends nothing). Turn it off when
robot_state_publisher builds the tree from platform/joint_states: `platform` would otherwise have two parents."""
from __future__ import annotations

from typing import Sequence

from geometry_msgs.msg import TransformStamped

from . import qos
from .messages import fill_transform

try:
    from tf2_msgs.msg import TFMessage
except ImportError:                     # ROS 2 from PyPI wheels: no tf2_msgs
    TFMessage = None

#: The INFO lines that say why no /tf is sent.
TF_OFF = "tf.publish is false: no /tf broadcast (robot_state_publisher or another node owns the tree)"
TF_MISSING = "tf2_msgs is not installed: no /tf broadcast (platform/pose and platform/joint_states carry the pose)"


class TfOutput:
    """Broadcasts the tracked platform pose as a transform (like tf2_ros.TransformBroadcaster, without tf2_ros)."""

    def __init__(self, node) -> None:
        self.node = node
        self.pub = None
        self.msg = None
        self.publish = None
        self.configure(node.settings.tf_publish)

    def configure(self, publish: bool) -> None:
        """Create or remove the /tf publisher for a new value of tf.publish (one INFO line when there is none)."""
        if publish == self.publish:
            return
        self.publish = publish
        node = self.node
        if publish and self.pub is None:
            if TFMessage is None:
                node.get_logger().info(TF_MISSING)
                return
            self.pub = node.create_publisher(TFMessage, "/tf", qos.OUT)
            self.msg = TFMessage(transforms=[TransformStamped()])
        elif not publish:
            if self.pub is not None:
                node.destroy_publisher(self.pub)
                self.pub = None
            node.get_logger().info(TF_OFF)

    def send(self, stamp, position: Sequence[float], quaternion: Sequence[float]) -> None:
        if self.pub is None or not self.node.wanted(self.pub):
            return
        t = self.msg.transforms[0]
        t.header.stamp = stamp
        t.header.frame_id, t.child_frame_id = self.node.settings.base_frame, self.node.settings.platform_frame
        fill_transform(t.transform, position, quaternion)
        self.pub.publish(self.msg)
