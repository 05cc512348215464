"""plan_program: a CAM Program to drive trajectories, within the tolerance, the feed and every drive limit
(docs/machining.md). No ROS.

The path (machining.path) is sampled on a grid (GRID_STEP along the moves, at most a quarter of a move apart,
BLEND_POINTS over each lone blend), mapped to q and the actuators (machining.joints), checked like `upu5dof plan`
checks its path (stroke, angles, condition, clearance: core.planning.checks.check_path on the q of every grid
point and of the output samples at least every CHECK_STEP of the path), and timed (machining.timing). The output
samples are then judged as the issue judges them: each drive's velocity and acceleration at the samples, and the
finite differences at the output rate of the actuators, of the velocities and of the accelerations (the jerk), and
the efforts. Where a sample exceeds a velocity, acceleration or jerk limit, the fraction of that limit the timing
takes (from timing.PLAN_MARGIN) is lowered on the grid around it, and where an effort exceeds EFFORT_MARGIN of
its limit the speed cap is; the timing is then solved again, ROUNDS times at most. A run that still exceeds a limit
is slowed as a whole (the same motion in a longer time: velocities by k, accelerations by k^2, jerks by k^3), so
every sample is within its limits by that judgement.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import NDArray

from ..actuator_limits import ActuatorLimits
from ..clearance import ClearanceCheck
from ..dynamics import inverse_dynamics
from ..errors import PathRefusedError
from ..geometry import Geometry, Limits
from ..mass import MassModel
from ..planning.checks import check_path
from ..planning.sampling import path_timing, sample_times
from ..pose import pose_from_q
from ..rates import accel_from_rates, twist_from_rates
from ..tool import Tool, Workpiece
from ..tool_kinematics import tool_pose
from .judge import cap_limits, checked_samples, judged_limits, limit_use, lower_fractions
from .joints import MIN_SPAN, JointSamples, first_unreachable, joint_samples, piece_steps, tool_frames
from .path import MachiningPath, machining_path
from .program import Program, ProgramError
from .refine import refined
from .timing import PLAN_MARGIN, jerk_limited_profile, run_starts, speed_caps

GRID_STEP = 5e-4          # m of s between grid points along the moves
#: Grid points over a lone blend (one that stays within half of either move).
BLEND_POINTS = 9
ROUNDS = 6
#: Refine the double-S to the time-optimal timing (machining.refine) where it can.
REFINE = True
#: Rounds of slowing a run that still exceeds a limit after ROUNDS (each by what its worst sample needs).
SLOW_ROUNDS = 8
#: The efforts are kept within this fraction of their limits (they are interpolated between samples).
EFFORT_MARGIN = 0.97
#: A sample at this fraction of its move's programmed feed or more is "at the feed" (MachiningPlan.time_at_feed).
AT_FEED = 0.99
#: The efforts are computed at every this many output samples and interpolated in between.
EFFORT_EVERY = 4


class MachiningRefusedError(ProgramError):
    """A program the machine cannot run: the reason and the program line where it happens."""


@dataclass(frozen=True)
class MachiningSamples:
    t: NDArray[np.float64]
    s: NDArray[np.float64]
    q: NDArray[np.float64]
    actuators: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    effort: NDArray[np.float64]
    tool_position: NDArray[np.float64]
    tool_axis: NDArray[np.float64]
    feed: NDArray[np.float64]
    limit: list
    contour_error: NDArray[np.float64]
    axis_error: NDArray[np.float64]


class _QPath:
    """check_path's view of precomputed poses: q(s) for s = their indices."""

    def __init__(self, q):
        self._q = q

    def q(self, s):
        return self._q[np.asarray(s, dtype=np.int64)]


def _grid(path: MachiningPath):
    """(s, piece, edge) of the grid: per run ascending (a stop's s again as the next run's first point); edge: the
    ends of the lone blends (critical points of the timing: their bounds stay within them)."""
    span = path.s1 - path.s0
    use = np.flatnonzero(span > MIN_SPAN)
    n = np.maximum(2, np.ceil(span[use] / np.minimum(GRID_STEP, span[use] / 4.0)).astype(np.int64) + 1)
    piece = np.repeat(use, n)
    x = np.arange(len(piece)) - np.repeat(np.cumsum(n) - n, n)
    s = path.s0[piece] + span[piece] * x / np.repeat(n - 1, n)
    edge = np.zeros(len(s), dtype=bool)
    k = np.flatnonzero(path.lone_blends())
    if len(k):
        x = np.linspace(-1, 1, BLEND_POINTS)
        sb = (path.point_s[k][:, None] + path.blend_sizes[k][:, None] * x).ravel()
        run = np.repeat(path.run[np.searchsorted(path.segment, k)], BLEND_POINTS)
        s, piece = np.concatenate([s, sb]), np.concatenate([piece, path.piece_at(sb, run)])
        edge = np.concatenate([edge, np.tile(np.abs(x) == 1, len(k))])
    run = path.run[piece]
    order = np.lexsort((~edge, s, run))
    s, piece, run, edge = s[order], piece[order], run[order], edge[order]
    keep = np.ones(len(s), dtype=bool)
    keep[1:] = (run[1:] != run[:-1]) | (s[1:] - s[:-1] > 1e-12 * max(1.0, path.length))
    return s[keep], piece[keep], edge[keep]


def tool_wrench(geom: Geometry, tool: Tool, part: Workpiece, q, wrench) -> NDArray[np.float64]:
    """The process load (F, T) at the tip in the part frame as (F; T about o) in the base frame, per pose (n, 6)."""
    W = np.asarray(wrench, dtype=np.float64)
    F, T = part.rotation @ W[:3], part.rotation @ W[3:]
    tip, _ = tool_pose(geom, tool, q)
    o, _ = pose_from_q(geom, q)
    return np.column_stack([np.broadcast_to(F, (len(q), 3)), T + np.cross(tip - o, F)])


def _refuse(path: MachiningPath, piece: int, reason: str, s: Optional[float] = None):
    line = int(path.lines(np.array([piece]), None if s is None else np.array([s]))[0])
    raise MachiningRefusedError(reason, line, path.program.source)


def _checked(geom, limits, tool, part, path, s, piece, clearance, cal=None) -> JointSamples:
    js = joint_samples(geom, tool, part, path, s, piece, calibration=cal)
    if not js.ok.all():
        k = int(np.flatnonzero(~js.ok)[0])
        _, reason = first_unreachable(geom, tool, part, js.bad_tip, js.bad_axis, np.zeros(len(js.bad_tip), bool), cal)
        _refuse(path, int(piece[k]), f"the tool cannot reach there: {reason}", s[k])
    try:
        check_path(geom, limits, _QPath(js.q), np.arange(len(s), dtype=np.float64), clearance)
    except PathRefusedError as exc:
        k = int(exc.s)
        _refuse(path, int(piece[k]), exc.reason, s[k])
    return js


@dataclass(frozen=True)
class MachiningPlan:
    path: MachiningPath
    samples: MachiningSamples
    duration: float
    rate: float
    solve_time_s: float
    jerk_limited: bool

    @property
    def time_at_feed(self) -> float:
        """Seconds of the cycle with the tip at AT_FEED or more of its move's programmed feed (feed moves only)."""
        smp = self.samples
        F = self.path.feed[self.path.piece_at(smp.s)]
        dt = np.diff(smp.t, append=smp.t[-1])
        return float(np.sum(dt[np.isfinite(F) & (smp.feed >= AT_FEED * F)]))

    @property
    def peak_jerk(self) -> NDArray[np.float64]:
        a, t = self.samples.acceleration, self.samples.t
        if len(t) < 2:
            return np.zeros(5)
        return np.max(np.abs(np.diff(a, axis=0)) / np.diff(t)[:, None], axis=0)


def plan_program(geom: Geometry, limits: Limits, actuator_limits: ActuatorLimits, mass: MassModel, tool: Tool,
                 part: Workpiece, program: Program, rate: float, tolerance: float = 1e-5,
                 angle_tolerance: float = 1e-3, exact_stop: bool = False, jerk_limit: bool = True,
                 wrench=None, clearance: Optional[ClearanceCheck] = None, calibration=None) -> MachiningPlan:
    """The fastest motion along the program's blended path (module docstring). MachiningRefusedError with the
    program line where the tool cannot reach, the limits or the clearance fail, or the drives cannot follow; on a
    calibrated machine (`calibration`, a CalibratedModel) through its tool IK (machining.joints)."""
    start = time.perf_counter()
    for name, x in (("tolerance", tolerance), ("angle tolerance", angle_tolerance), ("rate", rate)):
        if not (np.isfinite(x) and x > 0):
            raise ProgramError(f"the {name} must be a positive number, got {x}", None, program.source)
    W = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=np.float64)
    if W.shape != (6,) or not np.all(np.isfinite(W)):
        raise ProgramError(f"the wrench must be 6 finite numbers (Fx Fy Fz Tx Ty Tz), got {wrench}")
    path = machining_path(program, tolerance, angle_tolerance, exact_stop)
    s, piece, edge = _grid(path)
    run = path.run[piece]
    js = _checked(geom, limits, tool, part, path, s, piece, clearance, calibration)
    feed = path.feed[piece]
    vel, acc, jerk = (actuator_limits.array(k) for k in ("velocity", "acceleration", "jerk"))
    effort_limit = actuator_limits.array("effort")
    scale, margin = np.ones(len(s)), np.full((len(s), 3), PLAN_MARGIN)
    steps = piece_steps(path)
    judged = (vel, acc, jerk if jerk_limit else np.full(5, np.inf))
    slowed = False
    for _ in range(ROUNDS):
        if jerk_limit:
            caps = speed_caps(js.A, js.B, js.C, js.dtip, feed, vel, acc, jerk, scale, margin)
            prof, sections = jerk_limited_profile(s, run, caps, edge)
            duration, state, starts = prof.duration, prof.state, run_starts(prof, sections, run)
        else:
            caps = speed_caps(js.A, js.B, np.zeros_like(js.C), js.dtip, feed, vel, acc, np.full(5, 1e300), scale,
                              margin)
            duration, state, starts = _topp(s, run, js, caps, acc, margin[:, 1])
        t = sample_times(duration, rate)
        smp = _samples(geom, tool, part, mass, path, steps, t, state, caps, s, W, calibration)
        over = np.max(np.abs(smp.effort[:, :5]) / effort_limit, axis=1)
        use = limit_use(smp, *judged)
        if not np.any(over > EFFORT_MARGIN) and not np.any(use > 1.0):
            break
        if np.any(over > EFFORT_MARGIN):
            scale[_within(s, smp.s[over > EFFORT_MARGIN], 5 * GRID_STEP)] *= 0.8
        lower_fractions(margin, s, smp.s, use)
    else:
        if np.any(over > EFFORT_MARGIN):
            k = int(np.argmax(over))
            _refuse(path, int(path.piece_at(np.array([smp.s[k]]))[0]), "the drives cannot hold the efforts there "
                    f"(the load at rest, or its inertia, is at an effort limit: {over[k]:.3g} x the limit)",
                    smp.s[k])
        duration, smp = _slowed(geom, tool, part, mass, path, steps, caps, s, W, rate, duration, state, starts,
                                smp, judged, calibration)
        slowed = True
    if jerk_limit and REFINE and not slowed:
        grid = (s, piece, run, edge, path.in_blend(s, piece, True))
        better = _refine(geom, tool, part, mass, path, steps, caps, grid, state, starts, smp, use, duration, W, rate,
                         (vel, acc, jerk), effort_limit, judged, calibration)
        duration, smp = better if better is not None else (duration, smp)
    _check_samples(geom, limits, tool, part, path, smp, clearance)
    return MachiningPlan(path=path, samples=smp, duration=duration, rate=rate,
                         solve_time_s=time.perf_counter() - start, jerk_limited=jerk_limit)


def _refine(geom, tool, part, mass, path, steps, caps, grid, state, starts, smp0, use0, duration, W, rate, lims,
            effort_limit, judged, cal):
    """machining.refine's plan, its samples named after what binds (judge.judged_limits); None: the double-S's
    (smp0, judged as use0)."""
    def joints(s, run):
        piece = path.piece_at(s, run)
        return joint_samples(geom, tool, part, path, s, piece, steps, calibration=cal), piece

    def sample(t, st):
        return _samples(geom, tool, part, mass, path, steps, t, st, caps, grid[0], W, cal)

    def efforts(smp):
        return np.abs(smp.effort[:, :5]) / effort_limit

    def feed_use(smp):
        F = path.feed[path.piece_at(smp.s)]
        return np.where(np.isfinite(F), smp.feed / F, 0.0)

    worst = np.maximum.reduce([np.max(use0, axis=(1, 2)), np.max(efforts(smp0), axis=1), feed_use(smp0)])
    out = refined(grid, state, starts, (smp0.t, worst, feed_use(smp0) >= AT_FEED), joints, lambda p: path.feed[p],
                  lims, sample, lambda smp: (limit_use(smp, *judged), np.max(efforts(smp), axis=1) > EFFORT_MARGIN),
                  duration, rate)
    if out is None:
        return None
    names = judged_limits(out[2], feed_use(out[1]), efforts(out[1]),
                          path.in_blend(out[1].s, path.piece_at(out[1].s), lone_only=True), out[1].feed <= 1e-9)
    return out[0], dataclasses.replace(out[1], limit=names)


def _within(grid_s, hot, radius):
    """Whether each grid point is within `radius` (m of s) of one of the s values `hot`."""
    hot = np.sort(hot)
    i = np.searchsorted(hot, grid_s)
    lo = np.abs(grid_s - hot[np.clip(i - 1, 0, len(hot) - 1)])
    hi = np.abs(grid_s - hot[np.clip(i, 0, len(hot) - 1)])
    return np.minimum(lo, hi) <= radius


def _slowed(geom, tool, part, mass, path, steps, caps, grid_s, W, rate, duration, state, starts, smp, judged, cal):
    """The plan with each run whose samples still exceed a limit slowed as a whole (module docstring);
    MachiningRefusedError if a run still does after SLOW_ROUNDS."""
    bounds = np.append(starts, duration)
    k = np.ones(len(starts))
    new = bounds.copy()
    for _ in range(SLOW_ROUNDS + 1):
        worst = np.max(limit_use(smp, *judged), axis=2)                     # (n, 3)
        if not np.any(worst > 1.0):
            return duration, smp
        r = np.clip(np.searchsorted(new, smp.t, side="right") - 1, 0, len(k) - 1)
        with np.errstate(divide="ignore"):
            need = np.minimum.reduce([1 / worst[:, 0], 1 / np.sqrt(worst[:, 1]), 1 / np.cbrt(worst[:, 2])])
        f = np.ones(len(k))
        np.minimum.at(f, r, np.minimum(1.0, 0.999 * need))
        k = k * f
        new = np.concatenate([[0.0], np.cumsum(np.diff(bounds) / k)])

        def scaled(t, new=new, k=k):
            i = np.clip(np.searchsorted(new, t, side="right") - 1, 0, len(k) - 1)
            ss, sd, sdd, sddd, sec = state(np.minimum(bounds[i] + (t - new[i]) * k[i], bounds[i + 1]))
            return ss, sd * k[i], sdd * k[i] ** 2, sddd * k[i] ** 3, sec
        duration = float(new[-1])
        smp = _samples(geom, tool, part, mass, path, steps, sample_times(duration, rate), scaled, caps, grid_s, W, cal)
    i = int(np.argmax(np.max(worst, axis=1)))
    _refuse(path, int(path.piece_at(smp.s[i:i + 1])[0]), "the drives cannot follow the path there (a limit still "
            f"exceeded {np.max(worst[i]):.3g} x after slowing the run)", smp.s[i])


def _topp(s, run, js, caps, acc, margin):
    """The acceleration-limited plan: TOPP-RA per run (rest to rest) under the caps and the acceleration rows (each
    at its point's fraction of the limits)."""
    from ..planning.solver import time_optimal_speed
    timings, offsets, t0 = [], [], 0.0
    for r in np.unique(run):
        g = np.flatnonzero(run == r)
        speed = time_optimal_speed(s[g], caps.cap[g] ** 2, js.A[g] / margin[g, None], js.B[g] / margin[g, None],
                                   np.zeros((len(g), 5)), acc)
        timing = path_timing(s[g], speed)
        timings.append(timing)
        offsets.append(t0)
        t0 += timing.duration
    offsets = np.array(offsets)

    def state(t):
        k = np.clip(np.searchsorted(offsets, t, side="right") - 1, 0, len(offsets) - 1)
        out = [np.zeros(len(t)) for _ in range(3)]
        for r in np.unique(k):
            m = k == r
            st = timings[r].state(np.clip(t[m] - offsets[r], 0.0, timings[r].duration))
            for o, x in zip(out, st):
                o[m] = x
        return out[0], out[1], out[2], np.zeros(len(t)), np.zeros(len(t), dtype=np.int64)
    return t0, state, offsets


def _samples(geom, tool, part, mass, path, steps, t, state, caps, grid_s, W, calibration=None) -> MachiningSamples:
    ss, sd, sdd, sddd, _ = state(t)
    ss = np.clip(ss, 0.0, path.length)
    piece = path.piece_at(ss)
    js = joint_samples(geom, tool, part, path, ss, piece, steps, third=False, calibration=calibration)
    if not js.ok.all():
        k = int(np.flatnonzero(~js.ok)[0])
        _refuse(path, int(piece[k]), "the tool cannot reach there", ss[k])
    v = js.A * sd[:, None]
    a = js.A * sdd[:, None] + js.B * (sd**2)[:, None]
    effort = _efforts(geom, tool, part, mass, js, t, sd, sdd, W)
    tip_b, axis_b = tool_frames(geom, tool, js)
    R, o = part.rotation, np.asarray(part.position)
    tip, axis = (tip_b - o) @ R, axis_b @ R
    contour, angle = path.deviations(ss, piece, tip, axis)
    limit = cap_limits(path, piece, ss, sd, sdd, sddd, caps, grid_s)
    return MachiningSamples(t=t, s=ss, q=js.q, actuators=js.act, velocity=v, acceleration=a, effort=effort,
                            tool_position=tip, tool_axis=axis, feed=js.dtip * sd, limit=limit,
                            contour_error=contour, axis_error=angle)


def _efforts(geom, tool, part, mass, js, t, sd, sdd, W) -> NDArray[np.float64]:
    """The efforts (n, 6) of the mass model, gravity and the process load at every EFFORT_EVERY-th sample (and the
    last), linear in t between them (they change smoothly: the jerk is bounded)."""
    k = np.unique(np.append(np.arange(0, len(t), EFFORT_EVERY), len(t) - 1))
    q, dq, sdk = js.q[k], js.dq[k], sd[k, None]
    qd, qdd = dq * sdk, js.ddq[k] * sdk**2 + dq * sdd[k, None]
    wrench = tool_wrench(geom, tool, part, q, W) if np.any(W) else None
    effort = inverse_dynamics(geom, mass, q, twist_from_rates(geom, q, qd), accel_from_rates(geom, q, qd, qdd),
                              wrench).total
    if len(k) == len(t):
        return effort
    return np.column_stack([np.interp(t, t[k], effort[:, i]) for i in range(effort.shape[1])])


def _check_samples(geom, limits, tool, part, path, smp, clearance) -> None:
    """check_path on the output samples (checked_samples: with the grid's, the whole path at least every
    CHECK_STEP)."""
    k = checked_samples(smp.s)
    try:
        check_path(geom, limits, _QPath(smp.q[k]), np.arange(len(k), dtype=np.float64), clearance)
    except PathRefusedError as exc:
        i = int(k[int(exc.s)])
        _refuse(path, int(path.piece_at(np.array([smp.s[i]]))[0]), exc.reason, smp.s[i])
