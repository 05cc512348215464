"""The time-optimal jerk-limited timing along a grid: sequential linear programmes in (b, a) = (sd^2, sdd).

The double-S (machining.timing) keeps the drives within their limits by sufficient bounds with a constant path
acceleration and jerk per phase, so along a move, where |d act / ds| changes, most of it runs below every limit.
This timing takes each drive's own constraints. With A, B, C = d act/ds, d2, d3 at a point:
    velocity      |A| sd <= V                       ->  b <= (V / |A|)^2 (and the feed: b <= (F / |tip'|)^2),
    acceleration  |A a + B b| <= Acc                  (linear in b and a),
    jerk          |A sddd + 3 B sd a + C sd^3| = sd |A a' + 3 B a + C b| <= J,   a' = da/ds,
so the jerk row is |A a' + 3 B a + C b| <= J / sqrt(b). Its right side is convex in b: its tangent at the last
solution's b0, J (1.5 - 0.5 b / b0) / sqrt(b0), lies below it, so every programme's solution keeps the true row (a
sequential convex programme with inner approximations: each pass is feasible, and none is slower than the last).
The objective is the time's first-order decrease, the sum of ds b0^-1.5 b (maximised), within b <= TRUST b0.

Between the grid points b(s) is the cubic Hermite of the b's with slopes 2a (a is continuous, quadratic per
interval, a' linear); the jerk rows are taken at JERK_AT of every interval and the acceleration rows at the grid
points and inside (A, B, C interpolated linearly), and b stays above DIP of its ends' mean inside. At a run's ends
(rest) no polynomial in s starts a jerk-limited motion (b ~ s^(4/3)): the first and last intervals are
constant-jerk ramps from and to rest, s = j t^3 / 6, which ties the ramp's far point by b = 1.5 h |a| and bounds
its jerk j = |a|^1.5 / sqrt(6 h) by the smallest path jerk the drives leave there (_ramp_jerk).

The programmes run by run (no row couples two runs), a long run window by window (_solve); each is
scipy.optimize.linprog (HiGHS) behind `_span`. The times: t over an interval is the integral of ds / sqrt(b)
(Gauss-Legendre, GAUSS points), and s(t) at any t by Newton on it (OptimalTiming.state).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import sparse
from scipy.optimize import linprog

#: Sequential programmes per solve (each re-linearised at the last solution).
PASSES = 3
#: b may grow by at most this factor per pass (the tangent of the jerk row stays positive below 3).
TRUST = 2.5
#: Gauss-Legendre points per interval for the time integral.
GAUSS = 8
#: Newton steps for s(t) within an interval.
NEWTON = 12
#: Grid points per window of a long run's programme (_solve).
WINDOW = 120
#: A run of at most this many grid points is one programme.
BLOCK = 3 * WINDOW
#: A window's rows are relaxed by this (relative to their bound): the rounding of the held points' solution.
HOLD_TOLERANCE = 1e-9
#: Inside an interval b stays above this fraction of its ends' mean (the time integral stays finite).
DIP = 0.5
#: The fractions of every interval at which the jerk rows are taken.
JERK_AT = (0.0, 0.5, 1.0)
#: The linear programme solver (scipy.optimize.linprog's HiGHS dual simplex).
METHOD = "highs-ds"
#: Its feasibility tolerances (on the rows scaled to a bound of 1: relative).
OPTIONS = {"primal_feasibility_tolerance": 1e-9, "dual_feasibility_tolerance": 1e-9}
_GX, _GW = np.polynomial.legendre.leggauss(GAUSS)
_GX, _GW = 0.5 * (_GX + 1.0), 0.5 * _GW


def _basis(x):
    """The cubic Hermite's weights of (b0, m0, b1, m1) at the fraction x of an interval, for its value and its first
    and second derivatives in x (each (4, ...); m = the slopes in x, 2 a h)."""
    x2, x3 = x * x, x * x * x
    return (np.array([2 * x3 - 3 * x2 + 1, x3 - 2 * x2 + x, -2 * x3 + 3 * x2, x3 - x2]),
            np.array([6 * x2 - 6 * x, 3 * x2 - 4 * x + 1, -6 * x2 + 6 * x, 3 * x2 - 2 * x]),
            np.array([12 * x - 6, 6 * x - 4, -12 * x + 6, 6 * x - 2]))


@dataclass(frozen=True)
class OptimalTiming:
    """s(t) over the grid's intervals: b, a at the grid points; ramps at the run ends."""

    s: NDArray[np.float64]
    b: NDArray[np.float64]
    a: NDArray[np.float64]
    kind: NDArray[np.int64]          # per interval: 0 Hermite, 1 ramp from rest, 2 ramp to rest, -1 none (a stop)
    t0: NDArray[np.float64]          # the start time of each interval
    dur: NDArray[np.float64]

    @property
    def duration(self) -> float:
        return float(self.t0[-1] + self.dur[-1])

    def _hermite(self, k, x):
        """b, db/ds, d2b/ds2 on interval k at fraction x."""
        h = self.s[k + 1] - self.s[k]
        ends = (self.b[k], 2 * self.a[k] * h, self.b[k + 1], 2 * self.a[k + 1] * h)
        b, d1, d2 = (sum(w[i] * e for i, e in enumerate(ends)) for w in _basis(x))
        return b, d1 / h, d2 / h**2

    def _elapsed(self, k, x):
        """The time from interval k's start to its fraction x (Hermite intervals)."""
        h = self.s[k + 1] - self.s[k]
        u = x[:, None] * _GX[None]
        b, _, _ = self._hermite(k[:, None], u)
        return x * h * np.sum(_GW[None] / np.sqrt(np.maximum(b, 1e-300)), axis=1)

    def state(self, t: NDArray[np.float64]):
        """(s, sd, sdd, sddd, interval) at times t."""
        t = np.asarray(t, dtype=np.float64)
        k = np.clip(np.searchsorted(self.t0, t, side="right") - 1, 0, len(self.t0) - 1)
        x = np.clip(t - self.t0[k], 0.0, self.dur[k])
        s, v, a, j = (np.zeros(len(t)) for _ in range(4))
        kind = self.kind[k]
        up, down, mid, stop = kind == 1, kind == 2, kind == 0, kind == -1
        s[stop] = self.s[k[stop]]
        for m, sign in ((up, 1.0), (down, -1.0)):
            kk = k[m]
            edge = kk + 1 if sign > 0 else kk
            jj = np.abs(self.a[edge]) / np.maximum(self.dur[kk], 1e-300)
            y = x[m] if sign > 0 else self.dur[kk] - x[m]
            s[m] = (self.s[kk] + jj * y**3 / 6) if sign > 0 else (self.s[kk + 1] - jj * y**3 / 6)
            v[m], a[m], j[m] = jj * y**2 / 2, sign * jj * y, jj
        if np.any(mid):
            km, target = k[mid], x[mid]
            f = np.clip(target / np.maximum(self.dur[km], 1e-300), 0.0, 1.0)
            h = self.s[km + 1] - self.s[km]
            for _ in range(NEWTON):
                b, _, _ = self._hermite(km, f)
                f = np.clip(f - (self._elapsed(km, f) - target) * np.sqrt(np.maximum(b, 1e-300)) / h, 0.0, 1.0)
            b, d1, d2 = self._hermite(km, f)
            vm = np.sqrt(np.maximum(b, 0.0))
            s[mid], v[mid], a[mid], j[mid] = self.s[km] + f * h, vm, 0.5 * d1, 0.5 * vm * d2
        return s, v, a, j, k


def _kinds(run: NDArray[np.int64], held=None) -> tuple:
    """(kind of each interval: 0 Hermite, 1 ramp from rest, 2 ramp to rest, -1 between runs; the run ends at rest
    (bool)). A `held` run end (bool (n,)) is not at rest: it keeps a given state, and its interval is a Hermite's."""
    held = np.zeros(len(run), dtype=bool) if held is None else held
    same = run[1:] == run[:-1]
    first = np.concatenate([[True], ~same]) & ~held
    last = np.concatenate([~same, [True]]) & ~held
    kind = np.zeros(len(run) - 1, dtype=np.int64)
    kind[~same] = -1
    kind[first[:-1] & same] = 1
    kind[last[1:] & same] = 2
    return kind, first | last


def _timing(s, run, b, a, held=None) -> OptimalTiming:
    n = len(s)
    kind, _ = _kinds(run, held)
    h = np.diff(s)
    dur = np.zeros(n - 1)
    up, down, mid = kind == 1, kind == 2, kind == 0
    dur[up] = np.sqrt(6 * h[up] / np.maximum(np.abs(a[1:][up]), 1e-300))
    dur[down] = np.sqrt(6 * h[down] / np.maximum(np.abs(a[:-1][down]), 1e-300))
    tm = OptimalTiming(s, b, a, kind, np.zeros(n - 1), dur)
    km = np.flatnonzero(mid)
    dur[km] = tm._elapsed(km, np.ones(len(km)))
    t0 = np.concatenate([[0.0], np.cumsum(dur)[:-1]])
    return OptimalTiming(s, b, a, kind, t0, dur)


def _rows(n, A, B, C, acc, jerk, b0, a0, h, kind):
    """The inequality rows G x <= g for x = (b, a) (module docstring)."""
    rows, cols, vals, rhs = [], [], [], []
    r = 0

    def add(cs, vs, g):
        nonlocal r
        m = len(g)
        for c, v in zip(cs, vs):
            rows.append(r + np.arange(m))
            cols.append(c)
            vals.append(v)
        rhs.append(g)
        r += m

    idx = np.arange(n)
    for i in range(5):
        for sign in (1.0, -1.0):                                     # acceleration
            add([n + idx, idx], [sign * A[:, i], sign * B[:, i]], acc[:, i])
    k = np.flatnonzero(kind == 0)
    hk = h[k]
    for x in JERK_AT:
        # at fraction x of interval k: b, a, a' of the Hermite (b0, b1, a0, a1) (module docstring), and its
        # A, B, C interpolated linearly (the grid points' own at the ends)
        wv, w1, w2 = _basis(x)                     # with m = 2 a h: b, a = b' / 2, a' = b'' / 2 on (b0, b1, a0, a1)
        cb = [wv[0] + 0 * hk, wv[2] + 0 * hk, 2 * wv[1] * hk, 2 * wv[3] * hk]
        ca = [w1[0] / (2 * hk), w1[2] / (2 * hk), w1[1] + 0 * hk, w1[3] + 0 * hk]
        cp = [w2[0] / (2 * hk**2), w2[2] / (2 * hk**2), w2[1] / hk, w2[3] / hk]
        bx = sum(c * v for c, v in zip(cb, (b0[k], b0[k + 1], a0[k], a0[k + 1])))
        if 0.0 < x < 1.0:                          # b stays above DIP of its ends' mean inside an interval
            add([k, k + 1, n + k, n + k + 1], [0.5 * DIP - cb[0], 0.5 * DIP - cb[1], -cb[2], -cb[3]], 0.0 * hk)
        beta = 1.0 / np.sqrt(np.maximum(bx, 1e-300))
        for i in range(5):
            Ai, Bi, Ci = ((1 - x) * M[k, i] + x * M[k + 1, i] for M in (A, B, C))
            if 0.0 < x < 1.0:                      # the acceleration inside the interval
                Ai_acc = np.minimum(acc[k, i], acc[k + 1, i])
                for sign in (1.0, -1.0):
                    add([k, k + 1, n + k, n + k + 1], [sign * (Ai * a + Bi * b) for a, b in zip(ca, cb)], Ai_acc)
            Ji = np.minimum(jerk[k, i], jerk[k + 1, i])
            tangent = 0.5 * Ji * beta**3
            for sign in (1.0, -1.0):
                coef = [sign * (Ai * p + 3 * Bi * a + Ci * b) + tangent * b for p, a, b in zip(cp, ca, cb)]
                add([k, k + 1, n + k, n + k + 1], coef, 1.5 * Ji * beta)
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    vals, g = np.concatenate(vals), np.concatenate(rhs)
    big = np.zeros(r)                                  # each row over its bound (the solver's tolerances are
    np.maximum.at(big, rows, np.abs(vals))             # absolute), a row bounded by 0 over its largest coefficient
    scale = 1.0 / np.where(g > 0, g, np.where(big > 0, big, 1.0))
    G = sparse.csr_matrix((vals * scale[rows], (rows, cols)), shape=(r, 2 * n))
    return G, g * scale


def _ramp_jerk(A, B, C, jerk, b0, a0, rest, far):
    """The path jerk a ramp from (or to) rest may take: each drive's limit less the last pass's curvature terms at
    the ramp's far point, 3 B sd sdd + C sd^3 (with their sign: the ramp's path jerk is positive both from and to
    rest), over |A| there, and the limit over |A| at rest."""
    v, a = np.sqrt(np.maximum(b0[far], 0.0)), a0[far]
    mixed = 3 * B[far] * (v * a)[:, None] + C[far] * (v**3)[:, None]     # the ramp's jerk j > 0 at both ends:
    room = np.maximum(jerk[far] - np.sign(A[far]) * mixed, 0.25 * jerk[far])   # A j + mixed <= J there,
    at_rest = jerk[rest] / np.maximum(np.abs(A[rest]), 1e-300)                    # A j <= J at rest
    return np.min(np.minimum(at_rest, room / np.maximum(np.abs(A[far]), 1e-300)), axis=1)


def _span(G, Gc, g, E, Ec, lo, hi, w, x, i0, i1) -> bool:
    """Solve the programme min w.x (G x <= g, E x = 0, lo <= x <= hi) for the grid points i0..i1-1, the others
    held at x (their rows relaxed by HOLD_TOLERANCE: the rounding of the solution they come from); x is updated
    in place. False when it has no solution."""
    n = len(x) // 2
    knots = np.arange(i0, i1)
    cols = np.concatenate([knots, n + knots])
    rows = np.unique(Gc[:, cols].indices)
    erows = np.unique(Ec[:, cols].indices)
    rest = x.copy()
    rest[cols] = 0.0
    gw = g[rows] - G[rows] @ rest
    kw = dict(A_ub=G[rows][:, cols], b_ub=gw + HOLD_TOLERANCE * (1.0 + np.abs(gw)))
    if len(erows):
        kw.update(A_eq=E[erows][:, cols], b_eq=-(E[erows] @ rest))
    res = linprog(w[cols] / max(np.max(np.abs(w[cols])), 1e-300), bounds=np.column_stack([lo[cols], hi[cols]]),
                  method=METHOD, options=OPTIONS, **kw)
    if res.status != 0:
        return False
    x[cols] = res.x
    return True


def _solve(G, g, E, lo, hi, w, x, run, offset):
    """The programme run by run (no row couples two runs): a run of at most BLOCK grid points at once; a longer
    one window by window (Gauss-Seidel: WINDOW points at a time, the points just outside held at x, consecutive
    windows overlapping by half, the first shifted by `offset`), and at once where a window has no solution (x
    breaks a row at its held ends: the start, or a limit's fraction lowered there). None when a run has none."""
    x = x.copy()
    Gc, Ec = G.tocsc(), E.tocsc()
    first = np.flatnonzero(np.concatenate([[True], run[1:] != run[:-1]]))
    for f, e in zip(first, np.append(first[1:], len(run))):
        if e - f > BLOCK:
            trial = x.copy()
            starts = np.arange(f - offset, e, WINDOW // 2)
            if all(_span(G, Gc, g, E, Ec, lo, hi, w, trial, max(i0, f), min(i0 + WINDOW, e))
                   for i0 in starts if min(i0 + WINDOW, e) - max(i0, f) >= 2):
                x = trial
                continue
        if not _span(G, Gc, g, E, Ec, lo, hi, w, x, f, e):
            return None
    return x


def optimal_timing(s, run, A, B, C, cap, acc, jerk, b_start, a_start=None, held=None):
    """OptimalTiming of the grid s (ascending per run, the run's index `run`), or None where a programme fails.
    A, B, C (n, 5); cap (n,) the speed cap (velocity and feed); acc, jerk (n, 5) the limits at their fractions;
    b_start (n,) a feasible profile's sd^2 (zero at the run ends at rest), a_start its sdd; `held` (bool (n,)) the
    run ends that keep b_start and a_start instead of resting (where a run is joined to another timing)."""
    n = len(s)
    h = np.diff(s)
    held = np.zeros(n, dtype=bool) if held is None else np.asarray(held, dtype=bool)
    kind, ends = _kinds(run, held)
    if np.any((kind[1:] == 2) & (kind[:-1] == 1)) or np.any(b_start[~ends] <= 0.0):
        return None                                                  # a run of two intervals: no room to move
    b0 = np.where(ends, 0.0, b_start)
    a_prev = np.zeros(n) if a_start is None else a_start
    a_prev0 = a_prev.copy()
    for p in range(PASSES):
        bb = np.where(ends, 1.0, b0)
        G, g = _rows(n, A, B, C, acc, jerk, bb, a_prev, h, kind)
        # the ramps: b = 1.5 h |a| at their far point, |a| <= (6 h J0^2)^(1/3)
        up, down = np.flatnonzero(kind == 1), np.flatnonzero(kind == 2)
        eq_rows = np.concatenate([np.arange(len(up)), len(up) + np.arange(len(down))] * 2)
        eq_cols = np.concatenate([up + 1, down, n + up + 1, n + down])
        eq_vals = np.concatenate([np.ones(len(up) + len(down)), -1.5 * h[up], 1.5 * h[down]])
        E = sparse.csr_matrix((eq_vals, (eq_rows, eq_cols)), shape=(len(up) + len(down), 2 * n))
        lo, hi = np.zeros(2 * n), np.zeros(2 * n)
        hi[:n] = np.where(ends, 0.0, np.minimum(cap**2, TRUST * bb))
        lo[n:], hi[n:] = -np.inf, np.inf
        lo[n:][ends], hi[n:][ends] = 0.0, 0.0
        lo[:n][held], hi[:n][held] = b_start[held], b_start[held]
        lo[n:][held], hi[n:][held] = a_prev0[held], a_prev0[held]
        j0u = _ramp_jerk(A, B, C, jerk, b0, a_prev, up, up + 1)
        j0d = _ramp_jerk(A, B, C, jerk, b0, a_prev, down + 1, down)
        lo[n + up + 1], hi[n + up + 1] = 0.0, np.cbrt(6 * h[up] * j0u**2)
        lo[n + down], hi[n + down] = -np.cbrt(6 * h[down] * j0d**2), 0.0
        w = np.zeros(2 * n)
        ds = np.concatenate([[0.0], h]) + np.concatenate([h, [0.0]])
        w[:n] = np.where(ends | held, 0.0, -ds * bb**-1.5)
        x = np.concatenate([b0, a_prev])
        x = _solve(G, g, E, lo, hi, w, x, run, offset=(WINDOW // 2) * (p % 2))
        if x is None:
            return None
        b, a = x[:n].copy(), x[n:].copy()
        b[ends] = 0.0
        if np.any(b[~ends] <= 0.0):
            return None
        b0, a_prev = b, a
    return _timing(s, run, b, a, held)


__all__ = ["OptimalTiming", "optimal_timing"]
