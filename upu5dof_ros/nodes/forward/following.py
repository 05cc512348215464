"""The forward node's following-error check (docs/nodes.md "Stop and following error"): each measured joint_states
message against the inverse node's actuator/setpoint, joints matched by name. The set-point compared is the one in
effect at the measurement's stamp (the latest stamped at or before it; the latest received when every one is
stamped later, as with stamps from another clock), and only while the latest set-point is younger than
input_timeout (wall clock): a stream that ended has settled by then, and a plan (target/trajectory, target/path)
publishes no set-points, so the last streamed one would be no reference for it.

Beyond limits.following_error on any actuator: ERROR on /diagnostics naming each actuator and its error, while it
lasts (diagnostics at once when it starts), and with motion.stop_on_following_error a stop request (std_msgs/Bool
true on emergency_stop, once per excursion), which the inverse node latches. Per measurement the check costs a
few comparisons (numpy on 5 values); per set-point one read of its bytes.
"""
from __future__ import annotations

import time
from collections import deque
from typing import Dict, Optional, Tuple

import numpy as np
from numpy.typing import NDArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool

from ...config import Settings
from ...core.errors import InputRejected
from ..common import messages as m
from ..common import qos
from ..common.cdr import CdrError, read_joint_state

#: Set-points kept to find the one in effect at a measurement's stamp (about 64 ms of a 1 kHz stream).
HISTORY = 64
#: Immediate diagnostics when an excursion starts, at most this often (s).
DIAGNOSTICS_PERIOD = 0.1


def describe(names, error: NDArray[np.float64], limit: NDArray[np.float64]) -> str:
    """"following error: r1 6.2 mm (limit 5 mm), alpha -31 mrad (limit 20 mrad)" for the actuators beyond."""
    parts = []
    for i in np.flatnonzero(np.abs(error) > limit):
        unit = "mm" if i < 3 else "mrad"
        parts.append(f"{names[i]} {error[i] * 1e3:.3g} {unit} (limit {limit[i] * 1e3:.3g} {unit})")
    return "following error (set-point - measured): " + ", ".join(parts)


class FollowingMonitor:
    """Set-points in, `check(measured, stamp)` per joint_states message; `diagnostics()` for NodeStatus."""

    def __init__(self, node) -> None:
        self.node = node
        node.subscribe(JointState, "actuator/setpoint", self._on_setpoint, qos.STREAM_IN, raw=True)
        node.status.supervision = self.diagnostics
        self.configure(node.settings)
        self.clear()

    def configure(self, settings: Settings) -> None:
        self.names = tuple(settings.joint_names)
        self.limit = np.array(settings.stop.following_error)
        self.timeout = settings.input_timeout
        self.request_stop = settings.stop.stop_on_following_error

    def clear(self) -> None:
        """Forget the set-points, the excursion and the peak (~/reset)."""
        self._setpoints: deque = deque(maxlen=HISTORY)      # (stamp s, positions, received monotonic)
        self.error: Optional[NDArray[np.float64]] = None     # the latest error compared
        self.exceeded = False
        self.excursions = 0
        self.peak = np.zeros(len(self.names))
        self.alarm: Optional[str] = None                    # the text of the excursion in progress
        self._last_diagnostics = -np.inf

    def _on_setpoint(self, data: bytes) -> None:
        try:
            msg = read_joint_state(data)
        except CdrError as exc:
            raise InputRejected(f"actuator/setpoint: {exc}") from None
        pos = m.joint_vector(msg.name, msg.position, self.names, "actuator/setpoint position")
        self._setpoints.append((msg.stamp[0] + msg.stamp[1] * 1e-9, np.asarray(pos, dtype=float),
                                time.monotonic()))

    def reference(self, stamp: Tuple[int, int]) -> Optional[NDArray[np.float64]]:
        """The set-point in effect at a measurement stamped `stamp`, None when there is none younger than
        input_timeout."""
        if not self._setpoints:
            return None
        t_new, newest, received = self._setpoints[-1]
        if time.monotonic() - received > self.timeout:
            return None
        t = stamp[0] + stamp[1] * 1e-9
        if t_new <= t:
            return newest
        for ts, pos, _ in reversed(self._setpoints):
            if ts <= t:
                return pos
        return newest

    def check(self, measured: NDArray[np.float64], stamp: Tuple[int, int]) -> None:
        """Compare one measurement (joint_names order) with its set-point; raise or end the alarm."""
        ref = self.reference(stamp)
        if ref is None:
            self.exceeded, self.alarm = False, None
            return
        error = ref - measured
        self.error = error
        over = np.abs(error) > self.limit
        if not over.any():
            if self.exceeded:
                self.exceeded, self.alarm = False, None
            return
        np.maximum(self.peak, np.abs(error), out=self.peak)
        self.alarm = describe(self.names, error, self.limit)
        if self.exceeded:
            return
        self.exceeded = True                              # an excursion starts: say so at once
        self.excursions += 1
        node = self.node
        node.get_logger().error(self.alarm + (": stop requested on emergency_stop" if self.request_stop else ""),
                                throttle_duration_sec=1.0)
        if self.request_stop:
            node.stop_pub.publish(Bool(data=True))
        now = time.monotonic()
        if now - self._last_diagnostics >= DIAGNOSTICS_PERIOD:
            self._last_diagnostics = now
            node.publish_diagnostics()

    def diagnostics(self) -> Tuple[Optional[str], Dict[str, object]]:
        values: Dict[str, object] = {"following_error_excursions": self.excursions}
        if self.error is not None:
            values["following_error"] = " ".join(f"{e:.4g}" for e in self.error)
            values["following_error_peak"] = " ".join(f"{e:.4g}" for e in self.peak)
        return self.alarm, values
