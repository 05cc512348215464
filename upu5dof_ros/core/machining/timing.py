"""The timing of a machining path: s(t) under every drive's velocity, acceleration and jerk limit and the feed,
jerk-limited (constant-jerk phases) or, for comparison, acceleration-limited (TOPP-RA).

With act' = A, act'' = B, act''' = C along s, a drive i moves at A sd, accelerates at A sdd + B sd^2 and jerks at
C sd^3 + 3 B sd sdd + A sddd. Sufficient, pointwise, with shares c_a + (1 - c_a) = 1 and c_1 + c_2 + c_3 = 1:
    sd <= V_i / |A_i|,   |B_i| sd^2 <= c_a Acc_i,   |C_i| sd^3 <= c_1 J_i                  (the speed cap),
    |sdd| <= (1 - c_a) Acc_i / |A_i|,   3 |B_i| cap |sdd| <= c_2 J_i                       (the path acceleration),
    |sddd| <= c_3 J_i / |A_i|                                                               (the path jerk),
and the feed sd <= F / |tip'|. The shares are chosen per grid point: the curvature terms take what they need at the
cap of the other terms (at most CURVE_SHARE, CUBIC_SHARE; a curvature term names the cap only where its share is
full), the tangential terms the rest. Every limit is taken at a fraction of itself per grid point, PLAN_MARGIN to
begin with: the plan (machining.plan) judges its samples and lowers the fraction where one exceeds a limit (the
bounds hold at the grid points; between them the caps are interpolated).

The jerk-limited profile: critical points at the run ends (rest), at the cap's local minima deeper than PROMINENCE
and at the ends of the lone blends; their speeds from a forward and a backward pass (the largest speed a
jerk-limited change with zero end accelerations reaches within the distance); between them a double-S (Biagiotti &
Melchiorri 2008, 3.4) with the section's smallest bounds (the path acceleration's without the section's ends,
where it is zero) and its peak speed lowered, by the excess and then halfway, until the profile stays under the cap
at every checked point (at worst to the smaller end cap, where it holds by construction); a section still above
the cap is split at its worst point.

The profile has constant path acceleration and jerk over each of its phases, so a drive's acceleration follows
A(s) over a phase: where |A| changes along the path (it does on every move: the legs are not linear in the tip),
the drive that binds is at its limit at one point of the phase only. That is why most samples of a straight run
that the feed does not cap stay more than 1 % below every limit (docs/machining.md, Known limits).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.signal import find_peaks

PLAN_MARGIN = 0.99
#: The feed cap is taken at this fraction of FEDRAT (the tip speed between grid points of a blend).
FEED_MARGIN = 0.999
CURVE_SHARE, CUBIC_SHARE, MIXED_SHARE = 0.5, 0.3, 0.5
BISECTIONS = 60
#: Profile points per section at which the speed is checked against the cap.
CHECK_POINTS = 24
#: A local minimum of the cap is a critical point when it lies at least this much (relative) below the cap on
#: either side (the ripple of a smooth curve's cap is none: the profile is checked against the cap anyway).
PROMINENCE = 5e-3
DRIVES = ("r1", "r2", "r3", "alpha", "lambda")


@dataclass(frozen=True)
class Caps:
    """At the grid: the speed cap, the path acceleration and jerk bounds, and what sets each."""

    cap: NDArray[np.float64]
    cap_name: NDArray[np.object_]
    amax: NDArray[np.float64]
    amax_name: NDArray[np.object_]
    jmax: NDArray[np.float64]
    jmax_name: NDArray[np.object_]


def speed_caps(A, B, C, dtip, feed, vel, acc, jerk, scale=None, margin=None) -> Caps:
    """Caps of the module docstring at n grid points (A, B, C (n, 5); dtip, feed (n,); limits (5,)), with an
    optional per-point factor on the speed (the effort iteration) and per-point fractions (n, 3) of the velocity,
    acceleration and jerk limits (default PLAN_MARGIN). A curvature term names the cap only where it binds (its
    share full): elsewhere it takes just what it needs at the other terms' cap."""
    n = len(dtip)
    margin = np.full((n, 3), PLAN_MARGIN) if margin is None else np.asarray(margin, dtype=float)
    vel, acc, jerk = (margin[:, i:i + 1] * np.asarray(x, dtype=float)[None] for i, x in enumerate((vel, acc, jerk)))
    aA, aB, aC = np.abs(A) + 1e-300, np.abs(B), np.abs(C)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        v_vel = vel / aA
        v_feed = np.where(dtip > 1e-12, FEED_MARGIN * feed / np.maximum(dtip, 1e-300), np.inf)
        base = np.minimum(np.min(v_vel, axis=1), v_feed)
        if scale is not None:
            base = base * scale
        c_a = np.minimum(CURVE_SHARE, aB * base[:, None] ** 2 / acc)
        c_1 = np.minimum(CUBIC_SHARE, aC * base[:, None] ** 3 / jerk)
        v_curve = np.where((aB > 0) & (c_a >= CURVE_SHARE), np.sqrt(CURVE_SHARE * acc / np.maximum(aB, 1e-300)),
                           np.inf)
        v_cubic = np.where((aC > 0) & (c_1 >= CUBIC_SHARE), np.cbrt(CUBIC_SHARE * jerk / np.maximum(aC, 1e-300)),
                           np.inf)
    terms = np.column_stack([v_feed, v_vel, v_curve, v_cubic])
    if scale is not None:
        terms = np.column_stack([terms, base])
    k = np.argmin(terms, axis=1)
    cap = terms[np.arange(len(k)), k]
    names = (["feed"] + [f"velocity {d}" for d in DRIVES] + [f"acceleration {d}" for d in DRIVES]
             + [f"jerk {d}" for d in DRIVES] + ["effort"])
    cap_name = np.array(names, dtype=object)[k]
    with np.errstate(divide="ignore", invalid="ignore"):
        a_acc = (1 - c_a) * acc / aA
        a_tan = np.min(a_acc, axis=1)
        c_2 = np.minimum(MIXED_SHARE * (1 - c_1), 3 * aB * cap[:, None] * a_tan[:, None] / jerk)
        a_mix = np.where(aB > 0, c_2 * jerk / (3 * np.maximum(aB, 1e-300) * np.maximum(cap[:, None], 1e-300)),
                         np.inf)
        a_all = np.column_stack([a_acc, a_mix])
        j_all = (1 - c_1 - c_2) * jerk / aA
    ka, kj = np.argmin(a_all, axis=1), np.argmin(j_all, axis=1)
    r = np.arange(len(cap))
    a_names = np.array([f"acceleration {d}" for d in DRIVES] + [f"jerk {d}" for d in DRIVES], dtype=object)
    j_names = np.array([f"jerk {d}" for d in DRIVES], dtype=object)
    return Caps(cap=cap, cap_name=cap_name, amax=a_all[r, ka], amax_name=a_names[ka], jmax=j_all[r, kj],
                jmax_name=j_names[kj])


def _min_distance(v0, v1, A, J):
    """The shortest distance of a jerk-limited speed change v0 -> v1 with zero accelerations at both ends."""
    dv = np.abs(v1 - v0)
    short = dv * J < A * A
    return np.where(short, (v0 + v1) * np.sqrt(dv / J), 0.5 * (v0 + v1) * (dv / A + A / J))


def _reach(v0: float, D: float, A: float, J: float) -> float:
    """The largest v1 >= v0 with _min_distance(v0, v1) <= D (scalars: called once per section and pass)."""
    b = A * A / J
    v1 = 0.5 * (-b + math.sqrt(b * b + 4 * (v0 * v0 + 2 * A * D - v0 * b)))   # the long case
    if v1 - v0 >= b:
        return v1
    p, qq = 2 * v0 / J, -D / J                                                  # J x^3 + 2 v0 x - D = 0, dv = J x^2
    r = math.sqrt(qq * qq / 4 + p**3 / 27)
    x = _cbrt(-qq / 2 + r) + _cbrt(-qq / 2 - r)
    for _ in range(3):                                                           # Newton polish
        x -= (J * x**3 + 2 * v0 * x - D) / (3 * J * x * x + 2 * v0)
    return v0 + J * max(x, 0.0) ** 2


def _cbrt(x: float) -> float:
    return math.copysign(abs(x) ** (1.0 / 3.0), x)


def _ramp(dv, A, J):
    """(Tj, T) of a speed change by dv >= 0 with zero end accelerations."""
    short = dv * J < A * A
    Tj = np.where(short, np.sqrt(dv / J), A / J)
    return Tj, np.where(short, 2 * Tj, Tj + dv / np.maximum(A, 1e-300))


def double_s(D, v0, v1, vmax, A, J) -> NDArray[np.float64]:
    """Phase durations (n, 7) of the double-S sections (their jerks are J * (1, 0, -1, 0, -1, 0, 1)): from v0 to
    v1 over D with |a| <= A, |j| <= J and a peak speed <= vmax (the largest that fits)."""
    lo, hi = np.maximum(v0, v1), np.maximum(vmax, np.maximum(v0, v1))

    def dist(vp):
        Tj1, Ta = _ramp(vp - v0, A, J)
        Tj2, Td = _ramp(vp - v1, A, J)
        return 0.5 * (v0 + vp) * Ta + 0.5 * (vp + v1) * Td

    fits = dist(hi) <= D
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        ok = dist(mid) <= D
        lo, hi = np.where(ok, mid, lo), np.where(ok, hi, mid)
    vp = np.where(fits, np.maximum(vmax, np.maximum(v0, v1)), lo)
    Tj1, Ta = _ramp(vp - v0, A, J)
    Tj2, Td = _ramp(vp - v1, A, J)
    Tv = np.where(vp > 0, np.maximum(D - dist(vp), 0.0) / np.maximum(vp, 1e-300), 0.0)
    return np.column_stack([Tj1, Ta - 2 * Tj1, Tj1, Tv, Tj2, Td - 2 * Tj2, Tj2]).clip(min=0.0)


_SIGN = np.array([1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0])


@dataclass(frozen=True)
class Profile:
    """s(t) as constant-jerk phases: start times, states (s, v, a) and jerks; the section of each phase."""

    t0: NDArray[np.float64]
    s0: NDArray[np.float64]
    v0: NDArray[np.float64]
    a0: NDArray[np.float64]
    j: NDArray[np.float64]
    section: NDArray[np.int64]
    duration: float

    def state(self, t: NDArray[np.float64]):
        """(s, sd, sdd, sddd, section) at times t."""
        i = np.clip(np.searchsorted(self.t0, t, side="right") - 1, 0, len(self.t0) - 1)
        x = np.asarray(t) - self.t0[i]
        j, a, v = self.j[i], self.a0[i], self.v0[i]
        s = self.s0[i] + v * x + a * x**2 / 2 + j * x**3 / 6
        return s, np.maximum(v + a * x + j * x**2 / 2, 0.0), a + j * x, j, self.section[i]


def _phases(s_start, v_start, dur, J) -> Profile:
    n = len(s_start)
    jerk = J[:, None] * _SIGN[None]
    s0, v0, a0 = np.zeros((n, 7)), np.zeros((n, 7)), np.zeros((n, 7))
    s, v, a = s_start.copy(), v_start.copy(), np.zeros(n)
    for k in range(7):
        s0[:, k], v0[:, k], a0[:, k] = s, v, a
        x, jk = dur[:, k], jerk[:, k]
        s, v, a = s + v * x + a * x**2 / 2 + jk * x**3 / 6, v + a * x + jk * x**2 / 2, a + jk * x
    t0 = np.concatenate([[0.0], np.cumsum(dur.ravel())])[:-1]
    return Profile(t0=t0, s0=s0.ravel(), v0=v0.ravel(), a0=a0.ravel(), j=jerk.ravel(),
                   section=np.repeat(np.arange(n), 7), duration=float(np.sum(dur)))


def jerk_limited_profile(s: NDArray[np.float64], run: NDArray[np.int64], caps: Caps, extra=None):
    """(Profile, sections) along the grid s (ascending per run; a stop repeats its s in the next run) under the
    caps. sections: (first grid index, last grid index, v0, v1, vmax, A, J) per section. The critical points: the
    ends of the runs, the cap's local minima deeper than PROMINENCE (relative) and the grid points of `extra`
    (bool, the ends of the blends). A section whose profile still leaves the cap at its smallest peak speed is split
    at its worst grid point (a new critical point)."""
    n = len(s)
    first = np.flatnonzero(np.concatenate([[True], run[1:] != run[:-1]]))
    last = np.append(first[1:] - 1, n - 1)
    crit = np.zeros(n, dtype=bool) if extra is None else np.asarray(extra, dtype=bool).copy()
    y = -np.log(np.clip(caps.cap, 1e-300, 1e12))
    pos = np.arange(n) + np.cumsum(np.isin(np.arange(n), first)) - 1      # runs apart by one low separator
    yy = np.full(n + len(first) - 1, float(np.min(y)) - 1e3)
    yy[pos] = y
    inv = np.full(len(yy), -1)
    inv[pos] = np.arange(n)
    peaks = inv[find_peaks(yy, prominence=PROMINENCE)[0]]
    crit[peaks[peaks >= 0]] = True
    crit[first] = crit[last] = True
    ends = np.union1d(first, last)
    for _ in range(10):
        prof, sections, worst = _solve(s, run, caps, crit, ends)
        if worst is None:
            break
        crit[worst] = True
    return prof, sections


def _range(f, x, lo, hi):
    """f.reduce of x[lo:hi] per pair (lo < hi, ascending pairs that may share their ends)."""
    idx = np.column_stack([lo, hi]).ravel()
    return f.reduceat(np.append(x, x[-1]), idx)[::2]


def run_starts(prof: Profile, sections, run: NDArray[np.int64]) -> NDArray[np.float64]:
    """The start time of each run that moves, in order (its first section's)."""
    lo_i = sections[0]
    r = run[lo_i]
    first = np.flatnonzero(np.concatenate([[True], r[1:] != r[:-1]])) if len(r) else np.zeros(0, dtype=np.int64)
    return prof.t0[7 * first] if len(first) else np.zeros(1)


def _solve(s, run, caps, crit, ends):
    cap, amax, jmax = caps.cap, caps.amax, caps.jmax
    idx = np.flatnonzero(crit)
    same = run[idx[1:]] == run[idx[:-1]]
    lo_i, hi_i = idx[:-1][same], idx[1:][same]
    D = s[hi_i] - s[lo_i]
    keep = D > 0
    lo_i, hi_i, D = lo_i[keep], hi_i[keep], D[keep]
    if not len(lo_i):
        raise ValueError("no section to time: the grid has no run with a length")
    inner = hi_i - lo_i >= 2                  # the path acceleration is zero at the critical points themselves
    secA = _range(np.minimum, amax, np.where(inner, lo_i + 1, lo_i), np.where(inner, hi_i, hi_i + 1))
    secJ = _range(np.minimum, jmax, lo_i, hi_i + 1)
    vmax = _range(np.maximum, cap, lo_i, hi_i + 1)
    safe = np.minimum(cap[lo_i], cap[hi_i])
    v = cap.copy()
    v[ends] = 0.0
    vl = v.tolist()
    lo_l, hi_l, D_l, A_l, J_l = (x.tolist() for x in (lo_i, hi_i, D * (1 - 1e-9), secA, secJ))
    for k in range(len(lo_l)):                                          # forward
        vl[hi_l[k]] = min(vl[hi_l[k]], _reach(vl[lo_l[k]], D_l[k], A_l[k], J_l[k]))
    for k in range(len(lo_l) - 1, -1, -1):                              # backward
        vl[lo_l[k]] = min(vl[lo_l[k]], _reach(vl[hi_l[k]], D_l[k], A_l[k], J_l[k]))
    v = np.array(vl)
    v0, v1 = v[lo_i], v[hi_i]
    for i in range(8):
        dur = double_s(D, v0, v1, vmax, secA, secJ)
        prof = _phases(s[lo_i], v0, dur, secJ)
        over, where, ratio = _over_cap(prof, s, cap, len(lo_i))
        if not np.any(over):
            return prof, (lo_i, hi_i, v0, v1, vmax, secA, secJ), None
        lower = vmax / ratio * (1 - 1e-7) if i < 4 else 0.5 * (vmax + safe)     # by the excess, then halfway
        vmax = np.where(over, np.maximum(safe, lower), vmax)
    worst = []
    for k in np.flatnonzero(over):
        g = int(np.clip(np.searchsorted(s, where[k]), lo_i[k] + 1, hi_i[k] - 1)) if hi_i[k] - lo_i[k] > 1 else -1
        if g > 0:
            worst.append(g)
    return prof, (lo_i, hi_i, v0, v1, vmax, secA, secJ), (np.array(worst, dtype=np.int64) if worst else None)


def _over_cap(prof: Profile, s, cap, n):
    """Per section: does its profile exceed the cap (interpolated on the grid) at one of its check points; where
    (s) and by how much (the largest ratio of the speed to the cap)?"""
    dur = np.add.reduceat(np.diff(np.append(prof.t0, prof.duration)), np.arange(0, 7 * n, 7))
    start = prof.t0[::7]
    x = np.linspace(0.0, 1.0, CHECK_POINTS)
    t = (start[:, None] + x[None] * dur[:, None]).ravel()
    ss, sd, *_ = prof.state(t)
    ratio = (sd / np.maximum(np.interp(ss, s, cap), 1e-300)).reshape(n, -1)
    worst = np.argmax(ratio, axis=1)
    r = ratio[np.arange(n), worst]
    return r > 1 + 1e-6, ss.reshape(n, -1)[np.arange(n), worst], r
