"""The stop: the time-optimal, jerk-limited braking of the drives from a commanded state (position, velocity,
acceleration) to rest, within the acceleration and jerk limits (limits.actuator_acceleration, _jerk). No rclpy.

Each axis brakes on its own, as fast as its limits allow (the shortest stop of every drive; the stop lasts as long
as the slowest one, and that is the least any stop can last). The profile of one axis is the classic one of at most
three phases of constant jerk: the acceleration is driven at full jerk towards a peak that opposes the velocity
(held at the acceleration limit when it gets there), then back to zero at full jerk, arriving with the velocity at
zero. With v_r = v0 + a0 |a0| / (2 J), the velocity left once the acceleration alone is ramped to zero, and
s = -sign(v_r) the braking direction, D = -s v0:

    peak a_p = sqrt(J D + a0^2 / 2)                          (no plateau, when that is <= A)
    t1 = (a_p - s a0) / J,   t2 = (D - (2 a_p^2 - a0^2) / (2 J)) / a_p,   t3 = a_p / J

and with a0 beyond the limit in the braking direction (s a0 > A: only a state that was already beyond it) the first
phase brings it back to A first. v_r = 0 is the single ramp of a0 to zero. Ruckig's velocity interface computes the
same stop (test_stop holds them together).

    profile = stop_profile(position, velocity, acceleration, limits.array("acceleration"), limits.array("jerk"))
    profile.duration                        # s: when the last drive is at rest
    samples = profile.sample(0.001)         # the set-points one period apart, the last one at rest

What the stop does not do: keep the velocity within its limit (it cannot: braking starts with the acceleration it
finds, which a state within the limits of an online filter or a planner always allows), or keep the positions
within the stroke (the stopping distance is what it is; the caller says when it passes a limit).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import ConfigError, InputShapeError, NonFiniteInputError


def axis_stop(v0: float, a0: float, A: float, J: float) -> Tuple[Tuple[float, float, float],
                                                                Tuple[float, float, float]]:
    """The time-optimal stop of one axis from velocity v0 and acceleration a0 to v = a = 0 with |a| <= A (or
    decreasing from a0 when |a0| > A) and |jerk| <= J: ((t1, t2, t3) phase durations, (j1, j2, j3) their jerks)."""
    v_r = v0 + a0 * abs(a0) / (2.0 * J)
    if v_r == 0.0:                                       # ramping the acceleration to zero is the whole stop
        return (abs(a0) / J, 0.0, 0.0), (-math.copysign(J, a0), 0.0, 0.0)
    s = -1.0 if v_r > 0.0 else 1.0
    D = -s * v0
    if s * a0 > A:                                       # beyond the limit in the braking direction: back to A
        t2 = max(0.0, (D - a0 * a0 / (2.0 * J)) / A)
        return ((s * a0 - A) / J, t2, A / J), (-s * J, 0.0, -s * J)
    peak = math.sqrt(max(0.0, J * D + a0 * a0 / 2.0))
    t2 = 0.0
    if peak > A:
        peak = A
        t2 = max(0.0, (D - (2.0 * A * A - a0 * a0) / (2.0 * J)) / A)
    return (max(0.0, (peak - s * a0) / J), t2, peak / J), (s * J, 0.0, -s * J)


def stop_time(v0: float, a0: float, A: float, J: float) -> float:
    """The least time (s) in which one axis can come to rest from (v0, a0) within A and J."""
    return sum(axis_stop(v0, a0, A, J)[0])


@dataclass(frozen=True)
class StopSamples:
    """The braking set-points one `period` apart: times (k,) from the start of the stop (period, 2 period, ...),
    position, velocity, acceleration (k, n); the last row is at rest (velocity and acceleration exactly 0)."""

    period: float
    times: NDArray[np.float64]
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.times)


@dataclass(frozen=True)
class StopProfile:
    """The stop of n axes from (position, velocity, acceleration), each (n,): phase durations and jerks (n, 3) per
    axis; `at(t)` the state at times t after the start, `sample(period)` the set-points."""

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    phases: NDArray[np.float64]
    jerks: NDArray[np.float64]

    @property
    def axis_durations(self) -> NDArray[np.float64]:
        """(n,) when each axis is at rest (s)."""
        return self.phases.sum(axis=1)

    @property
    def duration(self) -> float:
        """When the last axis is at rest (s): the stop's length."""
        return float(self.axis_durations.max()) if len(self.phases) else 0.0

    @property
    def final_position(self) -> NDArray[np.float64]:
        """(n,) where each axis comes to rest."""
        return self.at(np.array([self.duration]))[0][0]

    def at(self, t: ArrayLike) -> Tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(position, velocity, acceleration), each (k, n), at the times t (k,) after the start (clamped to
        [0, the axis' end]: an axis at rest stays there, its velocity and acceleration exactly 0)."""
        t = np.asarray(t, dtype=np.float64).reshape(-1, 1)
        p = np.broadcast_to(self.position, (len(t), len(self.position))).copy()
        v = np.broadcast_to(self.velocity, p.shape).copy()
        a = np.broadcast_to(self.acceleration, p.shape).copy()
        start = np.zeros(len(self.position))
        for i in range(3):
            tau = np.clip(t - start, 0.0, self.phases[:, i])
            j = self.jerks[:, i]
            p += tau * (v + tau * (a / 2.0 + tau * j / 6.0))
            v += tau * (a + tau * j / 2.0)
            a += tau * j
            start = start + self.phases[:, i]
        done = t >= start                                  # at rest: exactly (rounding leaves ~1e-17)
        v[done] = 0.0
        a[done] = 0.0
        return p, v, a

    def sample(self, period: float) -> StopSamples:
        """The set-points at period, 2 period, ... until every axis is at rest (at least one: a state at rest gives
        itself, to be held)."""
        if not (math.isfinite(period) and period > 0.0):
            raise ConfigError(f"the stop's period must be a positive finite time in s, got {period!r}")
        k = max(1, math.ceil(self.duration / period - 1e-9))
        times = period * np.arange(1, k + 1)
        times[-1] = max(times[-1], self.duration)
        p, v, a = self.at(times)
        return StopSamples(period, times, p, v, a)


def _vector(values: ArrayLike, name: str, n: int | None = None) -> NDArray[np.float64]:
    try:
        a = np.array(values, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise InputShapeError(f"the stop's {name} must be numbers, got {values!r}") from None
    if n is not None and a.shape != (n,):
        raise InputShapeError(f"the stop's {name} must have {n} values (one per axis), got {a.shape[0]}")
    if not np.all(np.isfinite(a)):
        raise NonFiniteInputError(f"the stop's {name} contains NaN or Inf: {a.tolist()}")
    return a


def stop_profile(position: ArrayLike, velocity: ArrayLike, acceleration: ArrayLike, acceleration_limit: ArrayLike,
                 jerk_limit: ArrayLike) -> StopProfile:
    """The time-optimal stop of each axis from its state within its acceleration and jerk limits (all (n,), SI:
    m, m/s, m/s^2, m/s^3 or rad ...). InputShapeError / NonFiniteInputError for a bad state, ConfigError for limits
    that are not positive and finite."""
    p = _vector(position, "position")
    n = len(p)
    v, a = _vector(velocity, "velocity", n), _vector(acceleration, "acceleration", n)
    A, J = _vector(acceleration_limit, "acceleration limit", n), _vector(jerk_limit, "jerk limit", n)
    if not (np.all(A > 0.0) and np.all(J > 0.0)):
        raise ConfigError(f"the stop's acceleration and jerk limits must be positive, got {A.tolist()}, {J.tolist()}")
    phases, jerks = np.zeros((n, 3)), np.zeros((n, 3))
    for i in range(n):
        phases[i], jerks[i] = axis_stop(float(v[i]), float(a[i]), float(A[i]), float(J[i]))
    return StopProfile(p, v, a, phases, jerks)
