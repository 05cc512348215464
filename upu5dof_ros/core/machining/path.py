"""The machining path of a Program: the tip straight between consecutive points and the axis on the great circle
between their vectors, in proportion to the same parameter, with the corners blended within a tolerance.

The path parameter s is the polyline's arc length: the moves follow each other along s, each as long as its tip
move (a pure reorientation, a move of the axis alone, has s = REORIENT_LENGTH x its angle). Each blended corner k
(at s_k, between move k-1 and move k) adds to the polyline a correction of half-width h_k along s,
    tip:  (t_k - t_{k-1}) (h_k u^3 (2 - u) - max(sigma, 0)),   u = (sigma / h_k + 1) / 2,   sigma = s - s_k,
    axis: (S(u) - H(sigma)) (n_k(s) - n_{k-1}(s)),   S the quintic smoothstep, n_j the great circle of move j
          extended, and the sum normalised,
zero for |sigma| >= h_k. Alone (h_k at most half of either move) the tip's correction is the quintic Bezier with
control points at h, 3h/5, h/5 on either side of the corner: the tip's direction turns with the cubic smoothstep,
its curvature vanishes at both ends, so the tip is C2 in s. The corrections add up, so a blend may reach over its
neighbours' (at most REACH moves on either side, never across a stop): on a dense program of gentle corners (a
surface sampled every millimetre) they overlap into one smooth curve whose curvature is the surface's rather than
each corner's turn concentrated within half a step (the cause of the slow dense programs of the first version).
Each h_k starts at tolerance / dev1(turn) (dev1: the largest deviation of a lone blend of h = 1) within its
reach, and the blends are shrunk where the tip leaves the polyline by more than the tolerance, or the axis the
programmed axis by more than the angle tolerance (measured on CHECK_SAMPLES points over every blend, the deviation
kept within FILL of the tolerance). No blend (a stop, speed 0) with `exact_stop`, between a rapid and a feed move,
at a pure reorientation, at a reversal (a turn above REVERSAL_ANGLE) and where the blend would be narrower than
MIN_BLEND. Between stops (a run) the path is C2 in s; each move extends naturally beyond its ends (lines and
great circles), which the finite-difference derivatives use at a run's ends.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from ..rotations import angle_between, great_circle
from .program import Program, ProgramError

#: The parameter length (m) per radian of a pure reorientation (a move of the axis with the tip still).
REORIENT_LENGTH = 0.1
#: A tip move shorter than this (m) is no move: the segment is a pure reorientation.
ZERO_MOVE = 1e-9
#: A turn of the tip's direction above this (rad) is a reversal: a stop, never a blend.
REVERSAL_ANGLE = math.radians(175.0)
#: A blend reaches at most this many moves on either side of its corner.
REACH = 3
#: The blends keep the measured deviations within this fraction of the tolerances (the check points' resolution).
FILL = 0.995
#: Points over u in [0, 1] at which a lone blend's deviation dev1 is measured, and points over each blend at which
#: the deviations of the path (the blends added up) are checked (a lone blend; one that overlaps others).
BLEND_SAMPLES = 65
CHECK_SAMPLES = 65
OVERLAP_SAMPLES = 13
SHRINK_ROUNDS = 40
CHUNK = 1 << 17
#: The smallest half-width of a blend (m): a corner that would need less is a stop (its speed would be nearly zero
#: anyway, and the finite-difference steps stay above a fraction of it).
MIN_BLEND = 2e-6
_U = np.linspace(0.0, 1.0, BLEND_SAMPLES)
_BERN = np.array([math.comb(5, i) * _U**i * (1 - _U) ** (5 - i) for i in range(6)]).T      # (U, 6)
_OFFS = np.array([-1.0, -0.6, -0.2, 0.2, 0.6, 1.0])        # control points: corner + L * off * dir
_CHECK = np.linspace(-1.0, 1.0, CHECK_SAMPLES)
_CHECK_OVERLAP = np.linspace(-1.0, 1.0, OVERLAP_SAMPLES)


def _dev1(t1: NDArray[np.float64], t2: NDArray[np.float64]) -> NDArray[np.float64]:
    """The largest distance from the polyline of the blend of size L = 1 at corners with unit directions t1, t2
    (on BLEND_SAMPLES points; it is the middle one's, where the nearest move changes)."""
    ctrl = _OFFS[None, :, None] * np.where((_OFFS < 0)[None, :, None], t1[:, None], t2[:, None])   # corner at 0
    b = np.einsum("uk,nkd->nud", _BERN, ctrl)
    d_in = _dist_to_segment(b, -t1[:, None], np.zeros_like(t1)[:, None])
    d_out = _dist_to_segment(b, np.zeros_like(t2)[:, None], t2[:, None])
    return np.max(np.minimum(d_in, d_out), axis=1)


def _dist_to_segment(x, a, b):
    """Distances (...) of points x (..., 3) to segments a-b (..., 3)."""
    ab = b - a
    den = np.maximum(np.sum(ab * ab, axis=-1), 1e-300)
    u = np.clip(np.sum((x - a) * ab, axis=-1) / den, 0.0, 1.0)
    return np.linalg.norm(x - a - u[..., None] * ab, axis=-1)


@dataclass(frozen=True)
class MachiningPath:
    """The path along s. Per piece (a move with a length, in order): s0, s1, its move (`segment`, k: from point
    k to k+1), its run (between stops) and feed cap (m/s of the tip; inf for rapids). Per move: the tip's unit
    direction, the axis' great circle (unit axis w, rad per m of s). Per point: its s, its blend's half-width
    (`blend_sizes`, 0 at the ends and at stops) and the change of tip direction there. stops: the s of every stop
    (with 0 and the end); run_first, run_last: the first and last piece of each run."""

    program: Program
    s0: NDArray[np.float64]
    s1: NDArray[np.float64]
    segment: NDArray[np.int64]
    run: NDArray[np.int64]
    feed: NDArray[np.float64]
    seg_tdir: NDArray[np.float64]
    seg_w: NDArray[np.float64]
    seg_rate: NDArray[np.float64]
    seg_angle: NDArray[np.float64]
    seg_tan: NDArray[np.float64]            # w x N at the move's start: the axis there turns toward it
    in_tan: NDArray[np.float64]             # per point: w x N of the incoming move (its great circle's tangent)
    point_s: NDArray[np.float64]
    blend_sizes: NDArray[np.float64]
    corner_dt: NDArray[np.float64]
    corner_run: NDArray[np.int64]           # per point: the run of its blend (-1: none)
    seg_run: NDArray[np.int64]              # per move: its run (-2: no piece)
    stops: NDArray[np.float64]
    run_first: NDArray[np.int64]
    run_last: NDArray[np.int64]

    @property
    def length(self) -> float:
        return float(self.s1[-1])

    def piece_at(self, s: NDArray[np.float64], run: NDArray[np.int64] | None = None) -> NDArray[np.int64]:
        """The piece of each s; within a run's pieces when `run` is given (beyond its ends: its end pieces)."""
        i = np.searchsorted(self.s0, s, side="right") - 1
        i = np.clip(i, 0, len(self.s0) - 1)
        if run is not None:
            i = np.clip(i, self.run_first[run], self.run_last[run])
        return i

    def _blends(self, s, j):
        """Per offset of the corners of j's run that can reach move j: (rows, corner, sigma, u, below) of the
        active ones."""
        m = len(self.point_s) - 1
        for o in range(1 - REACH, REACH + 1):
            k = np.clip(j + o, 0, m)                    # the ends (points 0 and m) have no blend
            sig = s - self.point_s[k]
            rows = np.flatnonzero((np.abs(sig) < self.blend_sizes[k]) & (self.corner_run[k] == self.seg_run[j]))
            if len(rows):
                sg = sig[rows]
                yield rows, k[rows], sg, 0.5 * (sg / self.blend_sizes[k[rows]] + 1.0), o <= 0

    def evaluate(self, s: NDArray[np.float64], piece: NDArray[np.int64]) -> tuple[NDArray, NDArray]:
        """(tips (n, 3), unit axes (n, 3)) in the part frame at s (n,) on the given pieces (extended beyond
        their ends). The blends of the corners within REACH of each piece's move add up as one sparse product
        (over chunks of CHUNK points: the memory stays bounded)."""
        s, piece = np.asarray(s, dtype=np.float64), np.asarray(piece)
        if len(s) > CHUNK:
            parts = [self.evaluate(s[i:i + CHUNK], piece[i:i + CHUNK]) for i in range(0, len(s), CHUNK)]
            return np.concatenate([x[0] for x in parts]), np.concatenate([x[1] for x in parts])
        P, N = self.program.points, self.program.axes
        j = self.segment[piece]
        x = s - self.point_s[j]
        a = self.seg_rate[j] * x                 # w is perpendicular to N: Rodrigues without its last term
        p = P[j] + self.seg_tdir[j] * x[:, None]
        n = N[j] * np.cos(a)[:, None] + self.seg_tan[j] * np.sin(a)[:, None]
        m1 = len(self.point_s)
        off = np.arange(1 - REACH, REACH + 1)
        K = np.clip(j[:, None] + off[None], 0, m1 - 1)         # the ends (points 0 and m) have no blend
        sig = s[:, None] - self.point_s[K]
        h = self.blend_sizes[K]
        act = (np.abs(sig) < h) & (self.corner_run[K] == self.seg_run[j][:, None])
        below = off <= 0                                        # corners behind: the polyline has turned there
        with np.errstate(divide="ignore", invalid="ignore"):    # inactive: at the blend's end on their side
            u = np.where(act, 0.5 * (sig / h + 1.0), below.astype(float))
        sg = np.where(act, sig, np.where(below, h, -h))
        u2 = u * u
        shape = h * u2 * u * (2.0 - u) - below * sg
        wgt = u2 * u * (10.0 - 15.0 * u + 6.0 * u2) - below
        ra = np.append(self.seg_rate, 0.0)[K] * sg              # both great circles pass N_k at s_k
        rb = np.append(0.0, self.seg_rate)[K] * sg
        rows, w = len(s), len(off)
        tip = sparse.csr_matrix((shape.ravel(), K.ravel(), np.arange(0, rows * w + 1, w)), shape=(rows, m1))
        p += tip @ self.corner_dt
        data, idx = np.empty((rows, 3 * w)), np.empty((rows, 3 * w), dtype=K.dtype)
        data[:, :w] = wgt * (np.cos(ra) - np.cos(rb))
        data[:, w:2 * w], data[:, 2 * w:] = wgt * np.sin(ra), -wgt * np.sin(rb)
        idx[:, :w], idx[:, w:2 * w], idx[:, 2 * w:] = K, K + m1, K + 2 * m1
        axis = sparse.csr_matrix((data.ravel(), idx.ravel(), np.arange(0, rows * 3 * w + 1, 3 * w)),
                                 shape=(rows, 3 * m1))
        n += axis @ np.vstack([N, self.seg_tan, np.zeros((1, 3)), self.in_tan])
        return p, n / np.linalg.norm(n, axis=1)[:, None]

    def lone_blends(self) -> NDArray[np.bool_]:
        """Per point: a blend within half of either move (no other blend reaches its corner)."""
        d = np.diff(self.point_s)
        half = 0.5 * np.minimum(np.concatenate([[np.inf], d]), np.concatenate([d, [np.inf]]))
        return (self.blend_sizes > 0) & (self.blend_sizes <= half * (1 + 1e-12))

    def in_blend(self, s: NDArray[np.float64], piece: NDArray[np.int64], lone_only: bool = False
                 ) -> NDArray[np.bool_]:
        """Whether a blend's correction (a lone blend's, with lone_only) acts at each s (on the given pieces)."""
        s = np.asarray(s, dtype=np.float64)
        out = np.zeros(len(s), dtype=bool)
        lone = self.lone_blends() if lone_only else None
        for rows, k, *_ in self._blends(s, self.segment[np.asarray(piece)]):
            out[rows] |= True if lone is None else lone[k]
        return out

    def blend_scale(self) -> NDArray[np.float64]:
        """Per piece: the smallest half-width of the blends that act on it (inf where none does)."""
        j = self.segment
        out = np.full(len(j), np.inf)
        m = len(self.point_s) - 1
        for o in range(1 - REACH, REACH + 1):
            k = np.clip(j + o, 0, m)
            h = self.blend_sizes[k]
            near = (h > 0) & (self.point_s[k] - h < self.s1) & (self.point_s[k] + h > self.s0)
            out = np.where(near, np.minimum(out, h), out)
        return out

    def lines(self, piece: NDArray[np.int64], s: NDArray[np.float64] | None = None) -> NDArray[np.int64]:
        """The program line of each piece: its move's end point; with s, its start point where s lies within the
        first half of the blend at that point (the blend's corner)."""
        k = self.segment[piece] + 1
        if s is not None:
            start = self.segment[piece]
            k = np.where(np.asarray(s) - self.point_s[start] < 0.5 * self.blend_sizes[start], start, k)
        return self.program.lines[np.clip(k, 0, len(self.program) - 1)]

    def deviations(self, s: NDArray[np.float64], piece: NDArray[np.int64], tips=None, axes=None, tube=None):
        """(distance to the polyline, angle to the programmed axis) at s: against the moves next to each piece's
        (the nearest of them; an upper bound of the distance to the whole polyline). tips/axes (part frame):
        those to measure instead of the path's own. With `tube` (m), the angle is the largest against every one of
        those moves the tip is within `tube` of (or nearest to): where two moves are nearly as near, which one
        is nearest changes the angle by a step, and the blends are checked against both."""
        if tips is None:
            tips, axes = self.evaluate(s, piece)
        j = self.segment[np.asarray(piece)]
        return programmed_axis_error(self.program, tips, axes, j[:, None] + np.array([-1, 0, 1])[None],
                                     (self.seg_w, self.seg_angle, self.seg_tan), tube)


def programmed_axis_error(program: Program, tips, axes, segments, circles=None, tube=None) -> tuple[NDArray, NDArray]:
    """(distance to the polyline, angle to the programmed axis there) of tips/axes (n, 3), each against the
    moves listed in segments (n, m) (clipped to the program): the distance to the nearest of them, the angle at
    the nearest point of the move nearest by distance + 1e-3 m/rad x angle (a tie, as at a pure reorientation: the
    nearer axis); with `tube`, the largest angle of the moves within it (MachiningPath.deviations). circles: the
    moves' great circles (w, angle, w x N) when known."""
    P, N = program.points, program.axes
    if circles is None:
        w, ang = great_circle(N[:-1], N[1:])
        circles = (w, ang, np.cross(w, N[:-1]))
    W, ANG, TAN = circles
    seg = np.clip(segments, 0, len(P) - 2)
    a, b = P[seg], P[seg + 1]
    ab = b - a
    den = np.sum(ab * ab, axis=-1)
    u = np.clip(np.sum((tips[:, None] - a) * ab, axis=-1) / np.maximum(den, 1e-300), 0.0, 1.0)
    dist = np.linalg.norm(tips[:, None] - a - u[..., None] * ab, axis=-1)
    phi = u * ANG[seg]
    nprog = N[seg] * np.cos(phi)[..., None] + TAN[seg] * np.sin(phi)[..., None]
    angle = 2.0 * np.arcsin(np.minimum(1.0, 0.5 * np.linalg.norm(axes[:, None] - nprog, axis=-1)))
    zero = den <= ZERO_MOVE**2                       # a pure reorientation: the distance to its arc
    if np.any(zero):
        ok = np.sum(axes[:, None] * (N[seg] + N[seg + 1]), axis=-1)  # on the near side of the arc
        arc = np.abs(np.arcsin(np.clip(np.sum(axes[:, None] * W[seg], axis=-1), -1, 1)))
        angle = np.where(zero & (ok > 0), np.minimum(angle, arc), angle)
    best = np.argmin(dist + 1e-3 * angle, axis=1)      # the axis' move: the nearest (a tie: the nearer axis)
    r = np.arange(len(tips))
    nearest = np.min(dist, axis=1)
    if tube is not None:
        near = dist <= np.maximum(tube, nearest)[:, None]
        return nearest, np.max(np.where(near, angle, 0.0), axis=1)
    return nearest, angle[r, best]


def machining_path(program: Program, tolerance: float = 1e-5, angle_tolerance: float = 1e-3,
                   exact_stop: bool = False) -> MachiningPath:
    """The blended path of a program (module docstring)."""
    P, N = program.points, program.axes
    m = len(P) - 1
    d = P[1:] - P[:-1]
    dist = np.linalg.norm(d, axis=1)
    moving = dist > ZERO_MOVE
    tdir = np.where(moving[:, None], d / np.maximum(dist, 1e-300)[:, None], 0.0)
    w, ang = great_circle(N[:-1], N[1:])
    seg_len = np.where(moving, dist, REORIENT_LENGTH * ang)
    seg_len = np.where(~moving & (seg_len <= ZERO_MOVE), 0.0, seg_len)   # no move at all: a repeated point
    rate = np.where(seg_len > 0, ang / np.maximum(seg_len, 1e-300), 0.0)
    feed = np.where(program.rapid[1:], np.inf, program.feed[1:])
    if not np.any(seg_len > 0):
        raise ProgramError("the program does not move: every point is the same, with the same axis", None,
                           program.source)
    point_s = np.concatenate([[0.0], np.cumsum(seg_len)])
    corner_dt = np.zeros((m + 1, 3))
    corner_dt[1:m] = tdir[1:] - tdir[:-1]
    blended = np.zeros(m + 1, dtype=bool)
    single = np.zeros(m + 1)
    if m >= 2 and not exact_stop:
        k = np.arange(1, m)
        turn = angle_between(tdir[k - 1], tdir[k])
        blended[k] = (moving[k] & moving[k - 1] & (program.rapid[k] == program.rapid[k + 1])
                      & (turn < REVERSAL_ANGLE) & (seg_len[k - 1] > 0) & (seg_len[k] > 0))
        dev = _dev1(tdir[k - 1], tdir[k])
        with np.errstate(divide="ignore"):
            single[k] = np.where(dev > 0, FILL * tolerance / np.maximum(dev, 1e-300), np.inf)
    hw = np.where(blended, single, 0.0)
    for _ in range(8):
        path = _path(program, seg_len, feed, tdir, w, rate, point_s, corner_dt, hw, blended)
        hw = np.minimum(hw, _reach_limits(path, blended))
        small = blended & (hw < MIN_BLEND)
        if np.any(small):                            # stops instead: the runs change, and with them the reaches
            blended &= ~small
            hw[small] = 0.0
            continue
        hw, failed = _shrink(dataclasses.replace(path, blend_sizes=hw), tolerance, angle_tolerance)
        if not len(failed):
            break
        blended[failed] = False                      # blends that cannot be held: stops
        hw[failed] = 0.0
    return _path(program, seg_len, feed, tdir, w, rate, point_s, corner_dt, hw, blended)


def _path(program, seg_len, feed, tdir, w, rate, point_s, corner_dt, hw, blended) -> MachiningPath:
    """The pieces (the moves with a length) and their runs: a new run after every corner that is no blend."""
    seg = np.flatnonzero(seg_len > 0).astype(np.int64)
    new = np.ones(len(seg), dtype=bool)
    new[1:] = ~((seg[1:] == seg[:-1] + 1) & blended[seg[1:]] & (hw[seg[1:]] > 0))
    run = np.cumsum(new) - 1
    s0, s1 = point_s[seg], point_s[seg + 1]
    first = np.flatnonzero(new).astype(np.int64)
    last = np.append(first[1:] - 1, len(seg) - 1).astype(np.int64)
    stops = np.concatenate([[0.0], s0[first[1:]], [s1[-1]]])
    hw = np.where(blended, hw, 0.0)
    seg_run = np.full(len(seg_len), -2, dtype=np.int64)
    seg_run[seg] = run
    corner_run = np.full(len(point_s), -1, dtype=np.int64)
    inner = np.flatnonzero(blended[1:-1] & (hw[1:-1] > 0)) + 1
    corner_run[inner] = seg_run[inner]
    N = program.axes
    tan = np.cross(w, N[:-1])
    in_tan = np.zeros_like(N)
    in_tan[1:] = np.cross(w, N[1:])
    return MachiningPath(program=program, s0=s0, s1=s1, segment=seg, run=run.astype(np.int64), feed=feed[seg],
                         seg_tdir=tdir, seg_w=w, seg_rate=rate, seg_angle=rate * np.diff(point_s), seg_tan=tan,
                         in_tan=in_tan, point_s=point_s, blend_sizes=hw, corner_run=corner_run, seg_run=seg_run,
                         corner_dt=np.where(blended[:, None], corner_dt, 0.0), stops=stops, run_first=first,
                         run_last=last)


def _reach_limits(path: MachiningPath, blended) -> NDArray[np.float64]:
    """Per point: the largest half-width of its blend, REACH moves on either side within its run."""
    out = np.zeros(len(path.point_s))
    k = np.flatnonzero(blended)
    if not len(k):
        return out
    run = path.run[np.searchsorted(path.segment, k)]          # the run of move k (the corner's outgoing move)
    a, b = path.segment[path.run_first[run]], path.segment[path.run_last[run]] + 1
    lo = path.point_s[k] - path.point_s[np.maximum(k - REACH, a)]
    hi = path.point_s[np.minimum(k + REACH, b)] - path.point_s[k]
    out[k] = np.minimum(lo, hi)
    return out


def _check_points(path: MachiningPath, corners: NDArray[np.int64]):
    """(s, piece, corner) of the points at which the deviations of the given blends are checked: CHECK_SAMPLES over
    a lone blend, OVERLAP_SAMPLES over one that overlaps others (they check each other's span as well)."""
    lone = path.lone_blends()[corners]
    out = []
    for sel, x in ((lone, _CHECK), (~lone, _CHECK_OVERLAP)):
        k = corners[sel]
        s = (path.point_s[k][:, None] + path.blend_sizes[k][:, None] * x[None]).ravel()
        out.append((s, np.repeat(k, len(x))))
    s, corner = np.concatenate([out[0][0], out[1][0]]), np.concatenate([out[0][1], out[1][1]])
    run = path.run[np.searchsorted(path.segment, corner)]
    return s, path.piece_at(s, run), corner


def _shrink(path: MachiningPath, tolerance: float, angle_tolerance: float):
    """(half-widths, corners that could not be held) after shrinking the blends where the path leaves the
    tolerances (module docstring)."""
    hw = path.blend_sizes.copy()
    todo = np.flatnonzero(hw > 0)
    for _ in range(SHRINK_ROUNDS):
        if not len(todo):
            return hw, np.zeros(0, dtype=np.int64)
        s, piece, _ = _check_points(path, todo)
        dist, angle = path.deviations(s, piece, tube=tolerance)
        ratio = np.maximum(dist / (FILL * tolerance), angle / (FILL * angle_tolerance))
        bad = np.flatnonzero(ratio > 1.0)
        if not len(bad):
            return hw, np.zeros(0, dtype=np.int64)
        factor = np.ones(len(hw))
        f = np.clip(0.99 / np.sqrt(ratio[bad]), 0.5, 0.99)
        for rows, k, *_ in path._blends(s[bad], path.segment[piece[bad]]):
            np.minimum.at(factor, k, f[rows])
        changed = np.flatnonzero(factor < 1.0)
        hw[changed] *= factor[changed]
        gone = changed[hw[changed] < MIN_BLEND]
        if len(gone):
            return hw, gone
        path = dataclasses.replace(path, blend_sizes=hw)
        near = (changed[:, None] + np.arange(-2 * REACH, 2 * REACH + 1)[None]).ravel()
        todo = np.unique(near[(near >= 0) & (near < len(hw))])
        todo = todo[hw[todo] > 0]
    return hw, _unresolved(path, tolerance, angle_tolerance)


def _unresolved(path: MachiningPath, tolerance: float, angle_tolerance: float) -> NDArray[np.int64]:
    """The blended corners whose check points still leave the tolerances (after SHRINK_ROUNDS)."""
    s, piece, corner = _check_points(path, np.flatnonzero(path.blend_sizes > 0))
    dist, angle = path.deviations(s, piece, tube=tolerance)
    return np.unique(corner[(dist > FILL * tolerance) | (angle > FILL * angle_tolerance)])
