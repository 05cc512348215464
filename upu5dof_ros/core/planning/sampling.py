"""s(t) of a planned path speed, and the sample times at a rate.

PathTiming: on each grid interval the path acceleration u_i = (s_dot_{i+1}^2 - s_dot_i^2) / (2 (s_{i+1} - s_i)) is
constant (toppra's model), so s(t) is a quadratic there and the interval lasts 2 (s_{i+1} - s_i) / (s_dot_i +
s_dot_{i+1}). LinearTiming: the path acceleration runs linearly in s from u0 to u1 on each interval (retime.py), so
s(t) solves sigma'' = u0 + alpha sigma there, in closed form (cosh/sinh or cos/sin of sqrt(|alpha|) t).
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


def _stumpff(z: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(C0, S, C)(z) = (sum z^k / (2k)!, sum z^k / (2k+1)!, sum z^k / (2k+2)!), i.e. cosh r, sinh r / r and
    (cosh r - 1) / r^2 with r = sqrt(z), continued through z < 0 (cos, sin): the series for |z| <= 1 (12 terms,
    the last below 1e-26), the closed forms beyond."""
    z = np.asarray(z, dtype=np.float64)
    small = np.abs(z) <= 1.0
    zs = np.where(small, z, 0.0)
    C0, S, C = np.zeros_like(z), np.zeros_like(z), np.zeros_like(z)
    term = np.ones_like(z)
    for k in range(12):
        C0 += term / math.factorial(2 * k)
        S += term / math.factorial(2 * k + 1)
        C += term / math.factorial(2 * k + 2)
        term = term * zs
    zb = np.where(small, 1.0, z)
    r = np.sqrt(np.abs(zb))
    pos = zb > 0.0
    big_c0 = np.where(pos, np.cosh(np.minimum(r, 700.0)), np.cos(r))
    big_s = np.where(pos, np.sinh(np.minimum(r, 700.0)), np.sin(r)) / r
    return np.where(small, C0, big_c0), np.where(small, S, big_s), np.where(small, C, (big_c0 - 1.0) / zb)


def _advance(v0, u0, alpha, tau):
    """(sigma, s_dot) a time tau into an interval entered at path speed v0, with s_ddot = u0 + alpha sigma: the
    linear ODE sigma'' = u0 + alpha sigma solved exactly (cosh/sinh for alpha > 0, cos/sin below)."""
    C0, S, C = _stumpff(alpha * tau * tau)
    return v0 * tau * S + u0 * tau * tau * C, v0 * C0 + u0 * tau * S


@dataclass(frozen=True)
class LinearTiming:
    """The grid s (n,), the path speed there (n,), the times of the grid points (n,) and, per interval (n-1,), the
    path acceleration at its start u0 and at its end u1: s_ddot = u0 + (u1 - u0) (s - s_i) / (s_{i+1} - s_i), so
    that s_dot^2 is quadratic in s there (retime.py)."""

    s: NDArray[np.float64]
    speed: NDArray[np.float64]
    t: NDArray[np.float64]
    u0: NDArray[np.float64]
    u1: NDArray[np.float64]

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    def state(self, t: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(s, s_dot, s_ddot) at times t (k,) within [0, duration], exact on each interval (at a grid point, the
        interval that starts there; at the end, the last one)."""
        i = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.u0) - 1)
        ds = self.s[i + 1] - self.s[i]
        alpha = (self.u1[i] - self.u0[i]) / ds
        sigma, sd = _advance(self.speed[i], self.u0[i], alpha, t - self.t[i])
        sigma = np.clip(sigma, 0.0, ds)
        return self.s[i] + sigma, np.maximum(sd, 0.0), self.u0[i] + alpha * sigma


def interval_times(s: NDArray[np.float64], speed: NDArray[np.float64], u0: NDArray[np.float64],
                   u1: NDArray[np.float64], iterations: int = 30) -> NDArray[np.float64]:
    """The duration of each interval (n-1,) with s_ddot linear in s from u0 to u1: Newton on sigma(tau) = ds from
    the constant-acceleration time 2 ds / (v0 + v1), run from the slower end so that the root is simple (the other
    end is the faster one; the slower may be a rest). NaN where it does not converge."""
    ds = np.diff(s)
    v0, v1 = speed[:-1], speed[1:]
    alpha = (u1 - u0) / ds
    rev = v1 < v0                            # backwards in time from the end: speed v1, s_ddot -u1 + alpha sigma
    v, u = np.where(rev, v1, v0), np.where(rev, -u1, u0)
    tau = 2.0 * ds / (v0 + v1)
    for _ in range(iterations):
        sigma, sd = _advance(v, u, alpha, tau)
        if np.all(np.abs(sigma - ds) <= 1e-13 * ds):
            return tau
        tau = np.maximum(tau - (sigma - ds) / np.maximum(sd, 1e-300), 0.5 * tau)
    sigma, _ = _advance(v, u, alpha, tau)
    return np.where(np.abs(sigma - ds) <= 1e-13 * ds, tau, np.nan)


def linear_timing(s: NDArray[np.float64], speed: NDArray[np.float64], u0: NDArray[np.float64],
                  u1: NDArray[np.float64]) -> LinearTiming:
    """The timing of a rest-to-rest profile with s_ddot linear in s on each interval (t NaN from an interval
    whose duration does not converge on)."""
    tau = interval_times(s, speed, u0, u1)
    return LinearTiming(s=s, speed=speed, t=np.concatenate([[0.0], np.cumsum(tau)]), u0=u0, u1=u1)
