"""The planner's slack: at 1 kHz at least 95 % of a planned motion's samples have some drive's velocity,
acceleration or effort within 1 % of its limit, and no sample exceeds a limit; judged from the reported samples alone
against the limits of the settings (velocities, accelerations and efforts as reported, accelerations also as finite
differences of the reported velocities, velocities as finite differences of the reported positions, positions as the
independent leg lengths of the poses on scipy's spline). And the re-timing's parts against closed forms: the motion
on an interval against a numerical integration of its ODE, a one-row problem whose optimum is known in closed form,
and the fallback to toppra's profile."""
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

from helpers import independent_actuators

from upu5dof_ros.config import load_settings
from upu5dof_ros.core.actuator_limits import ActuatorLimits
from upu5dof_ros.core.errors import PathRefusedError
from upu5dof_ros.core.planning import plan as plan_module
from upu5dof_ros.core.planning.plan import plan_path
from upu5dof_ros.core.planning.retime import linear_profile
from upu5dof_ros.core.planning.sampling import LinearTiming, PathTiming, linear_timing
from upu5dof_ros.core.planning.solver import time_optimal_speed
from upu5dof_ros.core.trajectories import PAPER_WRENCH

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = load_settings(ROOT / "msg_config" / "upu5dof.yaml")
EXAMPLE = load_settings(ROOT / "msg_config" / "upu5dof_dynamics_example.yaml")
#: The example mass model under drives where velocity, acceleration and effort all bind (as in test_planning).
MIXED = ActuatorLimits(velocity=[0.2, 0.2, 0.2, 0.5, 0.5], acceleration=[3.0, 3.0, 3.0, 6.0, 6.0],
                       effort=[700.0, 300.0, 700.0, 150.0, 400.0], jerk=[10.0] * 5)
HOME = np.array([0.15, 0.0, 0.2, 0.0, 1.1])
RATE = 1000.0
TOL = 1e-3               # the planner's tolerance on every limit (test_planning: a factor 1 + 1e-3)
NEAR = 0.01              # "at a limit": within 1 % of it
SHARE = 0.95             # of the samples
CASES = {"defaults": (DEFAULT, DEFAULT.actuator_limits, None),
         "defaults, the paper's load": (DEFAULT, DEFAULT.actuator_limits, PAPER_WRENCH),
         "example mass, mixed drives": (EXAMPLE, MIXED, None)}


def random_paths(settings, limits, wrench, seed, count):
    """`count` seeded random paths of 2..6 waypoints around home that the planner accepts (refused ones skipped)."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        w = HOME + rng.uniform(-1.0, 1.0, (int(rng.integers(2, 7)), 5)) * [0.15, 0.15, 0.15, 0.06, 0.06]
        try:
            out.append((w, plan_path(settings.geometry, settings.limits, limits, settings.mass, w, wrench)))
        except PathRefusedError:
            continue
    return out


def sample_ratios(smp, limits):
    """(k, 15): |velocity|, |acceleration|, |effort[:5]| of the samples over the limits of the settings."""
    return np.hstack([np.abs(smp.velocity) / limits.array("velocity"),
                      np.abs(smp.acceleration) / limits.array("acceleration"),
                      np.abs(smp.effort[:, :5]) / limits.array("effort")])


@pytest.mark.parametrize("case", list(CASES))
def test_samples_are_at_a_limit_nearly_always_and_never_beyond_one(case):
    settings, limits, wrench = CASES[case]
    v_lim, a_lim = limits.array("velocity"), limits.array("acceleration")
    for w, plan in random_paths(settings, limits, wrench, seed=28, count=6):
        smp = plan.sample(RATE)
        # the samples are the path's: poses on scipy's spline, positions the independent leg lengths there
        assert np.allclose(smp.q, CubicSpline(np.arange(len(w)), w)(smp.s), atol=1e-12)
        assert np.allclose(smp.actuators, independent_actuators(settings.geometry, smp.q), atol=1e-12)
        dt = np.diff(smp.t)[:, None]
        fd_velocity = np.diff(smp.actuators, axis=0) / dt / v_lim          # mean rates over each step
        fd_acceleration = np.diff(smp.velocity, axis=0) / dt / a_lim       # mean accelerations over each step
        ratios = sample_ratios(smp, limits)
        assert ratios.max() <= 1.0 + TOL, (case, w.tolist(), float(ratios.max()))
        assert np.abs(fd_velocity).max() <= 1.0 + TOL and np.abs(fd_acceleration).max() <= 1.0 + TOL, case
        near = np.mean(ratios.max(axis=1) >= 1.0 - NEAR)
        assert near >= SHARE, (case, w.tolist(), near)
        assert np.allclose(smp.velocity[[0, -1]], 0.0, atol=1e-9)        # rest to rest


def test_the_re_timed_plan_is_no_slower_than_toppras_and_keeps_its_grid_convergence():
    settings, limits, wrench = CASES["example mass, mixed drives"]
    g, lim, mass = settings.geometry, settings.limits, settings.mass
    for w, plan in random_paths(settings, limits, wrench, seed=5, count=3):
        before = plan_path(g, lim, limits, mass, w, wrench, retime=False)
        fine = plan_path(g, lim, limits, mass, w, wrench, grid_per_segment=800)
        assert isinstance(plan.timing, LinearTiming) and isinstance(before.timing, PathTiming)
        assert plan.duration <= before.duration * (1 + 1e-9)
        assert plan.duration == pytest.approx(fine.duration, rel=1e-3)
        assert plan.grid_points == before.grid_points


def test_when_the_re_timing_fails_its_checks_toppras_profile_stands(monkeypatch):
    monkeypatch.setattr(plan_module, "linear_profile", lambda *args: None)
    plan = plan_path(DEFAULT.geometry, DEFAULT.limits, DEFAULT.actuator_limits, DEFAULT.mass,
                     [HOME, HOME + [0.1, 0.05, -0.1, 0.03, 0.04]])
    assert isinstance(plan.timing, PathTiming)
    assert sample_ratios(plan.sample(RATE), DEFAULT.actuator_limits).max() <= 1.0 + TOL


@pytest.mark.core
def test_an_interval_moves_as_the_ode_of_a_linear_path_acceleration():
    """s_ddot = u0 + (u1 - u0) (s - s_i) / ds on each interval: the sampled s(t), s_dot(t) against scipy's
    integration of that ODE, for accelerating, braking and turning intervals, from rest and to rest."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        n = 6
        s = np.concatenate([[0.0], np.cumsum(rng.uniform(0.002, 0.02, n - 1))])
        x = np.concatenate([[0.0], rng.uniform(0.05, 4.0, n - 2), [0.0]])
        total = np.diff(x) / np.diff(s)
        u0 = 0.5 * total + rng.uniform(-3.0, 3.0, n - 1) * (x[:-1] > 0) * (x[1:] > 0)
        u0[0], u0[-1] = max(u0[0], 0.05 * total[0]), 0.5 * total[-1]
        timing = linear_timing(s, np.sqrt(x), u0, total - u0)
        assert np.all(np.isfinite(timing.t)) and np.all(np.diff(timing.t) > 0)
        for i in range(n - 1):
            alpha = (timing.u1[i] - timing.u0[i]) / (s[i + 1] - s[i])

            def ode(_, y):
                return [y[1], timing.u0[i] + alpha * (y[0] - s[i])]
            tau = timing.t[i + 1] - timing.t[i]
            t = timing.t[i] + np.linspace(0.0, tau, 9)
            ref = solve_ivp(ode, (0.0, tau), [s[i], np.sqrt(x[i])], t_eval=t - timing.t[i], rtol=1e-12, atol=1e-14)
            got_s, got_sd, got_sdd = timing.state(t[:-1])
            assert np.allclose(got_s, ref.y[0][:-1], rtol=0, atol=1e-11)
            assert np.allclose(got_sd, ref.y[1][:-1], rtol=0, atol=1e-8)
            assert np.allclose(got_sdd, timing.u0[i] + alpha * (got_s - s[i]), atol=1e-12)
            assert ref.y[0][-1] == pytest.approx(s[i + 1], abs=1e-10)        # the interval ends at s_{i+1}
            assert ref.y[1][-1] == pytest.approx(np.sqrt(x[i + 1]), abs=1e-7)


@pytest.mark.core
@pytest.mark.parametrize("beta", [0.3, 2.0])
def test_one_row_with_a_speed_term_reaches_the_closed_form_optimum_to_second_order(beta):
    """|u + beta x| <= 1 on s in [0, L], rest to rest: the optimum accelerates along x = (1 - exp(-2 beta s)) /
    beta and brakes along x = (exp(2 beta (L - s)) - 1) / beta. The re-timed profile is within a small multiple of
    ds^2 of it (toppra's constant u: first order), keeps the row at both ends of every interval, and its duration
    is the exact one to second order (from either side: between grid points the row is met to second order)."""
    L = 1.0

    def exact(s):
        return np.minimum((1.0 - np.exp(-2 * beta * s)) / beta, (np.exp(2 * beta * (L - s)) - 1.0) / beta)
    errors, toppra_errors = [], []
    for n in (101, 201):
        s = np.linspace(0.0, L, n)
        ones, zeros = np.ones((n, 1)), np.zeros((n, 1))
        args = (s, np.full(n, 1e4), ones, beta * ones, zeros, np.ones(1))
        profile = linear_profile(*args, (zeros, np.ones(1)))
        assert profile is not None and not profile.constant.any()
        ref = exact(s)
        errors.append(np.max(np.abs(profile.x - ref)) / ref.max())
        toppra_errors.append(np.max(np.abs(time_optimal_speed(*args) ** 2 - ref)) / ref.max())
        for u, xs in ((profile.u0, profile.x[:-1]), (profile.u1, profile.x[1:])):
            assert np.all(np.abs(u + beta * xs) <= 1.0 + 1e-9)
        assert np.allclose(np.diff(profile.x), np.diff(s) * (profile.u0 + profile.u1), atol=1e-12)
    assert errors[1] < 1e-4 and errors[1] < 0.1 * toppra_errors[1]
    assert errors[1] < 0.35 * errors[0]                          # second order: halving ds gives about 1/4
    # the exact duration: the switch where both curves meet, exp(-2 beta s*) = 2 / (1 + exp(2 beta L)); then
    # dv/dt = 1 - beta v^2 up to v* (atanh) and dv/dt = -1 - beta v^2 down to rest (atan)
    x_star = (1.0 - 2.0 / (1.0 + np.exp(2 * beta * L))) / beta
    k = np.sqrt(beta * x_star)
    duration = (np.arctanh(k) + np.arctan(k)) / np.sqrt(beta)
    timing = linear_timing(s, np.sqrt(profile.x), profile.u0, profile.u1)
    assert timing.duration == pytest.approx(duration, rel=1e-4)
