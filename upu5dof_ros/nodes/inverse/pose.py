"""target/pose (geometry_msgs/PoseStamped, read as serialised bytes: nodes.common.cdr): one streamed set-point per
pose, with
the latest twist, accel and wrench (nodes/inverse/motion.py), checked against the limits and limits.min_clearance,
and commanded through nodes/inverse/command.py. The node's 1 kHz path: nothing is built that is not published."""
from __future__ import annotations

import time

from geometry_msgs.msg import PoseStamped

from ..common import messages as m
from ..common import qos
from ..common.cdr import CdrError, read_pose_stamped
from ..common.targets import solve_target
from .command import beyond_drives
from .refusal import OnRefusal

TOPIC = "target/pose"


class PoseInput:
    def __init__(self, node) -> None:
        self.node = node
        node.subscribe(PoseStamped, TOPIC, node.watched(self._on_pose, OnRefusal.BRAKE), qos.STREAM_IN, raw=True)

    def _on_pose(self, data: bytes) -> None:
        t0 = time.perf_counter()
        node = self.node
        settings = node.settings
        node.stop.admit(TOPIC, True)                      # (and the arrival, for motion.input_timeout)
        try:
            (sec, nanosec), frame, position, orientation = read_pose_stamped(data)
        except CdrError as exc:
            raise m.InputRejected(f"pose: {exc}") from None
        m.check_frame(frame, settings.base_frame, "pose")
        position = m.finite(position, "pose position")
        quat = m.unit_quaternion(*orientation, "pose orientation")
        motion = node.motion.now()
        sol = solve_target(settings, position, quat, motion.twist, motion.accel, motion.wrench, solver=node.solver)
        d = node.clearance.pose(sol.q)                    # refused below limits.min_clearance (one kernel call)
        node.commander.set_point(sol, (sec, nanosec), d)
        beyond = beyond_drives(settings, sol)
        flags = motion.flags
        node.status.accept(time.perf_counter() - t0, flags + sol.notes + beyond if flags or sol.notes or beyond
                           else flags, lambda: node.diagnostic_values(sol), motion.notes)


__all__ = ["PoseInput"]
