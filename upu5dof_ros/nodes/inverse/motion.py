"""target/twist, target/accel, target/wrench: each stored with its arrival (a target/twist under servo.enabled is a
jog command: nodes/inverse/jog.py), and `now()`, the Motion a target is solved with: the latest of each received
within input_timeout (else None, zero), the flags of those that were streaming and stopped (WARN) and the notes of
those never received (OK: zero is what was meant)."""
from __future__ import annotations

from typing import Dict, List, NamedTuple, Optional, Tuple

import numpy as np
from geometry_msgs.msg import AccelStamped, TwistStamped, WrenchStamped
from numpy.typing import NDArray

from ..common import messages as m
from ..common import qos
from ..common.targets import check_magnitude
from .refusal import OnRefusal

MOTION_INPUTS = ("twist", "accel", "wrench")
#: The flag (WARN) for a motion input that was streaming and stopped: none within input_timeout.
MISSING_FLAG = {kind: f"no {kind} within input_timeout: zero used" for kind in MOTION_INPUTS}
#: The note (OK) for motion inputs never received: a pose-only stream, the most common use, is healthy.
NEVER_NOTE = {kind: f"no {kind} received: zero used" for kind in MOTION_INPUTS}
NO_MOTION_NOTES = ("no twist, accel or wrench received: zeros used (pose-only stream)",)
#: What a refusal of each input does (a twist is a jog command under servo.enabled).
ON_REFUSAL = {"twist": OnRefusal.STOP_JOG, "accel": OnRefusal.NOTHING, "wrench": OnRefusal.NOTHING}


class Motion(NamedTuple):
    """The motion inputs of one target: the values (None: none within input_timeout, zero), the flags (WARN) and
    notes (OK) of all three, and which were received and stopped (`stale`) or never received (`never`)."""

    twist: Optional[NDArray[np.float64]]
    accel: Optional[NDArray[np.float64]]
    wrench: Optional[NDArray[np.float64]]
    flags: List[str]
    notes: Tuple[str, ...]
    stale: Tuple[str, ...] = ()
    never: Tuple[str, ...] = MOTION_INPUTS

    def of(self, kind: str) -> Tuple[List[str], Tuple[str, ...]]:
        """(flags, notes) of one input alone (a plan is solved with the wrench only): new lists, free to extend."""
        flags = [MISSING_FLAG[kind]] if kind in self.stale else []
        if kind not in self.never:
            return flags, ()
        return flags, NO_MOTION_NOTES if len(self.never) == len(MOTION_INPUTS) else (NEVER_NOTE[kind],)


#: Nothing received (a pose-only stream): no clock read.
NO_MOTION = Motion(None, None, None, [], NO_MOTION_NOTES)


class MotionInputs:
    """The three subscriptions and what they stored (`latest`: kind -> (value, node.now_s() of its arrival))."""

    def __init__(self, node) -> None:
        self.node = node
        self.latest: Dict[str, Tuple[NDArray[np.float64], float]] = {}
        for msg_type, kind, read in ((TwistStamped, "twist", lambda msg: m.twist(msg.twist, "target/twist")),
                                     (AccelStamped, "accel", lambda msg: m.twist(msg.accel, "target/accel")),
                                     (WrenchStamped, "wrench", lambda msg: m.wrench(msg.wrench, "target/wrench"))):
            node.subscribe(msg_type, f"target/{kind}", node.watched(self._storing(kind, read), ON_REFUSAL[kind]),
                           qos.STREAM_IN)

    def _storing(self, kind: str, read):
        """The handler of target/<kind>: the message's vector (read, checked), stored with its time."""
        return lambda msg: self._store(kind, msg.header, read(msg))

    def _store(self, kind: str, header, value) -> None:
        node, settings = self.node, self.node.settings
        node.stop.admit(f"target/{kind}")                 # every target/* input is refused while stopped
        # a jog: base or platform frame, policy (nodes/inverse/servo.py)
        if kind == "twist" and settings.servo.enabled:
            value = node.jog.take_twist(header.frame_id, value)
        else:
            m.check_frame(header.frame_id, settings.base_frame, f"target/{kind}")
            check_magnitude(settings, kind, value, f"target/{kind}")
        self.latest[kind] = (np.array(value, dtype=float), node.now_s())

    def now(self) -> Motion:
        """The Motion of a target solved now."""
        if not self.latest:                                # nothing received (a pose-only stream): no clock read
            return NO_MOTION
        now, timeout = self.node.now_s(), self.node.settings.input_timeout
        values: Dict[str, Optional[NDArray[np.float64]]] = {}
        flags, stale, never = [], [], []
        for kind in MOTION_INPUTS:
            value, t = self.latest.get(kind, (None, None))
            if t is None:
                values[kind] = None
                never.append(kind)
                continue
            fresh = 0.0 <= now - t <= timeout              # (a clock switched or set back: stale)
            values[kind] = value if fresh else None
            if not fresh:
                stale.append(kind)
                flags.append(MISSING_FLAG[kind])
        return Motion(values["twist"], values["accel"], values["wrench"], flags,
                      tuple(NEVER_NOTE[kind] for kind in never), tuple(stale), tuple(never))

    def reset(self) -> None:
        self.latest.clear()


__all__ = ["MOTION_INPUTS", "MISSING_FLAG", "NEVER_NOTE", "NO_MOTION_NOTES", "Motion", "NO_MOTION", "MotionInputs"]
