"""s(t) of a planned path speed, and the sample times at a rate.

On each grid interval the path acceleration u_i = (s_dot_{i+1}^2 - s_dot_i^2) / (2 (s_{i+1} - s_i)) is constant
(the solver's model), so s(t) is a quadratic there and the interval lasts 2 (s_{i+1} - s_i) / (s_dot_i + s_dot_{i+1}).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class PathTiming:
    """The grid s (n,), the path speed there (n,), the times of the grid points (n,) and u per interval (n-1,)."""

    s: NDArray[np.float64]
    speed: NDArray[np.float64]
    t: NDArray[np.float64]
    u: NDArray[np.float64]

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def state(self, t: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(s, s_dot, s_ddot) at times t (k,) within [0, duration]: s_ddot is the interval's u (at a grid point, the
        interval that starts there; at the end, the last one)."""
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.u) - 1)
        tau = t - self.t[i]
        sd = np.maximum(self.speed[i] + self.u[i] * tau, 0.0)
        s = np.minimum(self.s[i] + self.speed[i] * tau + 0.5 * self.u[i] * tau**2, self.s[i + 1])
        return s, sd, self.u[i].copy()


def path_timing(s: NDArray[np.float64], speed: NDArray[np.float64]) -> PathTiming:
    """The timing of a path speed on a grid (rest to rest: speed 0 at both ends, positive inside)."""
    ds = np.diff(s)
    u = (speed[1:] ** 2 - speed[:-1] ** 2) / (2.0 * ds)
    t = np.concatenate([[0.0], np.cumsum(2.0 * ds / (speed[:-1] + speed[1:]))])
    return PathTiming(s=s, speed=speed, t=t, u=u)


def sample_times(duration: float, rate: float) -> NDArray[np.float64]:
    """t = k / rate for k = 0..floor(duration rate), then duration itself unless the last of them is it."""
    t = np.arange(math.floor(duration * rate) + 1) / rate
    t = t[t <= duration]
    return t if t[-1] == duration else np.append(t, duration)
