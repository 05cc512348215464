"""Joint trajectories sampled the way ros2_controllers' joint_trajectory_controller does (its spline
interpolation): between points, linear with positions only, cubic with positions and velocities, quintic when
accelerations are given too; the first segment starts from the state when the trajectory arrived; after the
last point the last positions are held at rest. Feed-forward efforts are interpolated linearly. No ROS here.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray


def segment_coefficients(T: NDArray[np.float64], pa, va, aa, pb, vb, ab, degree: int) -> NDArray[np.float64]:
    """Polynomial coefficients c (6, n, ...) in s = t - t_a of each segment of duration T (n,): degree 1 (ends'
    positions), 3 (positions and velocities) or 5 (positions, velocities, accelerations)."""
    T = T[:, None]
    c = np.zeros((6,) + np.shape(pa))
    dp = pb - pa
    c[0] = pa
    if degree == 1:
        c[1] = dp / T
    elif degree == 3:
        c[1] = va
        c[2] = (3.0 * dp - (2.0 * va + vb) * T) / T ** 2
        c[3] = (-2.0 * dp + (va + vb) * T) / T ** 3
    else:
        c[1], c[2] = va, 0.5 * aa
        c[3] = (20.0 * dp - (8.0 * vb + 12.0 * va) * T - (3.0 * aa - ab) * T ** 2) / (2.0 * T ** 3)
        c[4] = (-30.0 * dp + (14.0 * vb + 16.0 * va) * T + (3.0 * aa - 2.0 * ab) * T ** 2) / (2.0 * T ** 4)
        c[5] = (12.0 * dp - 6.0 * (vb + va) * T - (aa - ab) * T ** 2) / (2.0 * T ** 5)
    return c


@dataclass
class TrajectorySpline:
    """A received joint trajectory as splines in time: knots t0 (arrival, or the header stamp) < t_1 < ... < t_k."""

    knots: NDArray[np.float64]             # (k + 1,) absolute times
    coefficients: NDArray[np.float64]      # (6, k, n_joints)
    last: NDArray[np.float64]              # (n_joints,) positions held after the end
    efforts: Optional[NDArray[np.float64]]  # (k + 1, n_joints) feed-forward at the knots, or None

    @classmethod
    def build(cls, start: float, x0: ArrayLike, v0: ArrayLike, times: ArrayLike, positions: ArrayLike,
              velocities: Optional[ArrayLike] = None, accelerations: Optional[ArrayLike] = None,
              efforts: Optional[ArrayLike] = None, a0: Optional[ArrayLike] = None) -> "TrajectorySpline":
        """From the state (x0, v0, a0; a0 = 0 if unknown) at `start` through the points at `times` (absolute,
        increasing, after start)."""
        t = np.concatenate([[start], np.asarray(times, dtype=float)])
        p = np.vstack([np.asarray(x0, dtype=float), np.asarray(positions, dtype=float)])
        degree = 1 if velocities is None else (3 if accelerations is None else 5)
        v = np.vstack([v0, velocities]) if velocities is not None else np.zeros_like(p)
        a0 = np.zeros_like(p[0]) if a0 is None else np.asarray(a0, dtype=float)
        a = np.vstack([a0, accelerations]) if accelerations is not None else np.zeros_like(p)
        c = segment_coefficients(np.diff(t), p[:-1], v[:-1], a[:-1], p[1:], v[1:], a[1:], degree)
        eff = None if efforts is None else np.vstack([efforts[0], efforts]).astype(float)
        return cls(t, c, p[-1], eff)

    def sample(self, times: ArrayLike):
        """(positions, velocities, efforts) at absolute times (m,): each (m, n_joints); efforts zero if none."""
        t = np.asarray(times, dtype=float)
        k = np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, self.coefficients.shape[1] - 1)
        s = np.clip(t - self.knots[k], 0.0, None)[:, None]
        c = self.coefficients[:, k]                                   # (6, m, n)
        pos = ((((c[5] * s + c[4]) * s + c[3]) * s + c[2]) * s + c[1]) * s + c[0]
        vel = (((5 * c[5] * s + 4 * c[4]) * s + 3 * c[3]) * s + 2 * c[2]) * s + c[1]
        after = t >= self.knots[-1]
        pos[after], vel[after] = self.last, 0.0
        vel[t < self.knots[0]] = 0.0                    # before the start: held (s is clipped to 0 there)
        if self.efforts is None:
            eff = np.zeros_like(pos)
        else:
            eff = np.column_stack([np.interp(t, self.knots, self.efforts[:, j]) for j in range(pos.shape[1])])
        return pos, vel, eff
