"""plan_program: a CAM Program to drive trajectories, within the tolerance, the feed and every drive limit
(docs/machining.md). No ROS.

The path (machining.path) is sampled on a grid (GRID_STEP along straights, BLEND_POINTS per blend), mapped to q and
the actuators (machining.joints), checked like `upu5dof plan` checks its path (stroke, angles, condition,
clearance: core.planning.checks.check_path on the q of the grid and of every output sample), and timed
(machining.timing). Efforts (the mass model, gravity and the process load) are checked at the output samples; where
one exceeds its limit the speed cap is lowered around it and the timing solved again (EFFORT_ROUNDS).
"""
from __future__ import annotations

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
from .joints import MIN_SPAN, JointSamples, first_unreachable, joint_samples, piece_steps
from .path import BLEND, MachiningPath, machining_path, programmed_axis_error
from .program import Program, ProgramError
from .timing import PLAN_MARGIN, jerk_limited_profile, speed_caps

GRID_STEP = 5e-4          # m of s between grid points on straights
BLEND_POINTS = 9
EFFORT_ROUNDS = 6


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
    s, piece = [], []
    for i in range(len(path.s0)):
        span = path.s1[i] - path.s0[i]
        if span <= MIN_SPAN and not (path.kind[i] == BLEND and span > 0):
            continue
        n = BLEND_POINTS if path.kind[i] == BLEND else max(2, int(np.ceil(span / GRID_STEP)) + 1)
        x = np.linspace(path.s0[i], path.s1[i], n)
        first = not s or path.run[piece[-1][0]] != path.run[i]
        s.append(x if first else x[1:])
        piece.append(np.full(len(s[-1]), i))
    return np.concatenate(s), np.concatenate(piece)


def tool_wrench(geom: Geometry, tool: Tool, part: Workpiece, q, wrench) -> NDArray[np.float64]:
    """The process load (F, T) at the tip in the part frame as (F; T about o) in the base frame, per pose (n, 6)."""
    W = np.asarray(wrench, dtype=np.float64)
    F, T = part.rotation @ W[:3], part.rotation @ W[3:]
    tip, _ = tool_pose(geom, tool, q)
    o, _ = pose_from_q(geom, q)
    return np.column_stack([np.broadcast_to(F, (len(q), 3)), T + np.cross(tip - o, F)])


def _refuse(path: MachiningPath, piece: int, reason: str):
    line = int(path.lines(np.array([piece]))[0])
    raise MachiningRefusedError(reason, line, path.program.source)


def _checked(geom, limits, tool, part, path, s, piece, clearance) -> JointSamples:
    js = joint_samples(geom, tool, part, path, s, piece)
    if not js.ok.all():
        k = int(np.flatnonzero(~js.ok)[0])
        _, reason = first_unreachable(geom, tool, part, js.bad_tip, js.bad_axis, np.zeros(len(js.bad_tip), bool))
        _refuse(path, int(piece[k]), f"the tool cannot reach there: {reason}")
    try:
        check_path(geom, limits, _QPath(js.q), np.arange(len(s), dtype=np.float64), clearance)
    except PathRefusedError as exc:
        _refuse(path, int(piece[int(exc.s)]), exc.reason)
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
    def peak_jerk(self) -> NDArray[np.float64]:
        a, t = self.samples.acceleration, self.samples.t
        if len(t) < 2:
            return np.zeros(5)
        return np.max(np.abs(np.diff(a, axis=0)) / np.diff(t)[:, None], axis=0)


def plan_program(geom: Geometry, limits: Limits, actuator_limits: ActuatorLimits, mass: MassModel, tool: Tool,
                 part: Workpiece, program: Program, rate: float, tolerance: float = 1e-5,
                 angle_tolerance: float = 1e-3, exact_stop: bool = False, jerk_limit: bool = True,
                 wrench=None, clearance: Optional[ClearanceCheck] = None) -> MachiningPlan:
    """The fastest motion along the program's blended path (module docstring). MachiningRefusedError with the
    program line where the tool cannot reach, the limits or the clearance fail, or the drives cannot follow."""
    start = time.perf_counter()
    for name, x in (("tolerance", tolerance), ("angle tolerance", angle_tolerance), ("rate", rate)):
        if not (np.isfinite(x) and x > 0):
            raise ProgramError(f"the {name} must be a positive number, got {x}", None, program.source)
    W = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=np.float64)
    if W.shape != (6,) or not np.all(np.isfinite(W)):
        raise ProgramError(f"the wrench must be 6 finite numbers (Fx Fy Fz Tx Ty Tz), got {wrench}")
    path = machining_path(program, tolerance, angle_tolerance, exact_stop)
    s, piece = _grid(path)
    run = path.run[piece]
    js = _checked(geom, limits, tool, part, path, s, piece, clearance)
    feed = path.feed[piece]
    vel, acc, jerk = (actuator_limits.array(k) for k in ("velocity", "acceleration", "jerk"))
    effort_limit = actuator_limits.array("effort")
    scale = np.ones(len(s))
    steps = piece_steps(path)
    for _ in range(EFFORT_ROUNDS):
        if jerk_limit:
            caps = speed_caps(js.A, js.B, js.C, js.dtip, feed, vel, acc, jerk, scale)
            prof, _ = jerk_limited_profile(s, run, caps)
            duration, state = prof.duration, prof.state
        else:
            caps = speed_caps(js.A, js.B, np.zeros_like(js.C), js.dtip, feed, vel, acc, np.full(5, 1e300), scale)
            duration, state = _topp(s, run, js, caps, acc, mass, geom, effort_limit)
        t = sample_times(duration, rate)
        smp = _samples(geom, tool, part, mass, path, steps, t, state, caps, s, W)
        over = np.max(np.abs(smp.effort[:, :5]) / effort_limit, axis=1)
        if not np.any(over > PLAN_MARGIN):
            break
        hot = smp.s[over > PLAN_MARGIN]
        near = np.any(np.abs(s[:, None] - hot[None]) <= 5 * GRID_STEP, axis=1)
        scale[near] *= 0.8
    else:
        k = int(np.argmax(over))
        _refuse(path, int(path.piece_at(np.array([smp.s[k]]))[0]), "the drives cannot hold the efforts there "
                f"(the load at rest, or its inertia, is at an effort limit: {over[k]:.3g} x the limit)")
    _check_samples(geom, limits, tool, part, path, smp, clearance)
    return MachiningPlan(path=path, samples=smp, duration=duration, rate=rate,
                         solve_time_s=time.perf_counter() - start, jerk_limited=jerk_limit)


def _topp(s, run, js, caps, acc, mass, geom, effort_limit):
    """The acceleration-limited plan: TOPP-RA per run (rest to rest) under the caps and the acceleration rows."""
    from ..planning.solver import time_optimal_speed
    timings, offsets, t0 = [], [], 0.0
    for r in np.unique(run):
        g = np.flatnonzero(run == r)
        speed = time_optimal_speed(s[g], caps.cap[g] ** 2, js.A[g], js.B[g], np.zeros((len(g), 5)), PLAN_MARGIN * acc)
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
    return t0, state


def _samples(geom, tool, part, mass, path, steps, t, state, caps, grid_s, W) -> MachiningSamples:
    ss, sd, sdd, sddd, _ = state(t)
    ss = np.clip(ss, 0.0, path.length)
    piece = path.piece_at(ss)
    js = joint_samples(geom, tool, part, path, ss, piece, steps)
    if not js.ok.all():
        k = int(np.flatnonzero(~js.ok)[0])
        _refuse(path, int(piece[k]), "the tool cannot reach there")
    v = js.A * sd[:, None]
    a = js.A * sdd[:, None] + js.B * (sd**2)[:, None]
    qd = js.dq * sd[:, None]
    qdd = js.ddq * (sd**2)[:, None] + js.dq * sdd[:, None]
    twist, accel = twist_from_rates(geom, js.q, qd), accel_from_rates(geom, js.q, qd, qdd)
    wrench = tool_wrench(geom, tool, part, js.q, W)
    effort = inverse_dynamics(geom, mass, js.q, twist, accel, wrench).total
    tip_b, axis_b = tool_pose(geom, tool, js.q)
    R, o = part.rotation, np.asarray(part.position)
    tip, axis = (tip_b - o) @ R, axis_b @ R
    k = path.segment[piece]
    segs = np.where((path.kind[piece] == BLEND)[:, None], np.column_stack([k - 1, k]), np.column_stack([k, k]))
    contour, angle = programmed_axis_error(path.program, tip, axis, segs)
    limit = _limits(path, piece, ss, sd, sdd, sddd, caps, grid_s)
    return MachiningSamples(t=t, s=ss, q=js.q, actuators=js.act, velocity=v, acceleration=a, effort=effort,
                            tool_position=tip, tool_axis=axis, feed=js.dtip * sd, limit=limit,
                            contour_error=contour, axis_error=angle)


def _limits(path, piece, s, sd, sdd, sddd, caps, grid_s) -> list:
    """What binds at each sample: the cap's term at the cap, else the path jerk or acceleration bound."""
    g = np.clip(np.searchsorted(grid_s, s), 0, len(grid_s) - 1)
    cap = np.interp(s, grid_s, caps.cap)
    out = np.where(sd >= 0.99 * cap, caps.cap_name[g], None)
    blend = (path.kind[piece] == BLEND) & (sd >= 0.99 * cap)
    out = np.where(blend & np.char.startswith(caps.cap_name[g].astype(str), "acceleration"), "corner", out)
    out = np.where((out == None) & (np.abs(sddd) >= 0.98 * caps.jmax[g]), caps.jmax_name[g], out)  # noqa: E711
    out = np.where((out == None) & (np.abs(sdd) >= 0.98 * caps.amax[g]), caps.amax_name[g], out)  # noqa: E711
    out = np.where((out == None) & (sd <= 1e-9), "stop", out)  # noqa: E711
    out = np.where(out == None, "corner", out)  # noqa: E711
    return [str(x) for x in out]


def _check_samples(geom, limits, tool, part, path, smp, clearance) -> None:
    """check_path on the output samples."""
    try:
        check_path(geom, limits, _QPath(smp.q), np.arange(len(smp.t), dtype=np.float64), clearance)
    except PathRefusedError as exc:
        _refuse(path, int(path.piece_at(np.array([smp.s[int(exc.s)]]))[0]), exc.reason)
