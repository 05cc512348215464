"""The time-optimal refinement of straight runs (core/machining/optimal.py, refine.py, judge.py): the goal (95 % of
the samples within 1 % of a drive limit, none above one, judged here from the samples by finite differences at the
output rate), OptimalTiming.state against finite differences of itself, the closed-form rest-to-rest optimum of one
drive, the rows it keeps at the knots, Spliced's clock, which runs are chosen, how samples are named, and the lone
blend that keeps the double-S. Expected values are derived here (formulas in the tests), never copied from output."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from test_machining_timing import RAPIDS, _assert_within_limits, _plan, goto, tilted_axis
from upu5dof_ros.config import load_settings
from upu5dof_ros.core.machining import plan as machining_plan
from upu5dof_ros.core.machining import refine
from upu5dof_ros.core.machining.judge import judged_limits
from upu5dof_ros.core.machining.optimal import optimal_timing
from upu5dof_ros.core.machining.plan import MachiningRefusedError
from upu5dof_ros.core.machining.program import read_apt

DRIVES = ("r1", "r2", "r3", "alpha", "lambda")
KINDS = ("velocity", "acceleration", "jerk", "effort")
STRAIGHT = {
    "one rapid": "UNITS/MM\nRAPID\nGOTO/100,-100,0,0,0,1\nRAPID\nGOTO/100,100,0,0,0,1\n",
    "fast feed": "UNITS/MM\nFEDRAT/100000\nGOTO/100,-100,0,0,0,1\nGOTO/100,100,0,0,0,1\nGOTO/60,0,20,0,0,1\n",
    "rapids": RAPIDS,
}


@pytest.fixture(scope="module")
def settings():
    return load_settings()


def _plain(settings, program, **kw):
    """The same plan with the double-S only (plan.REFINE off)."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(machining_plan, "REFINE", False)
        return _plan(settings, program, **kw)


@pytest.fixture(scope="module")
def straight(settings):
    out = {}
    for name, text in STRAIGHT.items():
        program = read_apt(text, f"{name}.apt")
        out[name] = (_plan(settings, program, exact_stop=True), _plain(settings, program, exact_stop=True))
    return out


def _uses(settings, smp):
    """{kind: (n, 5)} each sample's use of each drive's limit: the larger of the reported value and the finite
    differences over the output intervals on either side (actuators -> velocity, velocities -> acceleration,
    accelerations -> jerk); the efforts as reported."""
    lim = settings.actuator_limits
    V, A, J, E = (lim.array(k) for k in KINDS)
    u = {"velocity": np.abs(smp.velocity) / V, "acceleration": np.abs(smp.acceleration) / A,
         "jerk": np.zeros_like(smp.velocity), "effort": np.abs(smp.effort[:, :5]) / E}
    dt = np.diff(smp.t)[:, None]
    for x, kind, bound in ((smp.actuators, "velocity", V), (smp.velocity, "acceleration", A),
                           (smp.acceleration, "jerk", J)):
        d = np.abs(np.diff(x, axis=0)) / dt / bound
        u[kind][:-1] = np.maximum(u[kind][:-1], d)
        u[kind][1:] = np.maximum(u[kind][1:], d)
    return u


def _worst(settings, plan):
    return np.max(np.column_stack(list(_uses(settings, plan.samples).values())), axis=1)


def _share(settings, plan):                     # the goal's share: samples with a limit within 1 % of it
    return float(np.mean(_worst(settings, plan) >= 0.99))


@pytest.mark.parametrize("name", sorted(STRAIGHT))
def test_straight_uncapped_runs_meet_the_goal_and_beat_the_double_s(settings, straight, name):
    refined, plain = straight[name]
    assert _share(settings, refined) >= 0.95 and np.max(_worst(settings, refined)) <= 1.0 + 1e-9
    _assert_within_limits(settings, refined)
    assert refined.duration < plain.duration
    assert _share(settings, plain) < 0.5             # the judgement can fail: the double-S runs below the limits


def _random_straight(rng, moves):
    """3-4 straight moves of 40 mm or more about (100, 0, 0) mm, axes tilted up to 5 deg, rapids or FEDRAT/100000."""
    pts = [rng.uniform([60, -80, -20], [140, 80, 20])]
    while len(pts) <= moves:
        p = rng.uniform([60, -80, -20], [140, 80, 20])
        if np.linalg.norm(p - pts[-1]) >= 40:
            pts.append(p)
    lines = ["UNITS/MM"]
    for k, p in enumerate(pts):
        axis = tilted_axis(rng, 5.0)
        if k:
            lines.append("RAPID" if rng.random() < 0.5 else "FEDRAT/100000")
        lines.append(goto(p, axis))
    return "\n".join(lines) + "\n"


def test_seeded_random_straight_programs_meet_the_goal_and_are_faster(settings):
    rng = np.random.default_rng(2)
    planned = 0
    for trial in range(2):
        program = read_apt(_random_straight(rng, int(rng.integers(3, 5))), f"straight{trial}.apt")
        try:
            refined = _plan(settings, program, exact_stop=True)
        except MachiningRefusedError:
            continue
        planned += 1
        plain = _plain(settings, program, exact_stop=True)
        assert _share(settings, refined) >= 0.95 and np.max(_worst(settings, refined)) <= 1.0 + 1e-9
        _assert_within_limits(settings, refined)
        assert refined.duration < plain.duration and _share(settings, plain) < 0.5
    assert planned == 2


REGRESSIONS = {
    # Bugs found here, each a single straight rapid that missed the goal (exact stop):
    # 92.3 %: optimal._rows scaled each row by its largest coefficient (~1/h^2), so the solver's absolute
    # tolerances and _span's relaxation were ~1e-4 of a limit: the first round went over and its lowered fraction
    # slowed the whole ramp (now the rows are scaled to a bound of 1)
    "vertical": "RAPID\nGOTO/92.1999,-64.5273,18.7131,0,0,1\nRAPID\nGOTO/77.2003,27.4824,-7.9832,0,0,1\n",
    # 94.0 %: _ramp_jerk took |3 B sd sdd + C sd^3| whatever its sign, so a ramp whose curvature terms oppose A j
    # ran at 0.986-0.990 of jerk r1 (now with its sign, and A j <= J at rest)
    "tilted": "RAPID\nGOTO/67.2117,17.7667,-1.6385,-0.0267,0.0185,0.9995\nRAPID\n"
              "GOTO/70.7883,-38.9288,-17.4051,0.0386,0.0181,0.9991\n",
}


@pytest.mark.parametrize("name", sorted(REGRESSIONS))
def test_the_goal_on_single_straight_rapids(settings, name):
    refined = _plan(settings, read_apt("UNITS/MM\n" + REGRESSIONS[name], f"{name}.apt"), exact_stop=True)
    assert np.max(_worst(settings, refined)) <= 1.0 + 1e-9
    assert _share(settings, refined) >= 0.95


# ---- optimal_timing on hand-built grids ----------------------------------------------------------------------------

VEL, ACC, JERK = np.array([0.2, 0.2, 0.2, 0.5, 0.5]), np.array([1.0, 1, 1, 2, 2]), np.array([10.0, 10, 10, 20, 20])


def _solve(s, A, B, C, vel=VEL, acc=ACC, jerk=JERK, run=None):
    """optimal_timing with the limits (5,) everywhere and a start sd^2 rising at 0.5 m/s^2 from each run's ends."""
    n = len(s)
    run = np.zeros(n, dtype=np.int64) if run is None else run
    cap = np.min(vel / np.maximum(np.abs(A), 1e-300), axis=1)
    first = np.array([s[run == r][0] for r in run])
    last = np.array([s[run == r][-1] for r in run])
    b = np.minimum(cap**2, 0.5 * np.minimum(s - first, last - s))
    return optimal_timing(s, run, A, B, C, cap, np.tile(acc, (n, 1)), np.tile(jerk, (n, 1)), b), cap


def _knots(length, ramp, n, start=0.0):
    """The run's ends, ramp lengths inside them, n knots evenly between the ramps."""
    return start + np.concatenate([[0.0], np.linspace(ramp, length - ramp, n), [length]])


def _wave(rng):
    """Actuators act_i(s) = l_i s + e c_i sin(w_i s + p_i): (A, B, C) = d/ds, d2/ds2, d3/ds3 of them."""
    lin, c, w, p = rng.uniform(-1, 1, 5), rng.uniform(0.3, 1, 5), rng.uniform(5, 20, 5), rng.uniform(0, 6.3, 5)
    e = rng.uniform(0.005, 0.03)

    def abc(s):
        x = w * np.asarray(s)[:, None] + p
        return lin + e * c * w * np.cos(x), -e * c * w**2 * np.sin(x), -e * c * w**3 * np.cos(x)
    return abc


def _line(n, drive=0):
    """One drive moves with s (A = 1), the others hardly (A = 1e-6); B = C = 0."""
    A = np.where(np.arange(5) == drive, 1.0, 1e-6) * np.ones((n, 1))
    return A, np.zeros((n, 5)), np.zeros((n, 5))


@pytest.fixture(scope="module")
def timings():
    """A straight line (one drive), a curved run of the _wave actuators, and two runs of it with a stop between."""
    rng = np.random.default_rng(7)
    s = _knots(0.15, 1.6e-3, 120)
    line = _solve(s, *_line(len(s), 2))[0]
    abc, s = _wave(rng), _knots(0.12, 1e-3, 100)
    curved = _solve(s, *abc(s))[0]
    s = np.concatenate([_knots(0.06, 8e-4, 40), _knots(0.07, 8e-4, 50, start=0.06)])
    two = _solve(s, *abc(s), run=np.repeat([0, 1], [42, 52]))[0]
    assert line is not None and curved is not None and two is not None
    return {"line": line, "curved": curved, "two runs": two}


@pytest.mark.parametrize("name", ["line", "curved", "two runs"])
def test_state_is_its_own_derivative_continuous_and_at_rest_at_the_ends(timings, name):
    tm = timings[name]
    h = 1e-6
    t = np.linspace(2 * h, tm.duration - 2 * h, 20001)
    before, at, after = tm.state(t - h), tm.state(t), tm.state(t + h)
    bounds = np.append(tm.t0, tm.duration)
    away = np.min(np.abs(t[:, None] - bounds[None]), axis=1) > 2 * h       # the jerk jumps at the knots
    for i in range(3):                                                     # sd, sdd, sddd by central differences
        fd = (after[i] - before[i]) / (2 * h)
        assert np.all(np.abs(fd - at[i + 1])[away] <= 1e-4 * np.max(np.abs(at[i + 1]))), i
    assert np.all(np.diff(at[0]) >= 0) and np.all(at[1] >= 0)
    eps = 1e-9                                        # s, sd, sdd continuous across every interval boundary
    left, right = tm.state(tm.t0[1:] - eps), tm.state(tm.t0[1:] + eps)
    for i, slope in ((0, at[1]), (1, at[2]), (2, at[3])):
        assert np.all(np.abs(right[i] - left[i]) <= 10 * eps * np.max(np.abs(slope)) + 1e-10), i
    ends = tm.state(np.array([0.0, tm.duration]))
    assert ends[0].tolist() == [tm.s[0], tm.s[-1]] and np.all(np.abs(np.concatenate(ends[1:3])) <= 1e-12)
    if name == "two runs":                            # rest at the stop between the runs, s there the stop's
        stop = np.flatnonzero(tm.kind == -1)[0]
        st = tm.state(np.array([tm.t0[stop] - eps, tm.t0[stop], tm.t0[stop] + eps]))
        assert np.all(np.abs(st[1]) <= 1e-7) and np.all(np.abs(st[2]) <= 1e-6)
        assert st[0][1] == pytest.approx(0.06, abs=1e-12)


def test_one_drive_rest_to_rest_is_the_closed_form_optimum():
    """The jerk-limited double-S with a cruise at V (Biagiotti & Melchiorri, equal acceleration and deceleration):
    the acceleration phase lasts V/A + A/J when A is reached (V J >= A^2), else 2 sqrt(V/J), and covers V/2 of its
    time, so rest to rest over L takes L/V + that phase. The first knots: a ramp at J to the peak acceleration."""
    rng = np.random.default_rng(11)
    for trial in range(5):
        V, A, J = rng.uniform(0.05, 0.4), rng.uniform(0.5, 3.0), rng.uniform(5.0, 40.0)
        phase = V / A + A / J if V * J >= A * A else 2 * math.sqrt(V / J)
        L = V * phase * rng.uniform(1.5, 4.0)                # long enough to cruise
        T, peak = L / V + phase, min(A, math.sqrt(V * J))
        s = _knots(L, J * (peak / J) ** 3 / 6, int(rng.integers(80, 300)))
        tm, _ = _solve(s, *_line(len(s), int(rng.integers(5))), np.full(5, V), np.full(5, A), np.full(5, J))
        # the rows hold at the knots (and a few points between): between them the Hermite may pass a limit by a
        # little, enough to beat the optimum by ~1e-6 of it, never more than 1e-5
        assert T * (1 - 1e-5) <= tm.duration <= T * 1.005, (trial, tm.duration / T - 1)


def test_the_jerk_rows_tangent_lies_below_the_true_bound():
    rng = np.random.default_rng(4)
    for _ in range(200):
        J, b0 = rng.uniform(0.1, 100), 10 ** rng.uniform(-6, 1)
        b = b0 * 10 ** rng.uniform(-4, 4, 1000)
        assert np.all(J * (1.5 - 0.5 * b / b0) / math.sqrt(b0) <= J / np.sqrt(b) * (1 + 1e-12))   # touches at b0


@pytest.fixture(scope="module")
def waves():
    """optimal_timing on seeded random _wave runs, with their (A, B, C) function."""
    rng = np.random.default_rng(3)
    out = []
    for _ in range(4):
        abc, L = _wave(rng), rng.uniform(0.08, 0.2)
        s = _knots(L, rng.uniform(3e-4, 2e-3), int(rng.integers(60, 200)))
        tm, cap = _solve(s, *abc(s))
        assert tm is not None
        out.append((tm, cap, abc))
    return out


def _jerk_use_at_knots(tm, abc):
    """Each drive's jerk A sddd + 3 B sd sdd + C sd^3 over its limit at every knot, from state() on both sides."""
    worst = 0.0
    for t in (tm.t0, np.append(tm.t0[1:], tm.duration) - 1e-12):
        s, sd, sdd, sddd, _ = tm.state(t)
        A, B, C = abc(s)
        jerk = A * sddd[:, None] + 3 * B * (sd * sdd)[:, None] + C * (sd**3)[:, None]
        worst = max(worst, float(np.max(np.abs(jerk) / JERK)))
    return worst


def test_the_solution_keeps_the_speed_and_acceleration_rows_at_the_knots(waves):
    for tm, cap, abc in waves:
        A, B, _ = abc(tm.s)
        assert np.all(tm.b <= cap**2 * (1 + 1e-9))
        assert np.all(np.abs(A * tm.a[:, None] + B * tm.b[:, None]) <= ACC * (1 + 1e-6))


def test_the_jerk_rows_hold_at_the_knots_to_rounding(waves):
    """Regression: the rows were scaled so that the solver's absolute tolerances were ~5e-3 of J."""
    assert max(_jerk_use_at_knots(tm, abc) for tm, _, abc in waves) <= 1 + 1e-6


def test_the_speed_cap_holds_at_the_knots_and_nearly_between_them():
    """The cap is a row at the knots only: the cubic Hermite of sd^2 may pass it between them by a little (the
    plan's judgement of the samples corrects that; refine.OPTIMAL_MARGIN keeps 0.3 % for it)."""
    s = _knots(0.2, 10 * 0.1**3 / 6, 100)
    tm, _ = _solve(s, *_line(len(s)), np.full(5, 0.2), np.full(5, 1.0), np.full(5, 10.0))
    sd = tm.state(np.linspace(0.0, tm.duration, 100001))[1]
    assert np.max(np.sqrt(tm.b)) <= 0.2 * (1 + 1e-9) and np.max(sd) <= 0.2 * (1 + 3e-3)


# ---- Spliced, chosen_runs, judged_limits ---------------------------------------------------------------------------

def test_spliced_maps_the_clock_run_by_run():
    """Runs 0 and 2 from the double-S's clock (old: s = 3 t, sd = 3, ...), run 1 from the refined one's (new:
    s = 100 + t^2), each from its own start for its own length."""
    def old(t):
        return 3 * t, np.full(len(t), 3.0), np.full(len(t), 0.5), np.full(len(t), 0.25), np.zeros(len(t), int)
    new = SimpleNamespace(state=lambda t: (100 + t**2, 2 * t, np.full(len(t), 2.0), np.zeros(len(t)),
                                           np.zeros(len(t), int)))
    sp = refine.Spliced(old, new, np.array([False, True, False]), np.array([0.0, 0.25, 5.0]),
                        np.array([2.0, 1.5, 1.0]))
    assert sp.duration == 4.5 and sp.offset.tolist() == [0.0, 2.0, 3.5]
    t = np.array([0.0, 1.0, 2.0 - 1e-12, 2.0, 3.0, 3.5 - 1e-12, 3.5, 4.0, 4.5, 5.0])
    s, sd, sdd, sddd, k = sp.state(t)
    assert k.tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2, 2]
    own = np.array([0.0, 1.0, 2.0 - 1e-12, 0.25, 1.25, 1.75 - 1e-12, 5.0, 5.5, 6.0, 6.0])    # past the end: held
    np.testing.assert_allclose(s, np.where(k == 1, 100 + own**2, 3 * own), rtol=0, atol=1e-9)
    np.testing.assert_allclose(sd, np.where(k == 1, 2 * own, 3.0), atol=1e-9)
    assert np.all(sdd == np.where(k == 1, 2.0, 0.5)) and np.all(sddd == np.where(k == 1, 0.0, 0.25))


def _runs(spec, rate=100.0):
    """chosen_runs' inputs from (seconds, share of samples within 1 %, capped, knots) per run."""
    n = [int(round(secs * rate)) for secs, *_ in spec]
    starts = np.concatenate([[0.0], np.cumsum(n)[:-1]]) / rate
    worst = [np.where(np.arange(k) < round(near * k), 0.995, 0.6) for k, (_, near, _, _) in zip(n, spec)]
    at_feed = [(np.arange(k) == k // 2) & capped for k, (_, _, capped, _) in zip(n, spec)]
    cat = np.concatenate
    return (np.repeat(np.arange(len(spec)), 3), cat([np.full(c, r) for r, (*_, c) in enumerate(spec)]), starts,
            np.arange(sum(n)) / rate, cat(worst), cat(at_feed), rate)


def test_chosen_runs_skip_capped_near_and_short_runs_and_keep_the_budget_most_slack_first(monkeypatch):
    spec = [(1.0, 0.5, False, 100),      # 0: slack 0.5 s             -> refined
            (1.0, 0.0, True, 100),       # 1: the feed caps it        -> not
            (0.09, 0.0, False, 10),      # 2: shorter than 0.1 s      -> not
            (1.0, 0.95, False, 100),     # 3: 95 % near already       -> not
            (1.0, 0.94, False, 100),     # 4: 94 %                    -> refined
            (0.12, 0.0, False, 10),      # 5: 0.12 s                  -> refined
            (2.0, 0.0, False, 600)]      # 6: the most slack (2 s)    -> refined
    runs, pick = refine.chosen_runs(*_runs(spec))
    assert runs.tolist() == list(range(7)) and pick.tolist() == [True, False, False, False, True, True, True]
    monkeypatch.setattr(refine, "MAX_KNOTS", 650)
    # the most slack first: run 6 (600 knots), then 0 (100: over the budget, skipped), 5 (10), 4 (100: over)
    assert refine.chosen_runs(*_runs(spec))[1].tolist() == [False, False, False, False, False, True, True]
    monkeypatch.setattr(refine, "MAX_KNOTS", 599)
    assert refine.chosen_runs(*_runs(spec))[1].tolist() == [True, False, False, False, True, True, False]


def test_judged_limits_name_the_most_used_limit():
    n = 9
    use, feed, effort = np.full((n, 3, 5), 0.1), np.zeros(n), np.full((n, 5), 0.05)
    corner, rest = np.zeros(n, dtype=bool), np.zeros(n, dtype=bool)
    use[0, 0, 1] = 0.999                                  # velocity r2
    use[1, 2, 3] = 0.97                                   # jerk alpha
    feed[2] = 1.0                                         # feed
    use[3, 1, 0], corner[3] = 0.99, True                  # an acceleration in a lone blend: corner
    use[4, 2, 4], corner[4] = 0.99, True                  # a jerk there too
    use[5, 0, 2], corner[5] = 0.99, True                  # a velocity there keeps its name
    rest[6] = True                                        # at rest, nothing at half its limit: stop
    use[7, 2, 0], rest[7] = 0.8, True                     # at rest with a jerk at 0.8: the jerk
    effort[8, 4] = 0.9                                    # an effort
    assert judged_limits(use, feed, effort, corner, rest) == [
        "velocity r2", "jerk alpha", "feed", "corner", "corner", "velocity r3", "stop", "jerk r1", "effort lambda"]


# ---- plans -----------------------------------------------------------------------------------------------------------

def test_a_lone_blend_keeps_the_double_s_and_rapids_around_it_are_refined(settings):
    """Three straight rapids with two lone blends: the straight units between them are refined from and to the
    double-S's state at the blends' ends (faster, within every limit), the blends keep the double-S (the tip's speed
    there as a function of s is the REFINE=False plan's). The same corner at a feed keeps the double-S whole."""
    text = "UNITS/MM\nRAPID\nGOTO/100,-70,0,0,0,1\nRAPID\nGOTO/100,30,0,0,0,1\nRAPID\nGOTO/140,30,10,0,0,1\n"
    blended, plain = _plan(settings, read_apt(text, "corner.apt")), _plain(settings, read_apt(text, "corner.apt"))
    assert blended.path.lone_blends()[1] and blended.duration < 0.95 * plain.duration
    _assert_within_limits(settings, blended)
    assert np.max(_worst(settings, blended)) <= 1.0 + 1e-9
    smp = blended.samples
    inside = blended.path.in_blend(smp.s, blended.path.piece_at(smp.s), lone_only=True)
    assert np.count_nonzero(inside) > 5
    order = np.argsort(plain.samples.s, kind="stable")
    np.testing.assert_allclose(smp.feed[inside], np.interp(smp.s[inside], plain.samples.s[order],
                                                            plain.samples.feed[order]), rtol=2e-2, atol=2e-4)
    fed = read_apt(text.replace("RAPID", "FEDRAT/100000"), "fed.apt")
    fed_refined, fed_plain = _plan(settings, fed), _plain(settings, fed)
    assert fed_refined.duration == fed_plain.duration
    np.testing.assert_array_equal(fed_refined.samples.actuators, fed_plain.samples.actuators)


def test_refined_samples_name_their_most_used_limit_from_the_documented_set(settings, straight):
    """docs/machining.md Output: feed, velocity/acceleration/jerk <drive>, effort (<drive> on a refined plan),
    corner, stop; each refined sample names the limit it uses most by the judgement written here."""
    allowed = {"feed", "corner", "stop", "effort"} | {f"{k} {d}" for k in KINDS for d in DRIVES}
    for name, (refined, plain) in straight.items():
        assert set(refined.samples.limit) <= allowed and set(plain.samples.limit) <= allowed
        assert refined.samples.limit != plain.samples.limit
        uses = _uses(settings, refined.samples)
        table = np.column_stack([uses[k] for k in KINDS])
        names = [f"{k} {d}" for k in KINDS for d in DRIVES]
        top = np.max(table, axis=1)
        for i, label in enumerate(refined.samples.limit):
            if label == "stop":
                assert top[i] < 0.5 and refined.samples.feed[i] <= 1e-9
            else:
                assert table[i, names.index(label)] >= top[i] - 1e-9, (name, i, label)
