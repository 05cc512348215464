"""The tool's outputs (machining and stiffness): the forward node's `tool/pose` and tool frames on /tf_static, the
inverse node's `tool/deflection`. Each is built only while someone subscribes (the nodes run at 1 kHz).

- `tool/pose` (geometry_msgs/PoseStamped, frame description.prefix + `workpiece`): the tool frame
  (core.tool_frame: origin the tip, z the tool axis, x the platform's x projected perpendicular to it) in the part
  frame, for the tracked pose published on platform/pose.
- /tf_static (with tf.publish and where tf2_msgs is importable, as nodes.common.tf_output): base_frame -> `workpiece`
  (the part frame, workpiece.*) and platform_frame -> `tool` (tool.*), both constant; sent once, latched, and again
  when the parameters change.
- `tool/deflection` (geometry_msgs/TwistStamped, base frame): linear = the tip's dp (m), angular = dtheta (rad)
  under the present target/wrench (the load at o moved to the tip: [F; T - r x F], r = R tool.offset), from
  core.stiffness.stiffness_at of the commanded set-point; at most every DEFLECTION_DIVIDER / motion.rate s (it
  costs about 100 us); zero without a wrench; nothing at a singular pose.
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np
from geometry_msgs.msg import PoseStamped, TransformStamped, TwistStamped
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ...core.errors import Upu5dofError
from ...core.solution import InverseSolution
from ...core.stiffness import stiffness_at
from ...core.tool_frame import tool_in_part, tool_transform
from .messages import fill_pose, fill_transform, fill_twist
from .tf_output import TFMessage

#: The frames' names (description.prefix goes in front, as for the URDF's links).
WORKPIECE_FRAME, TOOL_FRAME = "workpiece", "tool"
#: tool/deflection is computed at most at motion.rate / DEFLECTION_DIVIDER (100 Hz by default).
DEFLECTION_DIVIDER = 10.0
#: /tf_static's QoS, as tf2_ros.StaticTransformBroadcaster's: reliable, transient local (latched), depth 1.
TF_STATIC = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1, reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)


class ToolPoseOutput:
    """The forward node's tool/pose and its tool frames on /tf_static (the publisher `node.tool_pose_pub`)."""

    def __init__(self, node) -> None:
        self.node = node
        self.msg = PoseStamped()
        self.static_pub = None
        self.static_sent = None                       # the transforms last latched on /tf_static
        self.count = 0                                # tool/pose messages published (tests read it)
        self.configure(node.settings)

    def configure(self, settings) -> None:
        """New parameters: the frame id, and the static frames (re)sent when tf.publish and they changed."""
        self.msg.header.frame_id = settings.description_prefix + WORKPIECE_FRAME
        if not (settings.tf_publish and TFMessage is not None):
            if self.static_pub is not None:
                self.node.destroy_publisher(self.static_pub)
                self.static_pub, self.static_sent = None, None
            return
        if self.static_pub is None:
            self.static_pub = self.node.create_publisher(TFMessage, "/tf_static", TF_STATIC)
        bodies, p = settings.bodies, settings.description_prefix
        frames = ((settings.base_frame, p + WORKPIECE_FRAME, bodies.workpiece.position, bodies.workpiece.orientation),
                  (settings.platform_frame, p + TOOL_FRAME, *(x.tolist() for x in tool_transform(bodies.tool))))
        if frames == self.static_sent:
            return
        msg = TFMessage(transforms=[])
        stamp = self.node.get_clock().now().to_msg()
        for parent, child, translation, rotation in frames:
            t = TransformStamped()
            t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
            fill_transform(t.transform, np.asarray(translation, dtype=float), np.asarray(rotation, dtype=float))
            msg.transforms.append(t)
        self.static_pub.publish(msg)
        self.static_sent = frames

    def send(self, stamp, position, quaternion) -> None:
        """tool/pose of the platform pose (o's position, quaternion xyzw; base frame) while anyone subscribes."""
        node = self.node
        if not node.wanted(node.tool_pose_pub):
            return
        bodies = node.settings.bodies
        tip, quat = tool_in_part(bodies.tool, bodies.workpiece, position, quaternion)
        if not (np.all(np.isfinite(tip)) and np.all(np.isfinite(quat))):
            return
        self.msg.header.stamp = stamp
        fill_pose(self.msg.pose, tip, quat)
        node.tool_pose_pub.publish(self.msg)
        self.count += 1


class DeflectionOutput:
    """The inverse node's tool/deflection (the publisher `node.deflection_pub`), rate-limited."""

    def __init__(self, node) -> None:
        self.node = node
        self.msg = TwistStamped()
        self.last = -math.inf                         # node.now_s() of the latest one computed
        self.count = 0                                # tool/deflection messages published (tests read it)
        self.skipped: Optional[str] = None            # why the latest due one was not published

    def due(self) -> bool:
        node = self.node
        if not node.wanted(node.deflection_pub):
            return False
        now = node.now_s()
        if 0.0 <= now - self.last < DEFLECTION_DIVIDER / node.settings.motion_rate:   # (a clock set back: again)
            return False
        self.last = now
        return True

    def send(self, stamp, sol: InverseSolution) -> None:
        """tool/deflection of a commanded set-point under the present target/wrench, when due."""
        if not self.due():
            return
        node = self.node
        deflection = self.deflection(sol, node.motion.now().wrench)
        if deflection is None:
            return
        self.msg.header.stamp, self.msg.header.frame_id = stamp, node.settings.base_frame
        fill_twist(self.msg.twist, deflection)
        node.deflection_pub.publish(self.msg)
        self.count += 1

    def deflection(self, sol: InverseSolution, wrench) -> Optional[np.ndarray]:
        """[dp; dtheta] (6,) of the tip under `wrench` [F; T about o] (None: zero), or None (skipped, why in
        `skipped`) at a singular pose or when it is not finite."""
        if not sol.regular:
            self.skipped = "singular pose: no stiffness"
            return None
        if wrench is None or not np.any(wrench):
            self.skipped = None
            return np.zeros(6)
        settings = self.node.settings
        force = np.asarray(wrench[:3], dtype=float)
        r = np.asarray(sol.ik.R) @ np.asarray(settings.bodies.tool.offset)
        at_tip = np.concatenate([force, np.asarray(wrench[3:], dtype=float) - np.cross(r, force)])
        try:
            d = stiffness_at(sol, settings.stiffness, settings.bodies.tool, at_tip).deflection
        except (Upu5dofError, np.linalg.LinAlgError) as exc:
            self.skipped = f"{type(exc).__name__}: {exc}"
            return None
        if d is None or not np.all(np.isfinite(d)):
            self.skipped = "the deflection is not finite"
            return None
        self.skipped = None
        return d
