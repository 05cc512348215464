"""The online limiter (core.online, Ruckig behind it) against independent oracles: the limits and the kinematic
consistency of the sampled motion (finite differences with derived error bounds), the closed-form durations of
jerk-limited rest-to-rest motion and of stopping, time synchronisation of the axes, a target streamed at 1 kHz,
and every bad input. Not marked core: there is no kernel to rerun interpreted.

Bounds used throughout, for an axis whose acceleration a(t) is continuous with |da/dt| <= J (a jerk-limited
motion, whatever its phases and replanning) sampled every h seconds:
  * |a(t+h) - a(t)| / h <= J                                   (the jerk bound itself)
  * |(p1 - p0)/h - (v0 + v1)/2| <= J h^2 / 12:  the trapezoid rule's error for the integral of v over one tick is
    -1/2 int_0^h t (h - t) v''(t) dt (Peano kernel), and |v''| = |jerk| <= J, int_0^h t (h - t) dt = h^3 / 6
  * |(v1 - v0)/h - (a0 + a1)/2| <= J h / 4:  the mean of a J-Lipschitz a over [0, h] differs from the mean of its
    end values by at most J h / 4 (the worst case: a0 = a1 with a tent of slope J in between, mean J h / 4)
The tick where Ruckig lands on its target covers less than h of the profile (the state jumps to the end of the
trajectory), so the two consistency bounds skip it and the ticks at rest after it; the jerk bound holds there too.
"""
import math

import numpy as np
import pytest

from upu5dof_ros.core import online
from upu5dof_ros.core.actuator_limits import ActuatorLimits
from upu5dof_ros.core.online import NotResetError, OnlineLimiter, OnlineLimiterError, OnlineState

DT = 0.001
#: Floating-point room on the consistency bounds: positions below 1 m differenced over 1 ms lose ~1e-13 m/s.
ROUND = 1e-9
VMAX = np.array([0.2, 0.2, 0.2, 0.5, 0.5])
AMAX = np.array([3.0, 3.0, 3.0, 6.0, 6.0])
JMAX = np.array([10.0, 10.0, 10.0, 20.0, 20.0])


def limiter(v=VMAX, a=AMAX, j=JMAX, period=DT) -> OnlineLimiter:
    return OnlineLimiter(np.asarray(v, float), np.asarray(a, float), np.asarray(j, float), period)


def run(lim: OnlineLimiter, step, ticks: int, until_target: bool = True):
    """Drive `step(k)` (returns an OnlineState) for at most `ticks` ticks, stopping at the first at_target when
    `until_target`; returns P, V, A (n+1, 5) including the state before the first tick, and the at_target flags."""
    s = lim.state
    P, V, A, done = [s.position], [s.velocity], [s.acceleration], [s.at_target]
    for k in range(ticks):
        s = step(k)
        P.append(s.position)
        V.append(s.velocity)
        A.append(s.acceleration)
        done.append(s.at_target)
        if until_target and s.at_target:
            break
    return np.array(P), np.array(V), np.array(A), np.array(done)


def check_motion(P, V, A, done, vmax, amax, jmax, dt=DT) -> None:
    """The limits at every tick, the jerk bound on every tick and the two consistency bounds (module docstring)
    on every tick that ends before the target is reached."""
    assert np.all(np.abs(V) <= vmax * (1 + 1e-9)), np.max(np.abs(V) / vmax)
    assert np.all(np.abs(A) <= amax * (1 + 1e-9)), np.max(np.abs(A) / amax)
    jerk = np.abs(np.diff(A, axis=0)) / dt
    assert np.all(jerk <= jmax * (1 + 1e-6)), np.max(jerk / jmax)
    moving = ~done[1:]                        # tick k -> k+1 ends before the landing
    pv = np.abs(np.diff(P, axis=0) / dt - (V[:-1] + V[1:]) / 2)[moving]
    assert np.all(pv <= jmax * dt**2 / 12 * (1 + 1e-6) + ROUND), np.max(pv / (jmax * dt**2 / 12))
    va = np.abs(np.diff(V, axis=0) / dt - (A[:-1] + A[1:]) / 2)[moving]
    assert np.all(va <= jmax * dt / 4 * (1 + 1e-6) + ROUND), np.max(va / (jmax * dt / 4))


def rest_to_rest_time(d: float, v: float, a: float, j: float) -> float:
    """Minimum time of a rest-to-rest motion over |d| under |vel| <= v, |acc| <= a, |jerk| <= j (closed form).

    The optimal profile accelerates, cruises (maybe for no time) and decelerates symmetrically; each of the
    accelerating and decelerating halves is an acceleration pulse (jerk +j, hold, jerk -j) whose velocity rises
    symmetrically about its middle, so it covers (peak velocity) x (its duration) / 2.
      * velocity v reached: the pulse peaks at ap = min(a, sqrt(v j)) (sqrt(v j) when the ramps alone reach v,
        v < a^2 / j) and lasts t_acc = v / ap + ap / j; accelerating + decelerating cover v t_acc, so this case
        holds when |d| >= v t_acc, and T = 2 t_acc + (|d| - v t_acc) / v = |d| / v + t_acc
        (= d/v + v/a + a/j when v >= a^2/j).
      * v not reached, a reached (peak velocity vp >= a^2 / j): t_acc = vp / a + a / j and
        |d| = vp t_acc = vp^2 / a + vp a / j, so vp = (a/2) (sqrt(a^2/j^2 + 4|d|/a) - a/j) and
        T = 2 t_acc = a/j + sqrt(a^2/j^2 + 4|d|/a); vp >= a^2/j <=> |d| >= 2 a^3 / j^2.
      * neither: jerk +j, -j, -j, +j for tau each: vp = j tau^2, |d| = vp (4 tau) / 2 = 2 j tau^3, T = 4 tau.
    """
    d = abs(d)
    if d == 0.0:
        return 0.0
    ap = min(a, math.sqrt(v * j))
    t_acc = v / ap + ap / j
    if d >= v * t_acc:
        return d / v + t_acc
    if d >= 2 * a**3 / j**2:
        return a / j + math.sqrt((a / j) ** 2 + 4 * d / a)
    return 4 * (d / (2 * j)) ** (1 / 3)


def stopping(v0: float, a: float, j: float) -> tuple:
    """Time and distance to bring one axis from velocity v0 (acceleration 0) to rest under |acc| <= a,
    |jerk| <= j (closed form).

    The fastest stop is one deceleration pulse (jerk -j to the deceleration peak, hold, jerk +j back to 0) that
    removes |v0|. Ramping to and from a peak dp removes dp^2 / j, so the peak is dp = min(a, sqrt(|v0| j)):
      * |v0| >= a^2 / j: ramps of a/j each, a hold of |v0|/a - a/j, T = |v0|/a + a/j;
      * |v0| <  a^2 / j: a triangle, T = 2 dp / j = 2 sqrt(|v0| / j).
    The pulse is symmetric about its middle, so v(t) + v(T - t) = v0: the mean velocity is v0 / 2 and the
    distance is v0 T / 2 (v0 (v0/a + a/j) / 2, resp. v0 sqrt(|v0| / j))."""
    dp = min(a, math.sqrt(abs(v0) * j))
    T = abs(v0) / dp + dp / j
    return T, v0 * T / 2


def ticks_match(n: int, T: float, dt: float = DT) -> bool:
    """Ruckig reports the target reached on the first tick whose time passes the duration T: (n-1) dt <= T < n dt
    (a little room for the rounding of T and of the accumulated time)."""
    return n - 1 - 1e-6 <= T / dt <= n + 1e-6


def test_random_rest_to_rest_within_limits_and_on_time():
    rng = np.random.default_rng(20)
    scale = np.array([0.3, 0.3, 0.3, 0.5, 0.5])
    total = 0
    for case in range(20):
        v = np.exp(rng.uniform(np.log(0.3), np.log(2.0), 5))
        a = np.exp(rng.uniform(np.log(1.0), np.log(20.0), 5))
        j = np.exp(rng.uniform(np.log(5.0), np.log(500.0), 5))
        if case % 5 == 4:                      # "no limit in practice" on one quantity of one axis
            (v, a, j)[case % 3][case % 5] = 1e6
        start, target = rng.uniform(-scale, scale), rng.uniform(-scale, scale)
        lim = limiter(v, a, j)
        lim.reset(start)
        P, V, A, done = run(lim, lambda k: lim.step_towards(target), 20000)
        total += len(P)
        assert done[-1], f"case {case}: target not reached in 20 s"
        check_motion(P, V, A, done, v, a, j)
        assert np.array_equal(P[-1], target) and not V[-1].any() and not A[-1].any()
        # Time-synchronised rest-to-rest: the slowest axis's minimum time (no blocked durations from rest).
        T = max(rest_to_rest_time(target[i] - start[i], v[i], a[i], j[i]) for i in range(5))
        assert ticks_match(len(P) - 1, T), (case, len(P) - 1, T / DT)
    assert total > 5000                          # the cases did move for a while


@pytest.mark.parametrize("d, v, a, j, reaches_v, reaches_a", [
    (2.0, 1.0, 2.0, 10.0, True, True),       # v >= a^2/j and d >= v (v/a + a/j): T = d/v + v/a + a/j
    (0.5, 0.2, 3.0, 4.0, True, False),       # v < a^2/j: the ramps alone reach v
    (0.4, 1.0, 1.0, 20.0, False, True),      # 2 a^3/j^2 <= d < v (v/a + a/j)
    (0.002, 1.0, 3.0, 10.0, False, False),   # d < 2 a^3/j^2: jerk only
    (1.0, 0.5, 2.0, 1e6, True, True),        # jerk "no limit in practice": the trapezoid's d/v + v/a
])
def test_single_axis_duration_matches_closed_form(d, v, a, j, reaches_v, reaches_a):
    vmax, amax, jmax = VMAX.copy(), AMAX.copy(), JMAX.copy()
    vmax[0], amax[0], jmax[0] = v, a, j
    lim = limiter(vmax, amax, jmax)
    start = np.array([0.0, 0.1, -0.1, 0.2, -0.2])
    target = start + np.array([d, 0, 0, 0, 0])
    lim.reset(start)
    P, V, A, done = run(lim, lambda k: lim.step_towards(target), 20000)
    check_motion(P, V, A, done, vmax, amax, jmax)
    T = rest_to_rest_time(d, v, a, j)
    if reaches_v and reaches_a:
        assert v >= a**2 / j and math.isclose(T, d / v + v / a + a / j)
    assert ticks_match(len(P) - 1, T), (len(P) - 1, T / DT)
    assert np.array_equal(P[-1], target) and not V[-1].any() and not A[-1].any()
    assert np.all(P[:, 1:] == start[1:])          # the axes with nothing to do stay put
    # Which case it is, seen in the samples: a limit reached is held for many ticks (sampled exactly); one not
    # reached stays more than a tick's worth of acceleration (jerk) below it.
    peak_v, peak_a = np.max(np.abs(V[:, 0])), np.max(np.abs(A[:, 0]))
    assert (peak_v >= v - a * DT) == reaches_v and (peak_a >= a - min(j * DT, 0.5 * a)) == reaches_a, (peak_v, peak_a)


def test_axes_arrive_together():
    # Axis alone, the minimum times differ by more than a second; synchronised, all five land on the same tick.
    vmax, amax, jmax = np.array([0.1, 0.4, 0.2, 1.0, 0.3]), np.array([1.0, 4.0, 2.0, 8.0, 1.0]), \
        np.array([5.0, 50.0, 20.0, 100.0, 30.0])
    start = np.array([0.05, -0.1, 0.0, 0.3, -0.2])
    target = np.array([0.25, 0.2, -0.1, -0.4, 0.3])
    alone = [rest_to_rest_time(target[i] - start[i], vmax[i], amax[i], jmax[i]) for i in range(5)]
    assert max(alone) - min(alone) > 1.0
    lim = limiter(vmax, amax, jmax)
    lim.reset(start)
    P, V, A, done = run(lim, lambda k: lim.step_towards(target), 20000)
    check_motion(P, V, A, done, vmax, amax, jmax)
    n = len(P) - 1
    assert ticks_match(n, max(alone))
    # Arrival of an axis: the first tick from which it stays within 1e-12 of its target at |v| <= 1e-12.
    there = (np.abs(P - target) <= 1e-12) & (np.abs(V) <= 1e-12)
    arrival = [len(there) - np.argmin(there[::-1, i]) if not there[:, i].all() else 0 for i in range(5)]
    assert max(arrival) - min(arrival) <= 1 and n - 1 <= min(arrival), (arrival, n)
    # ... and none arrived early to wait: 0.1 s before the end (the fastest alone would be there a second ago),
    # every axis is still on its way.
    assert np.all(np.abs(P[n - 100] - target) > 1e-6) and np.all(np.abs(V[n - 100]) > 1e-5)


@pytest.mark.parametrize("v0, a, j", [(0.15, 3.0, 10.0), (-0.15, 3.0, 10.0), (0.15, 3.0, 100.0), (-0.3, 2.0, 50.0),
                                      (0.4, 6.0, 20.0)])
def test_stop_distance_and_time_match_closed_form(v0, a, j):
    amax, jmax = AMAX.copy(), JMAX.copy()
    amax[0], jmax[0] = a, j
    lim = limiter(VMAX.copy() * 2, amax, jmax)
    start = np.array([0.1, 0.0, 0.0, 0.0, 0.0])
    lim.reset(start, np.array([v0, 0, 0, 0, 0]))
    P, V, A, done = run(lim, lambda k: lim.step_to_rest(), 20000)
    check_motion(P, V, A, done, VMAX * 2, amax, jmax)
    T, distance = stopping(v0, a, j)
    assert ticks_match(len(P) - 1, T), (len(P) - 1, T / DT)
    assert P[-1, 0] - start[0] == pytest.approx(distance, rel=1e-9, abs=1e-12)
    assert (abs(v0) >= a**2 / j) == (np.max(np.abs(A[:, 0])) >= a - j * DT)    # which closed form applies
    assert not V[-1].any() and not A[-1].any() and np.all(P[:, 1:] == 0.0)


def test_stop_from_moving_states_within_limits():
    rng = np.random.default_rng(7)
    for case in range(6):
        lim = limiter()
        lim.reset(rng.uniform(-0.2, 0.2, 5))
        far = rng.choice([-1.0, 1.0], 5) * np.array([0.3, 0.3, 0.3, 0.5, 0.5])
        k_switch = int(rng.integers(20, 120) if case < 3 else rng.integers(120, 600))   # accelerating / later
        P, V, A, done = run(lim, lambda k: lim.step_towards(far) if k < k_switch else lim.step_to_rest(), 20000)
        s = P[k_switch], V[k_switch], A[k_switch]
        assert np.any(s[1] != 0.0) and (case > 2 or np.all(s[2] != 0.0))   # v != 0, a != 0 at the switch
        check_motion(P, V, A, done, VMAX, AMAX, JMAX)
        assert done[-1] and not done[k_switch] and not V[-1].any() and not A[-1].any()
        # At rest the state no longer changes; another step_to_rest keeps it.
        again = lim.step_to_rest()
        assert again.at_target and np.array_equal(again.position, P[-1]) and not again.velocity.any()
    # From an arbitrary state given to reset: a within its limit and v such that the velocity stays within its
    # limit while the acceleration is ramped to 0 at full jerk (v + a|a|/(2 jerk) within +-vmax).
    for case in range(10):
        a0 = rng.uniform(-1, 1, 5) * np.minimum(AMAX, 0.95 * np.sqrt(2 * VMAX * JMAX))
        drift = a0 * np.abs(a0) / (2 * JMAX)
        v0 = rng.uniform(np.maximum(-VMAX, -VMAX - drift), np.minimum(VMAX, VMAX - drift))
        lim = limiter()
        lim.reset(np.zeros(5), v0, a0)
        P, V, A, done = run(lim, lambda k: lim.step_to_rest(), 20000)
        check_motion(P, V, A, done, VMAX, AMAX, JMAX)
        assert done[-1] and not V[-1].any() and not A[-1].any()


def test_target_streamed_every_tick_stays_continuous_and_within_limits():
    # A 1 kHz sinusoid per axis; r1, r2, alpha and lambda ask more velocity and/or acceleration than the drives
    # have, r3 is gentle (its target's velocity 0.025 m/s and acceleration 0.03 m/s^2, far within the limits).
    amp = np.array([0.2, 0.05, 0.02, 0.3, 0.2])
    freq = np.array([0.5, 2.5, 0.2, 1.0, 2.5])
    phase = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    center = np.array([0.1, 0.0, -0.1, 0.0, 0.05])
    assert np.any(amp * 2 * np.pi * freq > VMAX) and np.any(amp * (2 * np.pi * freq) ** 2 > AMAX)

    def stream(moving):
        def target(k):
            return np.where(moving, center + amp * np.sin(2 * np.pi * freq * k * DT + phase), center)
        lim = limiter()
        lim.reset(target(0))
        P, V, A, done = run(lim, lambda k: lim.step_towards(target(k + 1)), 3000, until_target=False)
        check_motion(P, V, A, done, VMAX, AMAX, JMAX)
        assert np.all(np.abs(np.diff(P, axis=0)) <= VMAX * DT * (1 + 1e-9) + 1e-15)
        return lim, P, np.abs(P - np.array([target(k) for k in range(len(P))]))[1000:].max(axis=0), target
    lim, P, err, target = stream(np.ones(5, bool))
    assert np.all(err < 2 * amp)                        # it follows, within the limits, without running away
    # Alone, the gentle axis follows closely (each target is aimed at, at rest, 1 ms ahead: a lag of ~1 mm here).
    _, _, alone, _ = stream(np.arange(5) == 2)
    assert alone[2] < 0.1 * amp[2] and np.all(alone[[0, 1, 3, 4]] == 0.0)
    # Time synchronisation slows it down to the saturated axes' arrival: a known cost of synchronised axes on a
    # streamed target (Synchronization.No would keep the ~1 mm lag).
    assert err[2] > 5 * alone[2]
    # A held target after the stream is then reached at rest, within the limits.
    hold = target(len(P))
    P2, V2, A2, done2 = run(lim, lambda k: lim.step_towards(hold), 20000)
    check_motion(P2, V2, A2, done2, VMAX, AMAX, JMAX)
    assert done2[-1] and np.array_equal(P2[-1], hold)


def test_at_target_and_a_held_target():
    lim = limiter()
    start = np.array([0.1, 0.0, 0.2, 0.0, 1.0])
    lim.reset(start)
    assert not lim.state.at_target and np.array_equal(lim.state.position, start)
    same = lim.step_towards(start)                    # already there at rest: reached on the first tick
    assert same.at_target and np.array_equal(same.position, start) and not same.velocity.any()
    target = start + 0.05
    first = lim.step_towards(target)
    assert not first.at_target and lim.state is first
    P, V, A, done = run(lim, lambda k: lim.step_towards(target), 20000)
    held = [lim.step_towards(target) for _ in range(3)]
    assert all(s.at_target and np.array_equal(s.position, target) and not s.velocity.any() for s in held)
    # The returned arrays are the caller's: later steps do not change them.
    first_position = first.position.copy()
    lim.step_towards(start)
    assert np.array_equal(first.position, first_position)
    with pytest.raises(AttributeError):
        first.at_target = True


def test_from_limits_is_the_constructor_on_the_limits():
    limits = ActuatorLimits(velocity=VMAX, acceleration=AMAX, effort=[100.0] * 5, jerk=JMAX)
    a, b = OnlineLimiter.from_limits(limits, DT), limiter()
    assert a.period == DT and np.array_equal(a.velocity_limit, VMAX) and np.array_equal(a.jerk_limit, JMAX)
    for lim in (a, b):
        lim.reset(np.zeros(5))
    target = np.array([0.05, -0.05, 0.02, 0.1, -0.1])
    for _ in range(200):
        sa, sb = a.step_towards(target), b.step_towards(target)
        assert np.array_equal(sa.position, sb.position) and np.array_equal(sa.acceleration, sb.acceleration)


@pytest.mark.parametrize("kwargs, match", [
    (dict(v=[0.2, 0.2, -0.2, 0.5, 0.5]), r"velocity limit must be 5 positive finite values \(r1 r2 r3 in m/s"),
    (dict(a=[3.0, 0.0, 3.0, 6.0, 6.0]), r"acceleration limit must be 5 positive finite values"),
    (dict(j=[10.0, 10.0, 10.0, 20.0, math.inf]), r"jerk limit must be 5 positive finite"),
    (dict(j=[10.0, 10.0, 10.0, math.nan, 20.0]), r"jerk limit must be 5 positive finite"),
    (dict(v=[0.2, 0.2, 0.2, 0.5]), r"velocity limit must be 5 positive"),
    (dict(period=0.0), r"period must be a positive finite time in s, got 0.0"),
    (dict(period=-0.001), r"period must be a positive finite"),
    (dict(period=math.nan), r"period must be a positive finite"),
])
def test_bad_limits_and_period(kwargs, match):
    with pytest.raises(ValueError, match=match):
        limiter(**kwargs)


def test_step_before_reset():
    lim = limiter()
    for call in (lambda: lim.step_towards(np.zeros(5)), lim.step_to_rest, lambda: lim.state):
        with pytest.raises(ValueError, match=r"no state yet: call reset\(position"):
            call()
    with pytest.raises(NotResetError):                   # also a RuntimeError, for callers that catch those
        lim.step_to_rest()
    assert issubclass(NotResetError, RuntimeError)


def test_bad_target_leaves_the_state_unchanged():
    lim, twin = limiter(), limiter()
    for x in (lim, twin):
        x.reset(np.zeros(5))
        for _ in range(50):
            x.step_towards(np.full(5, 0.1))          # moving: v and a non-zero
    before = lim.state
    for bad, match in [([0.1, math.nan, 0.1, 0.1, 0.1], r"target contains NaN or Inf \(r2\)"),
                       ([0.1, 0.1, 0.1, 0.1, -math.inf], r"target contains NaN or Inf \(lambda\)"),
                       ([0.1] * 4, r"target must be 5 values .* got shape \(4,\)")]:
        with pytest.raises(ValueError, match=match):
            lim.step_towards(bad)
        assert lim.state is before
    # Finite but beyond what Ruckig can time (1e20 m at 0.2 m/s): its failure named, the state kept.
    with pytest.raises(OnlineLimiterError, match=r"ruckig could not plan the step: .*ErrorExecutionTimeCalculation"):
        lim.step_towards(np.full(5, 1e20))
    assert lim.state is before
    # The refused targets left no trace: the next steps are the twin's, which never saw them.
    for k in range(100):
        target = np.full(5, 0.1 + 1e-4 * k)
        s, t = lim.step_towards(target), twin.step_towards(target)
        # (replanned afresh from the current state rather than continued: the same motion up to rounding)
        assert np.allclose(s.position, t.position, rtol=0, atol=1e-12)
        assert np.allclose(s.velocity, t.velocity, rtol=0, atol=1e-10)
        assert np.allclose(s.acceleration, t.acceleration, rtol=0, atol=1e-8)
    with pytest.raises(ValueError, match=r"position contains NaN or Inf \(r1\)"):
        lim.reset([math.nan, 0, 0, 0, 0])
    with pytest.raises(ValueError, match=r"velocity must be 5 values"):
        lim.reset(np.zeros(5), np.zeros(6))


def test_an_error_result_is_raised_not_ignored(monkeypatch):
    # Ruckig's binding raises RuckigError for what it refuses (above); a negative Result, should one come back
    # instead, is raised too, by name, with the state kept.
    lim = limiter()
    lim.reset(np.zeros(5))
    lim.step_towards(np.full(5, 0.01))
    before = lim.state

    class Failing:
        resets = 0

        def update(self, inp, out):
            return online.ruckig.Result.ErrorSynchronizationCalculation

        def reset(self):
            Failing.resets += 1
    monkeypatch.setattr(lim, "_otg", Failing())
    with pytest.raises(OnlineLimiterError, match=r"ruckig returned .*ErrorSynchronizationCalculation"):
        lim.step_towards(np.full(5, 0.02))
    with pytest.raises(OnlineLimiterError, match=r"ErrorSynchronizationCalculation .*to rest"):
        lim.step_to_rest()
    assert lim.state is before and isinstance(before, OnlineState)
    assert Failing.resets == 2                     # the trajectory Ruckig may have half-written is dropped
