"""plan_path: the time-optimal rest-to-rest motion along the spline through waypoints in q, within the actuators'
velocity, acceleration and effort limits, and inside the stroke, the angle limits and limits.max_condition."""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..actuator_limits import ActuatorLimits
from ..clearance import ClearanceCheck
from ..dynamics import inverse_dynamics
from ..errors import PathRefusedError
from ..geometry import Geometry, Limits
from ..mass import MassModel
from ..rates import accel_from_rates, twist_from_rates
from ..solve import solve_inverse_batch
from ..validation import as_array
from .checks import check_path
from .coefficients import path_coefficients
from .path import SplinePath, spline_path
from .retime import linear_profile
from .sampling import LinearTiming, PathTiming, linear_timing, path_timing, sample_times
from .solver import X_CAP, time_optimal_speed

#: Grid intervals per path segment (between two waypoints): the accuracy grid (docs/planning.md "Discretisation
#: and grid").
GRID_PER_SEGMENT = 200
#: The dense check of stroke, angles and conditioning samples every grid interval this many times.
CHECK_REFINEMENT = 2
#: Names of the limited efforts and of the actuators, in the order of the rows.
EFFORT_NAMES = ("Fa1", "Fa2", "Fa3", "T_alpha", "T_lambda")
ACTUATOR_NAMES = ("r1", "r2", "r3", "alpha", "lambda")


@dataclass(frozen=True)
class PlanSamples:
    """A planned motion sampled at times t (k,): the path parameter, the pose, and the actuators' positions,
    rates, accelerations and efforts [Fa1 Fa2 Fa3 T_alpha T_lambda Fc] (SI)."""

    t: NDArray[np.float64]               # (k,) s
    s: NDArray[np.float64]               # (k,)
    q: NDArray[np.float64]               # (k, 5)
    actuators: NDArray[np.float64]       # (k, 5)
    velocity: NDArray[np.float64]        # (k, 5)
    acceleration: NDArray[np.float64]    # (k, 5)
    effort: NDArray[np.float64]          # (k, 6)


@dataclass(frozen=True)
class PlannedPath:
    """plan_path's result: the path, the time-optimal timing on the grid, and what is needed to sample it."""

    path: SplinePath
    timing: LinearTiming | PathTiming    # s_ddot linear in s per interval (retime), or toppra's constant one
    geometry: Geometry
    mass: MassModel
    wrench: NDArray[np.float64]          # (6,) the constant load at o
    solve_time_s: float                  # wall time of plan_path (checks, coefficients, solver)

    @property
    def duration(self) -> float:
        return self.timing.duration

    @property
    def grid_points(self) -> int:
        return len(self.timing.s)

    def sample(self, rate: float) -> PlanSamples:
        """The motion at t = k / rate (k = 0..floor(duration rate)) and at t = duration."""
        return self.sample_at(sample_times(self.duration, rate))

    def sample_at(self, t: ArrayLike) -> PlanSamples:
        """The motion at times t (k,) in [0, duration]."""
        t = np.asarray(t, dtype=np.float64)
        s, sd, sdd = self.timing.state(t)
        q, dq = self.path.q(s), self.path.dq_ds(s)
        qd = dq * sd[:, None]
        qdd = self.path.d2q_ds2(s) * (sd**2)[:, None] + dq * sdd[:, None]
        twist = twist_from_rates(self.geometry, q, qd)
        accel = accel_from_rates(self.geometry, q, qd, qdd)
        kin = solve_inverse_batch(self.geometry, q, twist, accel)
        effort = inverse_dynamics(self.geometry, self.mass, q, twist, accel, self.wrench).total
        return PlanSamples(t=t, s=s, q=q, actuators=kin.actuators, velocity=kin.velocity,
                           acceleration=kin.acceleration[:, :5], effort=effort)


def plan_path(geom: Geometry, limits: Limits, actuator_limits: ActuatorLimits, mass: MassModel,
              waypoints: ArrayLike, wrench: ArrayLike | None = None,
              grid_per_segment: int = GRID_PER_SEGMENT, clearance: Optional[ClearanceCheck] = None,
              retime: bool = True) -> PlannedPath:
    """The fastest motion from rest at the first waypoint to rest at the last along the spline through them
    (path.spline_path), with the constant load `wrench` (F, T) at o. PathRefusedError (with the first s and the
    reason) when the path leaves the stroke, the angle limits or limits.max_condition, passes a singularity, comes
    closer than `clearance` allows (core.clearance.check_for), or cannot be followed within the actuator limits; the
    core's input errors for malformed waypoints. The profile is toppra's, re-timed with s_ddot linear in s on each
    grid interval so that the limits are reached between grid points too (retime.py); retime=False keeps toppra's
    constant s_ddot per interval (the profile before the re-timing, for comparison)."""
    start = time.perf_counter()
    path = spline_path(waypoints)
    W = np.zeros(6) if wrench is None else as_array(wrench, 6, "wrench")
    if W.shape != (6,):
        raise PathRefusedError(f"the wrench must be one constant (F, T) of 6 values, got shape {W.shape}")
    if int(grid_per_segment) < 1:
        raise PathRefusedError(f"grid_per_segment must be >= 1, got {grid_per_segment}")
    n = int(round(path.length)) * int(grid_per_segment) + 1
    check_path(geom, limits, path, np.linspace(0.0, path.length, (n - 1) * CHECK_REFINEMENT + 1), clearance)
    s = np.linspace(0.0, path.length, n)
    co = path_coefficients(geom, mass, path, s, W)
    effort_limit = actuator_limits.array("effort")
    _refuse_static_overload(s, co.effort_c[:, :5], effort_limit)
    with np.errstate(divide="ignore"):
        x_max = np.min((actuator_limits.array("velocity") / np.abs(co.A)) ** 2, axis=1)
    rows = (np.hstack([co.A, co.effort_a[:, :5]]), np.hstack([co.B, co.effort_b[:, :5]]),
            np.hstack([np.zeros_like(co.A), co.effort_c[:, :5]]),
            np.concatenate([actuator_limits.array("acceleration"), effort_limit]))
    speed = time_optimal_speed(s, x_max, *rows)
    stopped = np.flatnonzero(speed[:-1] + speed[1:] <= 0.0)
    if len(stopped):
        raise PathRefusedError("the drives would have to stand still there (the load at rest is at an effort "
                               "limit)", float(s[stopped[0]]))
    timing = path_timing(s, speed)
    if retime:
        timing = _linear_timing(s, np.minimum(x_max, X_CAP), rows, (co.A, actuator_limits.array("velocity"))) or timing
    return PlannedPath(path=path, timing=timing, geometry=geom, mass=mass, wrench=W,
                       solve_time_s=time.perf_counter() - start)


def _linear_timing(s, x_max, rows, velocity) -> Optional[LinearTiming]:
    """The re-timed profile (retime.linear_profile) and its timing; None when it fails its checks or has a rest
    inside the path (then toppra's profile stands)."""
    profile = linear_profile(s, x_max, *rows, velocity)
    if profile is None or not np.all(profile.x[1:-1] > 0.0):
        return None
    timing = linear_timing(s, np.sqrt(profile.x), profile.u0, profile.u1)
    return timing if np.all(np.isfinite(timing.t)) else None


def _refuse_static_overload(s: NDArray[np.float64], at_rest: NDArray[np.float64], limit: NDArray[np.float64]) -> None:
    """Refuse at the first s where holding the platform at rest (gravity and the load) already needs more than an
    effort limit: no motion can pass there."""
    over = np.abs(at_rest) > limit
    bad = np.flatnonzero(over.any(axis=1))
    if len(bad):
        i = int(bad[0])
        j = int(np.flatnonzero(over[i])[0])
        unit = "N" if j < 3 else "N m"
        raise PathRefusedError(f"holding the load there needs |{EFFORT_NAMES[j]}| = {abs(at_rest[i, j]):.6g} {unit}, "
                               f"above limits.actuator_effort {limit[j]:g} {unit}", float(s[i]))
