"""The machining path of a Program: the tip straight between consecutive points and the axis on the great circle
between their vectors, in proportion to the same parameter, with the corners blended within a tolerance.

The path parameter s is the tip's arc length on straight pieces (a pure reorientation, a move of the axis alone, has
s = REORIENT_LENGTH x its angle). A corner between two feed (or two rapid) moves is blended by a quintic Bezier
b0..b5 with b0, b1, b2 equally spaced on the incoming segment and b3, b4, b5 on the outgoing one, at distances L,
3L/5, L/5 from the corner: its curvature and its parametric acceleration vanish at both ends, so with s = 2L u the
tip is C2 in s (and, on a straight corner, moves uniformly). Its largest distance from the polyline is L dev1(angle)
(dev1: that of L = 1), so L = tolerance / dev1, never more than half of either segment. Over the blend the axis goes
from the incoming great circle to the outgoing one with the quintic smoothstep weight (C2 as well); L shrinks until
the axis stays within the angle tolerance of the programmed axis. No blend (a stop, speed 0) with `exact_stop`,
between a rapid and a feed move, at a pure reorientation and at a reversal (a turn above REVERSAL_ANGLE). The runs
between stops are C2 in s; each piece extends naturally beyond its ends (straights as lines and great circles),
which the finite-difference derivatives use at a run's ends.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .program import Program

#: The parameter length (m) per radian of a pure reorientation (a move of the axis with the tip still).
REORIENT_LENGTH = 0.1
#: A tip move shorter than this (m) is no move: the segment is a pure reorientation.
ZERO_MOVE = 1e-9
#: A turn of the tip's direction above this (rad) is a reversal: a stop, never a blend.
REVERSAL_ANGLE = math.radians(175.0)
#: Points over u in [0, 1] at which a blend's deviations are measured.
BLEND_SAMPLES = 65
STRAIGHT, BLEND = 0, 1
_U = np.linspace(0.0, 1.0, BLEND_SAMPLES)
_BERN = np.array([math.comb(5, i) * _U**i * (1 - _U) ** (5 - i) for i in range(6)]).T      # (U, 6)
_OFFS = np.array([-1.0, -0.6, -0.2, 0.2, 0.6, 1.0])        # control points: corner + L * off * dir


def rotate(v: NDArray[np.float64], w: NDArray[np.float64], angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rodrigues: v (..., 3) turned about the unit axes w (..., 3) by angle (...)."""
    c, s = np.cos(angle)[..., None], np.sin(angle)[..., None]
    return v * c + np.cross(w, v) * s + w * np.sum(w * v, axis=-1, keepdims=True) * (1 - c)


def great_circle(a: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(unit rotation axes (n, 3), angles (n,)) turning unit a into unit b on their great circle (any axis
    perpendicular to a when they are opposite, none needed when equal)."""
    cr = np.cross(a, b)
    sn, cs = np.linalg.norm(cr, axis=1), np.sum(a * b, axis=1)
    angle = np.arctan2(sn, cs)
    w = np.zeros_like(a)
    ok = sn > 1e-15
    w[ok] = cr[ok] / sn[ok, None]
    fallback = np.cross(a[~ok], np.array([1.0, 0.0, 0.0]))
    small = np.linalg.norm(fallback, axis=1) < 1e-6
    fallback[small] = np.cross(a[~ok][small], np.array([0.0, 1.0, 0.0]))
    w[~ok] = fallback / np.linalg.norm(fallback, axis=1)[:, None]
    return w, angle


def _angle(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def _smoothstep(u):
    return u**3 * (10 - 15 * u + 6 * u**2)


def _dev1(t1: NDArray[np.float64], t2: NDArray[np.float64]) -> NDArray[np.float64]:
    """The largest distance from the polyline of the blend of size L = 1 at corners with unit directions t1, t2."""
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
    """The pieces of the path, in order along s: kind (STRAIGHT/BLEND), s0, s1, the segment (the move k: from
    point k to point k+1) or corner (the point k) they belong to, the run (between stops) and, for straights, the
    line p0 + tdir (s - s0) and the axis n0 turned about w by rate (s - s0); for blends, the 6 control points, the
    incoming and outgoing straights. stops: the s of every stop (with 0 and the end)."""

    program: Program
    kind: NDArray[np.int64]
    s0: NDArray[np.float64]
    s1: NDArray[np.float64]
    segment: NDArray[np.int64]
    run: NDArray[np.int64]
    p0: NDArray[np.float64]
    tdir: NDArray[np.float64]
    n0: NDArray[np.float64]
    w: NDArray[np.float64]
    rate: NDArray[np.float64]
    ctrl: NDArray[np.float64]               # (pieces, 6, 3), zero for straights
    incoming: NDArray[np.int64]             # blends: the straight before and after (-1 for straights)
    outgoing: NDArray[np.int64]
    feed: NDArray[np.float64]               # the feed cap of the piece (m/s of the tip; inf for rapids)
    stops: NDArray[np.float64]
    blend_sizes: NDArray[np.float64]        # L per point (0 at the ends and at stops)
    run_first: NDArray[np.int64]            # per run: first and last piece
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

    def _straight(self, i, s):
        ds = s - self.s0[i]
        return self.p0[i] + self.tdir[i] * ds[:, None], rotate(self.n0[i], self.w[i], self.rate[i] * ds)

    def evaluate(self, s: NDArray[np.float64], piece: NDArray[np.int64]) -> tuple[NDArray, NDArray]:
        """(tips (n, 3), unit axes (n, 3)) in the part frame at s (n,) on the given pieces (extended beyond
        their ends)."""
        s, piece = np.asarray(s, dtype=np.float64), np.asarray(piece)
        p, n = self._straight(piece, s)
        bl = self.kind[piece] == BLEND
        if np.any(bl):
            i = piece[bl]
            span = self.s1[i] - self.s0[i]
            u = (s[bl] - self.s0[i]) / span
            bern = np.array([math.comb(5, k) * u**k * (1 - u) ** (5 - k) for k in range(6)]).T
            p[bl] = np.einsum("nk,nkd->nd", bern, self.ctrl[i])
            _, n_in = self._straight(self.incoming[i], s[bl])
            _, n_out = self._straight(self.outgoing[i], self.s0[self.outgoing[i]] - (self.s1[i] - s[bl]))
            wgt = _smoothstep(np.clip(u, 0.0, 1.0))[:, None]
            m = (1 - wgt) * n_in + wgt * n_out
            n[bl] = m / np.linalg.norm(m, axis=1)[:, None]
        return p, n

    def lines(self, piece: NDArray[np.int64]) -> NDArray[np.int64]:
        """The program line of each piece: a straight's move's end point, a blend's corner point."""
        k = self.segment[piece] + (self.kind[piece] == STRAIGHT)
        return self.program.lines[np.clip(k, 0, len(self.program) - 1)]


def programmed_axis_error(program: Program, tips, axes, segments) -> tuple[NDArray, NDArray]:
    """(distance to the polyline, angle to the programmed axis there) of tips/axes (n, 3), each against the
    moves listed in segments (n, m) (clipped to the program): the nearest of them."""
    P, N = program.points, program.axes
    seg = np.clip(segments, 0, len(P) - 2)
    a, b = P[seg], P[seg + 1]
    ab = b - a
    den = np.sum(ab * ab, axis=-1)
    u = np.clip(np.sum((tips[:, None] - a) * ab, axis=-1) / np.maximum(den, 1e-300), 0.0, 1.0)
    dist = np.linalg.norm(tips[:, None] - a - u[..., None] * ab, axis=-1)
    w, ang = great_circle(N[seg].reshape(-1, 3), N[seg + 1].reshape(-1, 3))
    nprog = rotate(N[seg].reshape(-1, 3), w, (u.ravel() * ang)).reshape(seg.shape + (3,))
    angle = _angle(axes[:, None], nprog)
    zero = den <= ZERO_MOVE**2                       # a pure reorientation: the distance to its arc
    if np.any(zero):
        ok = np.sum(axes[:, None] * (N[seg] + N[seg + 1]), axis=-1)  # on the near side of the arc
        arc = np.abs(np.arcsin(np.clip(np.sum(axes[:, None] * w.reshape(seg.shape + (3,)), axis=-1), -1, 1)))
        angle = np.where(zero & (ok > 0), np.minimum(angle, arc), angle)
    best = np.argmin(dist + 1e-3 * angle, axis=1)
    r = np.arange(len(tips))
    return dist[r, best], angle[r, best]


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
    still = ~moving & (seg_len <= ZERO_MOVE)               # no move at all: a repeated point, skipped
    seg_len = np.where(still, 0.0, seg_len)
    rate = np.where(seg_len > 0, ang / np.maximum(seg_len, 1e-300), 0.0)
    feed = np.where(program.rapid[1:], np.inf, program.feed[1:])
    # corners 1..m-1 between move k-1 and k: blend or stop
    L = np.zeros(m + 1)
    if m >= 2 and not exact_stop:
        k = np.arange(1, m)
        turn = _angle(tdir[k - 1], tdir[k])
        ok = (moving[k] & moving[k - 1] & (program.rapid[k] == program.rapid[k + 1]) & (turn < REVERSAL_ANGLE)
              & (seg_len[k - 1] > 0) & (seg_len[k] > 0))
        kk = k[ok]
        dev = _dev1(tdir[kk - 1], tdir[kk])
        with np.errstate(divide="ignore"):
            size = np.minimum(np.where(dev > 0, tolerance / np.maximum(dev, 1e-300), np.inf),
                              0.5 * np.minimum(dist[kk - 1], dist[kk]))
        L[kk] = size
    pieces = _build(P, N, tdir, w, rate, seg_len, feed, L, moving)
    path = _path(program, pieces, L)
    if m >= 2 and not exact_stop:
        for _ in range(40):                        # shrink blends whose axis leaves the angle tolerance
            bad = _axis_violations(path, angle_tolerance)
            if not len(bad):
                break
            L[bad] *= 0.7
            L[L < 1e-12] = 0.0
            path = _path(program, _build(P, N, tdir, w, rate, seg_len, feed, L, moving), L)
    return path


def _build(P, N, tdir, w, rate, seg_len, feed, L, moving):
    """The piece rows: for each move a straight between its blends, for each blended corner a blend."""
    rows = []
    s = 0.0
    m = len(seg_len)
    for k in range(m):
        if seg_len[k] <= 0.0:
            continue
        a, b = L[k], L[k + 1]
        if a > 0.0:                                # the blend at corner k, from the previous straight
            span = 2.0 * a
            rows.append((BLEND, s, s + span, k, None, None, None, None, 0.0, a, feed[k]))
            s += span
        start_u = a                                 # the tip distance along move k where its straight starts
        length = seg_len[k] - a - b
        length = 0.0 if length < 1e-12 * max(1.0, seg_len[k]) else length     # blends that meet
        p0 = P[k] + tdir[k] * start_u
        n0 = rotate(N[k][None], w[k][None], np.array([rate[k] * start_u]))[0]
        rows.append((STRAIGHT, s, s + max(length, 0.0), k, p0, tdir[k] if moving[k] else np.zeros(3), n0, w[k],
                     rate[k], 0.0, feed[k]))
        s += max(length, 0.0)
    return rows


def _path(program, rows, L) -> MachiningPath:
    n = len(rows)
    kind = np.array([r[0] for r in rows], dtype=np.int64)
    s0, s1 = np.array([r[1] for r in rows]), np.array([r[2] for r in rows])
    seg = np.array([r[3] for r in rows], dtype=np.int64)
    p0, tdir, n0, w = (np.zeros((n, 3)) for _ in range(4))
    rate, ctrl = np.zeros(n), np.zeros((n, 6, 3))
    inc, out = -np.ones(n, dtype=np.int64), -np.ones(n, dtype=np.int64)
    feed = np.array([r[10] for r in rows])
    for i, r in enumerate(rows):
        if r[0] == STRAIGHT:
            p0[i], tdir[i], n0[i], w[i], rate[i] = r[4], r[5], r[6], r[7], r[8]
    for i in np.flatnonzero(kind == BLEND):
        inc[i], out[i] = i - 1, i + 1
        size, corner = rows[i][9], program.points[seg[i]]
        t1, t2 = tdir[i - 1], tdir[i + 1]
        ctrl[i] = corner + size * _OFFS[:, None] * np.where((_OFFS < 0)[:, None], t1, t2)
        feed[i] = min(feed[i - 1], feed[i + 1])
        # the straights' own pieces extend into the blend: rebase them on the blend's ends
    for i in np.flatnonzero(kind == BLEND):
        p0[i], n0[i], w[i], rate[i] = p0[i - 1], n0[i - 1], w[i - 1], rate[i - 1]
        tdir[i] = tdir[i - 1]
    # runs: a new run after every stop (a corner with no blend)
    run = np.zeros(n, dtype=np.int64)
    stops = [0.0]
    for i in range(1, n):
        new = kind[i] == STRAIGHT and kind[i - 1] == STRAIGHT
        run[i] = run[i - 1] + (1 if new else 0)
        if new:
            stops.append(s0[i])
    stops.append(float(s1[-1]))
    runs = run[-1] + 1
    first = np.array([np.flatnonzero(run == r)[0] for r in range(runs)], dtype=np.int64)
    last = np.array([np.flatnonzero(run == r)[-1] for r in range(runs)], dtype=np.int64)
    # a blend's straight functions are those of its neighbours: store their indices, the s0 of the blend piece
    # rows above copies the incoming straight's line so that _straight(i) extends it (s0 of the incoming)
    path = MachiningPath(program=program, kind=kind, s0=s0, s1=s1, segment=seg, run=run, p0=p0, tdir=tdir, n0=n0,
                         w=w, rate=rate, ctrl=ctrl, incoming=inc, outgoing=out, feed=feed, stops=np.array(stops),
                         blend_sizes=L.copy(), run_first=first, run_last=last)
    return path


def _axis_violations(path: MachiningPath, angle_tolerance: float) -> NDArray[np.int64]:
    """The corners (point indices) whose blend's axis leaves the angle tolerance of the programmed axis."""
    bl = np.flatnonzero(path.kind == BLEND)
    if not len(bl):
        return np.zeros(0, dtype=np.int64)
    u = _U[1:-1]
    s = (path.s0[bl][:, None] + u[None] * (path.s1[bl] - path.s0[bl])[:, None]).ravel()
    piece = np.repeat(bl, len(u))
    p, n = path.evaluate(s, piece)
    k = path.segment[piece]
    _, angle = programmed_axis_error(path.program, p, n, np.column_stack([k - 1, k]))
    worst = np.max(angle.reshape(len(bl), len(u)), axis=1)
    return path.segment[bl][worst > angle_tolerance]
