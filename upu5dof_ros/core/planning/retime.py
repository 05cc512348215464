"""The profile that reaches the limits between grid points: the path acceleration linear in s on each interval
(docs/planning.md "How the profile reaches the limits"), seeded by toppra's grid and rows.

toppra's scheme holds u = s_ddot constant on each interval, so a constraint row a(s) u + b(s) x(s) + c(s)
(x = s_dot^2) is at its bound at one end of an interval only and drifts off by its change along the interval: first
order in the grid step, a few per cent at 200 intervals per segment where the path is curved. Here u runs linearly
from u0 at s_i to u1 at s_{i+1}, so x is quadratic in s and x_{i+1} = x_i + ds (u0 + u1) (the trapezoid rule,
exact); the rows hold at s_i with (u0, x_i) and at s_{i+1} with (u1, x_{i+1}), both ends can be at a bound, and in
between a row differs from the line through its end values by second-order terms. Writing each row as
R - Q x <= u <= P - Q x, every step is explicit (the scalar loops of _passes, on the rows that can come near a bound):

* backward, from rest at the end: K_i, the largest x_i from which the least u at both ends lands on K_{i+1};
* forward, from rest at the start: u0 the largest u at x_i, x_{i+1} the largest state that the largest u1 there
  closes, clipped to K_{i+1}; a clipped step takes the pair (u0, u1) nearest to a constant u.

Those steps need every row's u-bound to move slowly with x (ds |b / a| < REGULAR at both ends); where one does not
(a drive passing through zero speed, its row's a near 0) the interval keeps toppra's constant u, whose steps are
explicit too (the end rows as lines in x_i). Every result is checked: every row at both ends of every interval, and
the interior at the quarter points (coefficients interpolated linearly; the velocity drive by drive). Where the
interior overshoots (the product of a(s) and u(s), second order: up to about 1e-3 where an effort row's a changes
fast), the next round brings that interval's bounds in by the overshoot; where the velocity overshoots inside, where
a step's rounding leaves a bound, or where bringing in would exceed MAX_SHRINK, the interval takes a constant u. A
round recomputes only the steps whose inputs changed. None when no round passes every check: the caller keeps
toppra's profile.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import NDArray

#: Rows with |a| below this (unit bounds) are given this |a|: u moves them by less than 1e-12 |u|.
A_FLOOR = 1e-12
#: Relative slack of the check at the grid points (the passes' rounding).
NODE_TOL = 1e-9
#: Relative slack of the check inside an interval (linearly interpolated coefficients: second order in ds).
INTERIOR_TOL = 1e-4
#: The ends of an interval whose interior overshoots are brought in by this times the overshoot, at most MAX_SHRINK.
SHRINK_MARGIN = 1.25
MAX_SHRINK = 0.01
#: Where the interior is checked, as fractions of the interval.
QUARTERS = np.array([0.25, 0.5, 0.75])
#: Rounds of passes: each brings in the rows where the interior overshoots, or turns the interval to a constant u.
ROUNDS = 4
#: The linear scheme's steps are explicit where every row's u-bound moves slowly with x: ds |b / a| below this.
REGULAR = 0.5


@dataclass(frozen=True)
class LinearProfile:
    """x = s_dot^2 at the grid points (n,), s_ddot at the start and end of each interval (n-1,), and which
    intervals kept a constant s_ddot (n-1,)."""

    x: NDArray[np.float64]
    u0: NDArray[np.float64]
    u1: NDArray[np.float64]
    constant: NDArray[np.bool_]


def _floor(a: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.where(np.abs(a) < A_FLOOR, np.where(a < 0.0, -A_FLOOR, A_FLOOR), a)


def _lines(a, b, c, lim):
    """(P, R, Q): the rows -lim <= a u + b x + c <= lim (a floored) as R - Q x <= u <= P - Q x."""
    sign = np.sign(a) * lim
    return (sign - c) / a, (-sign - c) / a, b / a


def _feasible_x(P, Q, R) -> NDArray[np.float64]:
    """The largest x of each row (k,) of lines for which some u meets every line: x (Q_k - Q_j) <= P_k - R_j
    for every pair with Q_k > Q_j (idle lines: P = inf, R = -inf)."""
    D = Q[:, None, :] - Q[:, :, None]                 # [i, j, k] = Q_k - Q_j
    with np.errstate(invalid="ignore"):
        bound = np.where(D > 0.0, (P[:, None, :] - R[:, :, None]) / np.where(D > 0.0, D, 1.0), np.inf)
    return np.min(bound.reshape(len(P), -1), axis=1, initial=np.inf)


def _envelope(P: NDArray[np.float64], Q: NDArray[np.float64], X: NDArray[np.float64]) -> NDArray[np.bool_]:
    """Which of the lines P - Q x (n, m) make up their lower envelope somewhere on x in [0, X] (n,): a line that
    another is below at both ends (or equal to, and earlier) is left out."""
    end = P - Q * X[:, None]
    lo_p, lo_e = P[:, :, None] >= P[:, None, :], end[:, :, None] >= end[:, None, :]      # [i, j, k]: k below j
    strict = (P[:, :, None] > P[:, None, :]) | (end[:, :, None] > end[:, None, :])
    m = P.shape[1]
    earlier = np.arange(m)[None, :] < np.arange(m)[:, None]                              # [j, k]: k before j
    covered = lo_p & lo_e & (strict | earlier[None]) & ~np.eye(m, dtype=bool)[None]
    return np.isfinite(P) & ~covered.any(axis=2)


def _lists(keep: NDArray[np.bool_], A: NDArray[np.float64], B: NDArray[np.float64]) -> list[list[tuple]]:
    """Per grid point, the kept (A, B) pairs as plain-float tuples (for the scalar passes)."""
    ends = np.cumsum(keep.sum(axis=1)).tolist()
    pairs = list(zip(A[keep].tolist(), B[keep].tolist()))
    return [pairs[i:j] for i, j in zip([0] + ends[:-1], ends)]


class _Rows:
    """The constraint rows as lines R - Q x <= u <= P - Q x per grid point, with the bounds brought in by
    `shrink` (n,), their plain-float lists for the scalar passes (the rows that can come near a bound only), and
    the constant scheme's lines per interval, built for the intervals that need them."""

    def __init__(self, s, x_cap, a, b, c) -> None:
        self.ds, self.x_cap = np.diff(s), x_cap
        self.a, self.b, self.c = _floor(a), b, c
        self.shrink = np.zeros(len(s))
        P, R, Q = _lines(self.a, b, c, 1.0)
        X = x_cap[:, None]
        u_abs = np.min((1.0 + np.abs(b) * X + np.abs(c)) / np.abs(self.a), axis=1, keepdims=True)
        self.live = np.abs(self.a) * u_abs + np.abs(b) * X + np.abs(c) >= 1.0 - 2.0 * MAX_SHRINK
        self.P, self.R, self.Q = np.where(self.live, P, np.inf), np.where(self.live, R, -np.inf), Q * self.live
        d = self.ds[:, None]
        self.regular = np.all(d * np.abs(self.Q[:-1]) < REGULAR, axis=1) & np.all(d * np.abs(self.Q[1:]) < REGULAR,
                                                                                   axis=1)
        self.cap = np.minimum(x_cap, _feasible_x(self.P, self.Q, self.R))
        self.cap[[0, -1]] = 0.0
        self.up, self.low = self._envelopes(np.arange(len(s)))
        self.cfwd, self.cbwd, self.static = {}, {}, {}

    def _envelopes(self, nodes: NDArray[np.intp]) -> tuple[list, list]:
        """At grid points `nodes`: the (P, Q) pairs of the upper bounds' envelope and the (R, Q) pairs of the
        lower bounds' (the least upper and the largest lower bound of u for x in [0, cap])."""
        P, Q, R, X = self.P[nodes], self.Q[nodes], self.R[nodes], self.cap[nodes]
        up = _envelope(P, Q, X)
        low = _envelope(-R, -Q, X)
        return _lists(up, P, Q), _lists(low, R, Q)

    def bring_in(self, nodes: NDArray[np.intp], delta: NDArray[np.float64]) -> None:
        """Bounds at grid points `nodes` brought in by a further fraction delta (each)."""
        self.shrink[nodes] += delta
        lim = (1.0 - self.shrink[nodes])[:, None]
        P, R, _ = _lines(self.a[nodes], self.b[nodes], self.c[nodes], lim)
        live = self.live[nodes]
        self.P[nodes], self.R[nodes] = np.where(live, P, np.inf), np.where(live, R, -np.inf)
        self.cap[nodes] = np.minimum(self.x_cap[nodes], _feasible_x(self.P[nodes], self.Q[nodes], self.R[nodes]))
        self.cap[[0, -1]] = 0.0
        up, low = self._envelopes(nodes)
        for k, i in enumerate(nodes.tolist()):
            self.up[i], self.low[i] = up[k], low[k]
            for k in (i - 1, i):
                for table in (self.cfwd, self.cbwd, self.static):
                    table.pop(k, None)

    def constant_lines(self, idx: NDArray[np.intp]) -> None:
        """The constant scheme on intervals idx: the end rows with x_{i+1} = x_i + 2 ds u as lines in x_i, the
        backward step's lower lines, and the largest x_i at which every lower line is below every upper one."""
        idx = np.array([i for i in idx.tolist() if i not in self.static], dtype=np.intp)
        if not len(idx):
            return
        j, d = idx + 1, self.ds[idx][:, None]
        e = _floor(self.a[j] + 2.0 * d * self.b[j])
        CP, CR, CQ = _lines(e, self.b[j], self.c[j], (1.0 - self.shrink[j])[:, None])
        live = self.live[j]
        CP, CR, CQ = np.where(live, CP, np.inf), np.where(live, CR, -np.inf), CQ * live
        up, low, q = np.hstack([self.P[idx], CP]), np.hstack([self.R[idx], CR]), np.hstack([self.Q[idx], CQ])
        static = _feasible_x(up, q, low)
        den = 1.0 - 2.0 * d * q                             # backward: x_i (1 - 2 ds Q) <= x_{i+1} - 2 ds R
        keep = np.isfinite(low) & (den > 0.0)
        for k, i in enumerate(idx.tolist()):
            self.cfwd[i] = (CP[k, live[k]].tolist(), CQ[k, live[k]].tolist())
            self.cbwd[i] = ((2.0 * d[k, 0] * low[k, keep[k]]).tolist(), den[k, keep[k]].tolist())
            self.static[i] = float(static[k])


def _passes(rows: _Rows, constant: list, before: Optional[tuple] = None) -> Optional[tuple[list, list]]:
    """(K, x) at the grid points: the backward pass (K, from rest at the end), then the forward pass clipped to K.
    `before` = (K, x, dirty) of an earlier round and the intervals changed since: only what they change is
    recomputed (a step whose inputs are as before gives what it gave before)."""
    n = len(rows.cap)
    ds, cap = rows.ds.tolist(), rows.cap.tolist()
    ups, lows = rows.up, rows.low
    if before is None:
        K, x, dirty = [0.0] * n, [0.0] * n, range(n - 1)
    else:
        K, x, dirty = list(before[0]), list(before[1]), before[2]
    dirty = set(dirty)
    moved = [False] * n                          # K moved since the earlier round
    follow = False
    for i in range(n - 2, -1, -1):
        if not follow and i not in dirty:
            continue
        y = K[i + 1]
        if constant[i]:
            k = min(cap[i], rows.static[i])
            for br, bd in zip(*rows.cbwd[i]):
                v = (y - br) / bd
                if v < k:
                    k = v
        else:                                    # x_i (1 - ds Q) <= y - ds (l1 + R), l1 the least u1 at y
            d, low = ds[i], -np.inf
            for r, q in lows[i + 1]:
                v = r - q * y
                if v > low:
                    low = v
            top, k = y - d * low, cap[i]
            for r, q in lows[i]:
                v = (top - d * r) / (1.0 - d * q)
                if v < k:
                    k = v
        if not k >= 0.0:
            return None
        follow = moved[i] = k != K[i]
        K[i] = k
    follow = False
    for i in range(n - 1):
        if not follow and i not in dirty and not moved[i + 1]:
            continue
        x0, d = x[i], ds[i]
        h0 = np.inf
        for p, q in ups[i]:
            v = p - q * x0
            if v < h0:
                h0 = v
        if constant[i]:
            for p, q in zip(*rows.cfwd[i]):
                v = p - q * x0
                if v < h0:
                    h0 = v
            x1 = min(K[i + 1], x0 + 2.0 * d * h0)
        else:                                    # x_{i+1} (1 + ds Q) <= x_i + ds (h0 + P), u1 the largest there
            start, x1 = x0 + d * h0, K[i + 1]
            for p, q in ups[i + 1]:
                v = (start + d * p) / (1.0 + d * q)
                if v < x1:
                    x1 = v
        if not x1 >= 0.0:
            return None
        follow = x1 != x[i + 1]
        x[i + 1] = x1
    return K, x


def _pairs(rows: _Rows, x, constant) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(u0, u1) per interval with u0 + u1 = (x_{i+1} - x_i) / ds: u0 within the bounds at (s_i, x_i), u1 within
    those at (s_{i+1}, x_{i+1}), nearest to a constant u (a free forward step: u0 the largest)."""
    lo = np.max(rows.R - rows.Q * x[:, None], axis=1)
    hi = np.min(rows.P - rows.Q * x[:, None], axis=1)
    total = np.diff(x) / rows.ds
    u0 = np.clip(0.5 * total, np.maximum(lo[:-1], total - hi[1:]), np.minimum(hi[:-1], total - lo[1:]))
    u0 = np.where(constant, 0.5 * total, u0)
    return u0, total - u0


def _failing(x, u0, u1, a, b, c, ds, vel) -> tuple[NDArray[np.bool_], NDArray[np.float64], NDArray[np.bool_]]:
    """Per interval (n-1,): whether a row leaves its unit bound at an end (beyond NODE_TOL); by how much the rows
    leave it at the quarter points (coefficients interpolated linearly; <= 0 inside); whether x leaves a drive's
    velocity there (beyond INTERIOR_TOL) or drops below 0."""
    start = a[:-1] * u0[:, None] + b[:-1] * x[:-1, None] + c[:-1]
    end = a[1:] * u1[:, None] + b[1:] * x[1:, None] + c[1:]
    node = (np.abs(start) > 1.0 + NODE_TOL).any(axis=1) | (np.abs(end) > 1.0 + NODE_TOL).any(axis=1)
    w = QUARTERS[:, None]
    uw = u0 + (u1 - u0) * w                                                   # (3, n-1)
    xw = x[:-1] + ds * (2.0 * u0 * w + (u1 - u0) * w * w)
    a_w, b_w, c_w, v_w = ((f[:-1] + w[..., None] * (f[1:] - f[:-1])) for f in (a, b, c, vel))
    g = a_w * uw[..., None] + b_w * xw[..., None] + c_w                      # (3, n-1, m)
    excess = np.max(np.abs(g), axis=(0, 2)) - 1.0
    fast = (v_w ** 2 * xw[..., None] > (1.0 + INTERIOR_TOL) ** 2).any(axis=(0, 2)) | (xw < 0.0).any(axis=0)
    return node, excess, fast


def linear_profile(s: NDArray[np.float64], x_max: NDArray[np.float64], a: NDArray[np.float64],
                   b: NDArray[np.float64], c: NDArray[np.float64], bound: NDArray[np.float64],
                   velocity: tuple[NDArray[np.float64], NDArray[np.float64]]) -> Optional[LinearProfile]:
    """The fastest rest-to-rest profile with s_ddot linear in s on each interval of the grid s (n,) (constant
    where that fails the interior check), under x <= x_max (n,) and |a u + b x + c| <= bound at both ends of every
    interval (a, b, c (n, m), bound (m,) > 0, as for solver.time_optimal_speed); `velocity` = (A (n, k), limits
    (k,)), the actuator rates per unit s_dot, for the check between grid points. None when no round passes."""
    a, b, c = a / bound, b / bound, c / bound
    vel = velocity[0] / velocity[1]
    rows = _Rows(s, x_max, a, b, c)
    if not np.all(np.isfinite(rows.cap)) or np.any(rows.cap[1:-1] <= 0.0):
        return None
    constant = ~rows.regular
    before = None
    for round_ in range(ROUNDS):
        rows.constant_lines(np.flatnonzero(constant))
        passes = _passes(rows, constant.tolist(), before)
        if passes is None:
            return None
        x = np.array(passes[1])
        u0, u1 = _pairs(rows, x, constant)
        node, excess, fast = _failing(x, u0, u1, a, b, c, rows.ds, vel)
        if (node & constant).any():
            return None
        over = (excess > INTERIOR_TOL) & ~constant
        turn = node | (fast & ~constant)
        if not (turn | over).any():
            return LinearProfile(x=x, u0=u0, u1=u1, constant=constant)
        grow = np.zeros(len(s))                    # bring the ends in by what the interior overshoots
        i = np.flatnonzero(over)
        np.maximum.at(grow, i, SHRINK_MARGIN * excess[i])
        np.maximum.at(grow, i + 1, SHRINK_MARGIN * excess[i])
        too_far = grow + rows.shrink > MAX_SHRINK
        if round_ >= ROUNDS - 2:                   # the last round: constant u where it still overshoots
            too_far[:] = True
        turn |= over & (too_far[:-1] | too_far[1:])
        grow[too_far] = 0.0
        constant = constant | turn
        nodes = np.flatnonzero(grow)
        if len(nodes):
            rows.bring_in(nodes, grow[nodes])
        dirty = np.union1d(np.flatnonzero(turn), np.union1d(nodes, np.maximum(nodes - 1, 0)))
        before = (passes[0], passes[1], dirty[dirty < len(s) - 1].tolist())
    return None
