"""The geometric path of a plan: the cubic spline in q = (alpha, beta, lambda, Yo, Zo) through the waypoints, with
knots s_k = k (k = 0..N-1) and not-a-knot ends (scipy's CubicSpline default, and toppra's SplineInterpolator
default). Through two waypoints it is the straight line, through three the parabola."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline

from ..errors import InputShapeError, NonFiniteInputError, PathRefusedError

#: The fewest waypoints that define a path.
MIN_WAYPOINTS = 2


@dataclass(frozen=True)
class SplinePath:
    """q(s) for s in [0, N-1] and its derivatives with respect to s."""

    waypoints: NDArray[np.float64]        # (N, 5)
    spline: CubicSpline

    @property
    def length(self) -> float:
        """The path parameter's range: s runs from 0 to N-1."""
        return float(len(self.waypoints) - 1)

    def q(self, s: ArrayLike) -> NDArray[np.float64]:
        """Pose parameters (..., 5) at s (...)."""
        return self.spline(np.asarray(s, dtype=np.float64))

    def dq_ds(self, s: ArrayLike) -> NDArray[np.float64]:
        """dq/ds (..., 5)."""
        return self.spline(np.asarray(s, dtype=np.float64), 1)

    def d2q_ds2(self, s: ArrayLike) -> NDArray[np.float64]:
        """d2q/ds2 (..., 5)."""
        return self.spline(np.asarray(s, dtype=np.float64), 2)


def spline_path(waypoints: ArrayLike) -> SplinePath:
    """The path through waypoints (N, 5), N >= 2 (PathRefusedError for fewer, NonFiniteInputError for NaN/Inf,
    PathRefusedError for two equal consecutive waypoints)."""
    try:
        w = np.array(waypoints, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputShapeError(f"waypoints must be a list of [alpha, beta, lambda, Yo, Zo] numbers ({exc})") from None
    if w.ndim != 2 or w.shape[1] != 5:
        raise InputShapeError(f"waypoints must have shape (N, 5): [alpha, beta, lambda, Yo, Zo] each, got shape "
                              f"{w.shape}")
    if len(w) < MIN_WAYPOINTS:
        raise PathRefusedError(f"a path needs at least {MIN_WAYPOINTS} waypoints, got {len(w)}")
    if not np.all(np.isfinite(w)):
        k = int(np.flatnonzero(~np.isfinite(w).all(axis=1))[0])
        raise NonFiniteInputError(f"waypoint {k} contains NaN or Inf: {w[k].tolist()}")
    same = np.flatnonzero(np.all(w[1:] == w[:-1], axis=1))
    if len(same):
        raise PathRefusedError(f"waypoints {same[0]} and {same[0] + 1} are equal: a path must move from each "
                               f"waypoint to the next", float(same[0]))
    w.flags.writeable = False
    return SplinePath(waypoints=w, spline=CubicSpline(np.arange(len(w), dtype=np.float64), w, bc_type="not-a-knot"))
