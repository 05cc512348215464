"""The double-S plan refined to the time-optimal jerk-limited timing (machining.optimal), judged as the plan is.

Which runs: each run cut at the ends of its lone blends (units: a blend keeps the double-S, its curvature terms
change faster than the knots resolve; a straight unit next to one starts or ends at the double-S's state there).
Refined are the units the feed does not cap (no double-S sample at the programmed feed) with fewer than RUN_SHARE
of their double-S samples within 1 % of a limit, lasting MIN_RUN_TIME at least, at rest at both ends or a rapid's,
the most slack first, up to MAX_KNOTS knots in all. The plan is the units in order (Spliced).

The knots: each run's ends, the grid's piece boundaries, and the points the double-S passes every KNOT_TIME (close
where the motion is slow). At each run end the first interval is a constant-jerk ramp from rest, as long as such a
ramp goes before its curvature terms, 3 B sd sdd + C sd^3, take RAMP_MIXED of a jerk limit (so its one jerk keeps
the binding drive at its limit).

The timing takes the limits at OPTIMAL_MARGIN of themselves; the output samples are judged as machining.plan judges
the double-S's, and where one exceeds a limit that limit's fraction is lowered around it (judge.lower_fractions);
from round DROP_AFTER a run that still breaks a limit keeps the double-S. The double-S stays when no run is refined
or the refined plan is no faster.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
from numpy.typing import NDArray

from ..planning.sampling import sample_times
from .judge import lower_fractions
from .optimal import OptimalTiming, optimal_timing

#: The double-S's time between the knots (s).
KNOT_TIME = 4e-3
#: Knots closer than this (m) are one (the rows' coefficients grow as 1 / h^2).
MIN_GAP = 1e-6
#: A ramp from rest ends before its curvature terms take this fraction of a jerk limit; candidate lengths shrink
#: by RAMP_SHRINK from the one that reaches the smallest acceleration bound.
RAMP_MIXED, RAMP_SHRINK = 0.005, 0.8
#: The fraction of the velocity, acceleration and jerk limits the refined timing takes at first (its rows hold at
#: the knots and a few points between them; between those the samples may pass them by a little).
OPTIMAL_MARGIN = np.array([0.997, 0.995, 0.995])
ROUNDS = 5
#: From this round on, a run whose samples still break a limit keeps the double-S (the others go on).
DROP_AFTER = 2
#: A run is refined when fewer than RUN_SHARE of its double-S samples have a limit within WITHIN of it ...
RUN_SHARE, WITHIN = 0.95, 0.99
#: ... and lasts MIN_RUN_TIME (s) at least (a shorter run is its ramps, which the double-S times near the optimum) ...
MIN_RUN_TIME = 0.1
#: ... as long as the refined runs have at most MAX_KNOTS knots in all (the programmes' time grows with them).
MAX_KNOTS = 1000


def _ends(run: NDArray[np.int64]):
    first = np.flatnonzero(np.concatenate([[True], run[1:] != run[:-1]]))
    return first, np.append(first[1:] - 1, len(run) - 1)


def _distinct(s, run):
    """(s, run) sorted by run and s, points closer than MIN_GAP within a run merged into one."""
    order = np.lexsort((s, run))
    s, run = s[order], run[order]
    keep = np.concatenate([[True], (np.diff(s) > MIN_GAP) | (run[1:] != run[:-1])])
    return s[keep], run[keep]


def knots(s, piece, run, edge, times: NDArray[np.float64]):
    """(s, run) of the knots (module docstring) from the grid (s, piece, run, edge) and the double-S's time at each
    grid point."""
    first, last = _ends(run)
    keep = edge.copy()
    keep[first] = keep[last] = True
    change = np.flatnonzero(piece[1:] != piece[:-1])
    keep[change] = keep[change + 1] = True
    ks, kr = [s[keep]], [run[keep]]
    for f, l in zip(first, last):
        t = np.arange(times[f], times[l], KNOT_TIME)[1:]
        if len(t):
            ks.append(np.interp(t, times[f:l + 1], s[f:l + 1]))
            kr.append(np.full(len(t), run[f]))
    return _distinct(np.concatenate(ks), np.concatenate(kr))


def ramp_knots(s, run, A, B, C, acc, jerk, rest_first=None, rest_last=None):
    """(s, run) with each run's first and last interval the ramp from rest of the module docstring (at most a
    quarter of the run), from the knots' A, B, C (n, 5) and the limits (5,); only at the ends that rest (per run
    id: rest_first, rest_last; default all), and two knots inside every run at least."""
    first, last = _ends(run)
    n_runs = int(np.max(run)) + 1
    rest_first = np.ones(n_runs, dtype=bool) if rest_first is None else rest_first
    rest_last = np.ones(n_runs, dtype=bool) if rest_last is None else rest_last
    aA = np.abs(A) + 1e-300
    keep = np.ones(len(s), dtype=bool)
    extra_s, extra_run = [], []
    for f, l in zip(first, last):
        length = s[l] - s[f]
        for rest, sign, rests in ((f, 1.0, rest_first[run[f]]), (l, -1.0, rest_last[run[l]])):
            if not rests:
                continue
            j0 = float(np.min(jerk / aA[rest]))
            tau = float(np.min(acc / aA[rest])) / j0 * RAMP_SHRINK ** np.arange(40)      # the longest first
            v, a = j0 * tau**2 / 2, j0 * tau
            mixed = np.max(np.abs(3 * B[rest][None] * (v * a)[:, None] + C[rest][None] * (v**3)[:, None])
                           / jerk[None], axis=1)
            k = int(np.argmax(mixed <= RAMP_MIXED))
            d = min(j0 * tau[k] ** 3 / 6.0, 0.25 * length)
            keep &= ~((run == run[rest]) & (np.abs(s - s[rest]) < d) & (np.arange(len(s)) != rest))
            extra_s.append(s[rest] + sign * d)
            extra_run.append(run[rest])
        extra_s.extend(s[f] + 0.25 * length + 0.5 * length * np.array([0.0, 1.0]))   # two knots inside at least
        extra_run.extend([run[f]] * 2)
    return _distinct(np.concatenate([s[keep], extra_s]), np.concatenate([run[keep], extra_run]))


@dataclass(frozen=True)
class Spliced:
    """The runs in order, each timed by the double-S (`old`, a state function) or the refined timing (`new`):
    each run's start in its own clock (`start`), its duration, and its start in the spliced clock (`offset`)."""

    old: Callable
    new: Optional[OptimalTiming]
    refined: NDArray[np.bool_]
    start: NDArray[np.float64]
    length: NDArray[np.float64]

    @property
    def offset(self) -> NDArray[np.float64]:
        return np.concatenate([[0.0], np.cumsum(self.length)[:-1]])

    @property
    def duration(self) -> float:
        return float(np.sum(self.length))

    def state(self, t):
        t = np.asarray(t, dtype=np.float64)
        off = self.offset
        k = np.clip(np.searchsorted(off, t, side="right") - 1, 0, len(off) - 1)
        own = self.start[k] + np.clip(t - off[k], 0.0, self.length[k])
        out = [np.zeros(len(t)) for _ in range(4)]
        sources = ((self.new.state if self.new is not None else None, self.refined[k]), (self.old, ~self.refined[k]))
        for state, m in sources:
            if np.any(m):
                got = state(own[m])
                for o, x in zip(out, got[:4]):
                    o[m] = x
        return out[0], out[1], out[2], out[3], k


def chosen_runs(grid_run, knot_run, starts, t, worst, at_feed, rate):
    """Which runs (in order) are refined: those the feed does not cap (no double-S sample at WITHIN of its feed:
    `at_feed`) whose double-S samples (times t, their most used limit `worst`) have fewer than RUN_SHARE within
    1 % of a limit and that last MIN_RUN_TIME at least, the most slack seconds first, as long as their knots stay
    within MAX_KNOTS. The run ids are 0, 1, ... (those of grid_run and knot_run)."""
    runs = np.unique(grid_run)
    r = np.clip(np.searchsorted(starts, t, side="right") - 1, 0, len(runs) - 1)
    near = np.bincount(r, weights=worst >= WITHIN, minlength=len(runs))
    count = np.bincount(r, minlength=len(runs))
    capped = np.bincount(r, weights=at_feed, minlength=len(runs)) > 0
    cost = np.bincount(knot_run, minlength=len(runs))
    slack = (count - near) / rate
    pick = np.zeros(len(runs), dtype=bool)
    used = 0
    for i in np.argsort(-slack, kind="stable"):
        if capped[i] or count[i] < MIN_RUN_TIME * rate or near[i] >= RUN_SHARE * count[i] or used + cost[i] > MAX_KNOTS:
            continue
        pick[i], used = True, used + cost[i]
    return runs, pick


def units(run: NDArray[np.int64], edge: NDArray[np.bool_], in_blend: NDArray[np.bool_]):
    """The grid cut at the ends of its lone blends: (index (m,) of each unit point into the grid, every edge point
    twice; unit (m,); per unit: straight (no lone blend inside), rests at its first point, rests at its last)."""
    idx = np.repeat(np.arange(len(run)), 1 + edge.astype(np.int64))
    new_run = np.concatenate([[True], run[idx[1:]] != run[idx[:-1]]])
    second = np.concatenate([[False], idx[1:] == idx[:-1]])            # an edge point's second copy opens a unit
    unit = np.cumsum(new_run | second) - 1
    n_units = int(unit[-1]) + 1
    first, last = _ends(unit)
    inner = np.ones(len(unit), dtype=bool)
    inner[first] = inner[last] = False
    blend = np.bincount(unit, weights=inner & in_blend[idx], minlength=n_units) > 0
    return idx, unit, ~blend, new_run[first], np.append(new_run[1:], True)[last]


def _times_at(state, s_target, tt, ss):
    """The double-S's time at each s_target (where it moves): Newton on s(t) from the table (tt, ss)."""
    t = np.interp(s_target, ss, tt)
    for _ in range(6):
        s_now, sd = state(t)[:2]
        t = np.clip(t - (s_now - s_target) / np.maximum(sd, 1e-12), tt[0], tt[-1])
    return t


def refined(grid, start_state, starts, first: tuple, joints: Callable, feed_of: Callable, limits,
            sample: Callable, judge: Callable, duration: float, rate: float) -> Optional[tuple]:
    """(duration, samples, their judged use) of the refined plan, or None (the double-S stays).

    grid: (s, piece, run, edge, in a lone blend); start_state: the double-S's state function (s, sd, sdd, ... at
    times); starts: its runs' start times; first: its samples' times, the use of the most used limit at each (the
    feed and the efforts included) and whether the tip is at WITHIN of the programmed feed there; joints(s, run) ->
    (JointSamples, piece) at knots; feed_of(piece): the programmed feed (m/s, inf for RAPID); limits: (vel, acc,
    jerk) (5,) each; sample(t, state) -> samples; judge(samples) -> (use (n, 3, 5) of the velocity, acceleration and
    jerk limits, whether an effort exceeds its margin (n,)).

    The units timed (Spliced's pieces) are the runs cut at the ends of their lone blends: a blend keeps the
    double-S, a straight unit between two is refined from and to the double-S's state at the blend's ends (held),
    one at a run's end from or to rest. A unit that touches a blend is refined only when it is a rapid's (feed moves
    through corners are many and short: their programmes would cost seconds per program for little)."""
    vel, acc, jerk = limits
    gs, gpiece, grun, gedge, gblend = grid
    if len(starts) != len(np.unique(grun)):
        return None
    tt = np.linspace(0.0, duration, max(20 * len(gs), 1000))
    ss, sd, sdd, *_ = start_state(tt)
    idx, unit, straight, rest_first, rest_last = units(grun, gedge, gblend)
    ufirst, _ = _ends(unit)
    path_run = grun[idx[ufirst]]                                        # each unit's run
    ustart = np.where(rest_first, starts[np.searchsorted(np.unique(grun), path_run)],
                      _times_at(start_state, gs[idx[ufirst]], tt, ss))
    times = np.interp(gs[idx], ss, tt)
    times[ufirst] = ustart                                              # exact at the units' ends
    s, kunit = knots(gs[idx], gpiece[idx], unit, gedge[idx], times)
    ids, pick = chosen_runs(unit, kunit, ustart, *first, rate)
    fed = np.bincount(unit, weights=np.isfinite(feed_of(gpiece[idx])), minlength=len(ids)) > 0
    pick &= straight & ((rest_first & rest_last) | ~fed)         # touching a blend: rapids only
    if not np.any(pick):
        return None
    keep = np.isin(kunit, ids[pick])
    s, kunit = s[keep], kunit[keep]
    js, _ = joints(s, path_run[kunit])
    s, kunit = ramp_knots(s, kunit, js.A, js.B, js.C, acc * OPTIMAL_MARGIN[1], jerk * OPTIMAL_MARGIN[2],
                          rest_first, rest_last)
    js, piece = joints(s, path_run[kunit])
    A, B, C = js.A, js.B, js.C
    with np.errstate(divide="ignore"):
        v_feed = np.where(js.dtip > 1e-12, feed_of(piece) / np.maximum(js.dtip, 1e-300), np.inf)
    kf, kl = _ends(kunit)
    held = np.zeros(len(s), dtype=bool)
    held[kf[~rest_first[kunit[kf]]]] = True
    held[kl[~rest_last[kunit[kl]]]] = True
    t_knot = np.interp(s, ss, tt)
    t_knot[held] = _times_at(start_state, s[held], tt, ss)
    _, v_knot, a_knot, *_ = start_state(t_knot)
    b, a = v_knot**2, a_knot
    b_hold, a_hold = b.copy(), a.copy()
    margin = np.tile(OPTIMAL_MARGIN, (len(s), 1))
    starts, run = ustart, kunit
    ends = np.append(ustart[1:], duration)
    for rnd in range(ROUNDS + 1):
        aA = np.abs(A) + 1e-300
        cap = np.minimum(np.min(margin[:, :1] * vel / aA, axis=1), margin[:, 0] * v_feed)
        tm = optimal_timing(s, run, A, B, C, cap, margin[:, 1:2] * acc, margin[:, 2:3] * jerk, b, a, held)
        if tm is None:
            return None
        new_start = np.append(tm.t0, tm.duration)[_ends(run)[0]]
        start, length = starts.copy(), ends - starts
        start[pick], length[pick] = new_start, np.diff(np.append(new_start, tm.duration))
        spliced = Spliced(start_state, tm, pick, start, length)
        if not spliced.duration < duration:
            return None
        smp = sample(sample_times(spliced.duration, rate), spliced.state)
        use, effort_over = judge(smp)
        over = effort_over | np.any(use > 1.0, axis=(1, 2))
        if not np.any(over):
            return spliced.duration, smp, use
        if rnd == ROUNDS:
            break
        if rnd >= DROP_AFTER or np.any(effort_over):      # the runs that still break a limit keep the double-S
            r = np.clip(np.searchsorted(spliced.offset, smp.t, side="right") - 1, 0, len(ids) - 1)
            bad = np.zeros(len(ids), dtype=bool)
            bad[r[over]] = True
            pick = pick & ~bad
            if not np.any(pick):
                return None
            keep = ~np.isin(run, ids[bad])
            s, run, A, B, C, v_feed, margin = s[keep], run[keep], A[keep], B[keep], C[keep], v_feed[keep], margin[keep]
            b, a, held, b_hold, a_hold = (x[keep] for x in (np.minimum(tm.b, cap**2), tm.a, held, b_hold, a_hold))
        else:
            lower_fractions(margin, s, smp.s, use)
            b, a = np.minimum(tm.b, cap**2), tm.a
        b, a = np.where(held, b_hold, b), np.where(held, a_hold, a)      # the blends' double-S state stays
    return None


__all__ = ["refined", "Spliced", "chosen_runs", "units", "knots", "ramp_knots", "KNOT_TIME", "OPTIMAL_MARGIN",
           "MAX_KNOTS"]
