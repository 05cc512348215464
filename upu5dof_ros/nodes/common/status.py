"""Health bookkeeping shared by both nodes: accepted/rejected counts, last reason, achieved rate, compute time.

Flags make the level WARN (something the user should act on); notes keep it OK and are only said (an input never
given, whose default is what was meant)."""
from __future__ import annotations

import time
from collections import deque
from typing import Callable, Dict, Optional, Sequence, Union

Values = Union[Dict[str, object], Callable[[], Dict[str, object]]]


class NodeStatus:
    """Counts and the state of the last input; `level()` is ERROR after a rejection, WARN with flags, else OK."""

    def __init__(self) -> None:
        #: A supervisor's state (the inverse node's stop, the forward node's following error), asked when diagnostics
        #: are published: () -> (alarm text or None, values). An alarm makes the level ERROR with that message.
        self.supervision: Optional[Callable[[], tuple[Optional[str], Dict[str, object]]]] = None
        self.reset()

    def reset(self) -> None:
        self.accepted = 0
        self.rejected = 0
        self.last_rejection = ""
        self.last_ok = True
        self.flags: list[str] = []
        self.notes: Sequence[str] = ()
        self.values: Values = {}
        self._stamps: deque[float] = deque(maxlen=200)
        self.compute_us = 0.0

    def accept(self, compute_s: float, flags: list[str], values: Values, notes: Sequence[str] = ()) -> None:
        """Count an accepted input; `values` may be a callable, evaluated only when diagnostics are published."""
        self.accepted += 1
        self.last_ok = True
        self.flags = list(flags)
        self.notes = notes
        self.values = values
        self.compute_us = compute_s * 1e6
        self._stamps.append(time.monotonic())

    def reject(self, reason: str) -> None:
        self.rejected += 1
        self.last_ok = False
        self.last_rejection = reason

    def rate_hz(self) -> float:
        s = self._stamps
        if len(s) < 2 or time.monotonic() - s[-1] > 2.0:
            return 0.0
        return (len(s) - 1) / (s[-1] - s[0]) if s[-1] > s[0] else 0.0

    def summary(self, disabled_reason: Optional[str] = None) -> tuple[str, str, Dict[str, object]]:
        """(level, message, values) for a DiagnosticStatus."""
        alarm, supervised = self.supervision() if self.supervision is not None else (None, {})
        if alarm:                                # with the last rejection unless that says the same
            level, msg = "ERROR", alarm if self.last_ok or alarm in self.last_rejection else \
                f"{alarm}; rejected: {self.last_rejection}"
        elif disabled_reason:
            level, msg = "WARN", disabled_reason
        elif not self.last_ok:
            level, msg = "ERROR", f"rejected: {self.last_rejection}"
        elif self.flags:
            level, msg = "WARN", "; ".join(self.flags)
        elif self.accepted == 0:
            level, msg = "OK", "waiting for input"
        else:
            level, msg = "OK", "; ".join(("ok", *self.notes))
        extra = self.values() if callable(self.values) else self.values
        values = {**extra, **supervised, "accepted": self.accepted, "rejected": self.rejected,
                  "last_rejection": self.last_rejection, "rate_hz": self.rate_hz(), "compute_time_us": self.compute_us}
        return level, msg, values
