"""limits.check_clearance in the nodes (docs/clearance.md): one ClearanceModel per node (its kernel buffers
preallocated), rebuilt with the parameters. A solved target's pose costs one kernel call (`pose`, ~2-8 us); the full
Clearance (the pair, its points) is built only for a refusal, a flag or a marker. Pure Python + core; no rclpy."""
from __future__ import annotations

from typing import Optional

import numpy as np
from numpy.typing import NDArray

from ...config import Settings
from ...core.clearance import Clearance, ClearanceCheck, ClearanceModel, check_for, collision_reason
from ...core.errors import InputRejected
from ...core.jog import JogClearance
from ...core.solution import PoseBatch


def batch_q(batch: PoseBatch) -> NDArray[np.float64]:
    """The poses q (n, 5) of a solved batch (a view of its buffer)."""
    return batch.q


class ClearanceGuard:
    """The node's clearance model and rule: `pose(q)` and `points(Q)` refuse below limits.min_clearance when
    limits.check_clearance is on (else they only measure), with the reason of core.clearance.collision_reason."""

    def __init__(self, settings: Settings) -> None:
        self.configure(settings)

    def configure(self, settings: Settings) -> None:
        """New bodies, tool, part, geometry or limits: a new model (the parameters are checked already)."""
        self.model = ClearanceModel(settings.geometry, settings.bodies)
        self.check: Optional[ClearanceCheck] = check_for(settings)
        self.min_clearance = settings.limits_min_clearance
        self.slowdown = settings.servo.clearance_slowdown
        self.jog: Optional[JogClearance] = (None if self.check is None else
                                            JogClearance(self.model, self.min_clearance, self.slowdown))

    @property
    def checked(self) -> bool:
        return self.check is not None

    def distance(self, q: NDArray[np.float64]) -> float:
        """The clearance (m) of a solved pose q (one kernel call)."""
        return self.model.distance(q)

    def clearance(self, q: NDArray[np.float64]) -> Clearance:
        """The full Clearance of pose q (the pair and its closest points): for a refusal, a flag or a marker."""
        return self.model.clearance(q)

    def reason(self, c: Clearance) -> str:
        return collision_reason(c, self.min_clearance)

    def pose(self, q: NDArray[np.float64]) -> float:
        """The clearance of a solved target's pose q, or InputRejected naming the pair when it is below
        limits.min_clearance and limits.check_clearance is on."""
        d = self.model.distance(q)
        if self.check is not None and not d >= self.min_clearance:
            raise InputRejected(self.reason(self.model.clearance(q)))
        return d

    def points(self, Q: NDArray[np.float64], first: int = 0) -> None:
        """The poses Q (n, 5) of a plan's points checked as a batch (one parallel kernel call): InputRejected
        "point k: reason" for the first below limits.min_clearance (k counted from `first`); nothing when off."""
        if self.check is None or not len(Q):
            return
        hit = self.check.first_below(Q)
        if hit is not None:
            raise InputRejected(f"point {first + hit[0]}: {self.check.reason(hit[1])}")


__all__ = ["ClearanceGuard", "batch_q"]
