"""The time-optimal planner (core.planning, `upu5dof plan`) against independent oracles: the closed-form trapezoid,
finite differences of independently computed leg lengths, scipy's spline, the energy model's power balance, the
bang-bang certificate and grid convergence; and every bad input."""
import json
from pathlib import Path

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from energy_oracle import energy
from helpers import derivative, independent_actuators, pose_elementary

from upu5dof_ros.cli import main
from upu5dof_ros.config import read_parameter_file, settings_from_values
from upu5dof_ros.core.actuator_limits import ActuatorLimits
from upu5dof_ros.core.dynamics import inverse_dynamics
from upu5dof_ros.core.errors import ConfigError, NonFiniteInputError, PathRefusedError
from upu5dof_ros.core.planning.coefficients import path_coefficients
from upu5dof_ros.core.planning.path import spline_path
from upu5dof_ros.core.planning.plan import plan_path
from upu5dof_ros.core.rates import accel_from_rates, twist_from_rates
from upu5dof_ros.core.trajectories import PAPER_WRENCH

#: The pure-core tests, run again with the kernels interpreted (UPU5DOF_JIT=0); the 4x-grid and CLI tests are not
#: marked (each takes seconds there).
core = pytest.mark.core

ROOT = Path(__file__).resolve().parent.parent
#: The example's mass model with the default table's drives (sized for the paper's load; the example file's own
#: drives are those of its light machine, for the simulator).
SETTINGS = settings_from_values({k: v for k, v in read_parameter_file(
    ROOT / "msg_config" / "upu5dof_dynamics_example.yaml").items() if not k.startswith("limits.actuator_")})
G, LIM, MASS = SETTINGS.geometry, SETTINGS.limits, SETTINGS.mass
HOME = np.array([0.15, 0.0, 0.2, 0.0, 1.1])
WAYPOINTS = np.array([[0.15, 0.0, 0.2, 0.0, 1.1], [0.25, 0.05, 0.1, 0.05, 1.15], [0.1, -0.1, 0.3, 0.02, 1.12],
                      [0.2, 0.1, 0.25, -0.05, 1.12]])
#: Limits under which velocity, acceleration and effort all bind somewhere along WAYPOINTS (no external load).
MIXED = ActuatorLimits(velocity=[0.2, 0.2, 0.2, 0.5, 0.5], acceleration=[3.0, 3.0, 3.0, 6.0, 6.0],
                       effort=[700.0, 300.0, 700.0, 150.0, 400.0], jerk=[10.0] * 5)
BIG = 1e9
TOL = 1e-3                                   # the issue's factor 1 + 1e-3 on every limit


def limit_ratios(samples, limits):
    """(k, 15) |velocity|, |acceleration|, |effort[:5]| over their limits."""
    return np.hstack([np.abs(samples.velocity) / limits.array("velocity"),
                      np.abs(samples.acceleration) / limits.array("acceleration"),
                      np.abs(samples.effort[:, :5]) / limits.array("effort")])


def q_at(plan, t):
    """The plan's pose at one time t: its path at its s(t) (what sample_at reports as q, without the IK)."""
    return plan.path.q(plan.timing.state(np.atleast_1d(float(t)))[0])[0]


@pytest.fixture(scope="module")
def mixed_plan():
    return plan_path(G, LIM, MIXED, MASS, WAYPOINTS)


@core
@pytest.mark.parametrize("start, distance", [(0.05, 0.3), (0.4, -0.25), (0.1, 0.05)])
def test_a_line_along_alpha_takes_the_closed_form_trapezoid_or_triangle(start, distance):
    v, a = 0.5, 2.0
    limits = ActuatorLimits(velocity=[BIG, BIG, BIG, v, BIG], acceleration=[BIG, BIG, BIG, a, BIG],
                            effort=[BIG] * 5, jerk=[BIG] * 5)
    q0 = np.array([start, 0.0, 0.2, 0.0, 1.1])                  # legs stay within the stroke for each distance
    plan = plan_path(G, LIM, limits, MASS, [q0, q0 + [distance, 0, 0, 0, 0]])
    d = abs(distance)
    exact = d / v + v / a if d >= v * v / a else 2.0 * np.sqrt(d / a)
    assert d >= v * v / a or distance == 0.05                  # both shapes are covered
    assert plan.duration == pytest.approx(exact, rel=0.01)
    assert plan.duration >= exact * (1 - 1e-9)                  # never faster than the optimum


@core
def test_coefficients_are_the_derivatives_of_independent_leg_lengths():
    path = spline_path(WAYPOINTS)
    s = np.linspace(0.05, 2.95, 7)
    co = path_coefficients(G, MASS, path, s)
    act = lambda x: independent_actuators(G, path.q(x))        # noqa: E731
    assert np.allclose(co.actuators, act(s), atol=1e-12)
    for i, si in enumerate(s):
        assert np.allclose(co.A[i], derivative(act, si, 1e-3), atol=1e-8)
        assert np.allclose(co.B[i], derivative(act, si, 1e-3, order=2), atol=1e-6)


@core
def test_every_sample_is_within_every_limit_recomputed_from_ik_and_finite_differences(mixed_plan):
    smp = mixed_plan.sample(1000.0)
    assert np.all(limit_ratios(smp, MIXED) <= 1 + TOL)
    knots, h = mixed_plan.timing.t, 2e-5
    inner = np.array([t for t in smp.t[1:-1] if np.min(np.abs(knots - t)) > 5 * h])   # s_ddot is smooth here
    assert len(inner) > 0.3 * len(smp.t)
    q_of = lambda t: q_at(mixed_plan, t)                                              # noqa: E731
    for t in inner[::17]:
        k = int(np.flatnonzero(smp.t == t)[0])
        vel = derivative(lambda x: independent_actuators(G, q_of(x)), t, h)
        acc = derivative(lambda x: independent_actuators(G, q_of(x)), t, h, order=2)
        assert np.allclose(smp.actuators[k], independent_actuators(G, smp.q[k]), atol=1e-12)
        assert np.allclose(smp.velocity[k], vel, atol=1e-7)
        assert np.allclose(smp.acceleration[k], acc, atol=2e-4 * MIXED.acceleration[0])
        qd, qdd = derivative(q_of, t, h), derivative(q_of, t, h, order=2)
        eff = inverse_dynamics(G, MASS, smp.q[k], twist_from_rates(G, smp.q[k], qd),
                               accel_from_rates(G, smp.q[k], qd, qdd), tolerance=1e-5).total
        assert np.allclose(smp.effort[k], eff, rtol=1e-4, atol=1e-3 * np.max(MIXED.effort))
        assert np.all(np.abs(vel) <= MIXED.array("velocity") * (1 + TOL))
        assert np.all(np.abs(acc) <= MIXED.array("acceleration") * (1 + TOL))
        assert np.all(np.abs(eff[:5]) <= MIXED.array("effort") * (1 + TOL))


@core
def test_poses_lie_on_scipys_not_a_knot_spline_and_rest_at_both_ends(mixed_plan):
    smp = mixed_plan.sample(500.0)
    spline = CubicSpline(np.arange(len(WAYPOINTS)), WAYPOINTS)        # scipy's default: not-a-knot
    assert np.all(np.diff(smp.s) >= 0) and smp.s[0] == 0.0 and smp.s[-1] == pytest.approx(len(WAYPOINTS) - 1)
    assert np.allclose(smp.q, spline(smp.s), atol=1e-12)
    assert np.allclose(smp.q[0], WAYPOINTS[0]) and np.allclose(smp.q[-1], WAYPOINTS[-1])
    assert np.allclose(smp.velocity[[0, -1]], 0.0, atol=1e-12)


@core
def test_two_waypoints_give_the_straight_line():
    end = HOME + [0.1, 0.05, -0.1, 0.03, 0.04]
    smp = plan_path(G, LIM, SETTINGS.actuator_limits, MASS, [HOME, end]).sample(200.0)
    u = (smp.q - HOME) / (end - HOME)                                # the same fraction on every coordinate
    assert np.allclose(u, u[:, :1], atol=1e-12)


@core
def test_reported_efforts_satisfy_the_power_balance_of_the_energy_model():
    limits = ActuatorLimits(MIXED.velocity, MIXED.acceleration, [BIG] * 5, MIXED.jerk)
    plan = plan_path(G, LIM, limits, MASS, WAYPOINTS[:3], PAPER_WRENCH / 200, grid_per_segment=10)
    q_of = lambda t: q_at(plan, t)                                   # noqa: E731
    t_mid = 0.5 * (plan.timing.t[1:] + plan.timing.t[:-1])
    long = t_mid[np.diff(plan.timing.t) > 0.02][::3]                  # room for the difference stencils
    assert len(long) >= 3
    for t in long:
        smp = plan.sample_at([t])
        v_o = derivative(lambda x: pose_elementary(G, q_of(x))[0], t, 1e-4)
        Rd = derivative(lambda x: pose_elementary(G, q_of(x))[1], t, 1e-4)
        W = Rd @ pose_elementary(G, q_of(t))[1].T
        omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
        external = PAPER_WRENCH[:3] / 200 @ v_o + PAPER_WRENCH[3:] / 200 @ omega
        dEdt = derivative(lambda x: energy(G, MASS, q_of, x), t, 1e-3)
        power = smp.effort[0, :5] @ smp.velocity[0]
        assert power == pytest.approx(dEdt - external, rel=2e-3, abs=1e-3)


@core
def test_the_motion_is_bang_bang(mixed_plan):
    ratios = limit_ratios(mixed_plan.sample(1000.0), MIXED)
    assert np.mean(ratios.max(axis=1) >= 0.99) > 0.95
    binding = ratios.max(axis=0) >= 0.99
    assert binding[:5].any() and binding[5:10].any() and binding[10:].any()   # each kind of limit binds


def test_four_times_the_grid_changes_the_duration_by_less_than_0_2_percent(mixed_plan):
    fine = plan_path(G, LIM, MIXED, MASS, WAYPOINTS, grid_per_segment=800)
    assert fine.duration <= mixed_plan.duration
    assert mixed_plan.duration == pytest.approx(fine.duration, rel=2e-3)


@core
def test_samples_are_at_k_over_the_rate_and_the_end_and_resampling_keeps_the_plan(mixed_plan):
    a, b = mixed_plan.sample(1000.0), mixed_plan.sample(7.0)
    T = mixed_plan.duration
    assert np.allclose(a.t[:-1], np.arange(int(np.floor(T * 1000)) + 1) / 1000.0, rtol=0, atol=0)
    assert a.t[-1] == T and b.t[-1] == T and np.all(np.diff(b.t) > 0)
    assert np.allclose(np.interp(b.t, a.t, a.q[:, 0]), b.q[:, 0], atol=1e-4)


@core
@pytest.mark.parametrize("waypoints, error, match", [
    ([HOME], PathRefusedError, "at least 2 waypoints"),
    ([HOME, HOME + [0.1, 0, np.nan, 0, 0]], NonFiniteInputError, "waypoint 1 contains NaN"),
    ([HOME, HOME], PathRefusedError, "are equal"),
    ([HOME[:4], HOME[:4]], Exception, r"shape \(N, 5\)"),
    ([[0.1, 0.0, 0.1, 0.0, 1.1], [-0.1, 0.0, -0.1, 0.0, 1.1]], PathRefusedError, "condition number|singular"),
    ([HOME, [0.15, 0.0, -0.62, 0.0, 1.1]], PathRefusedError, r"lambda = -0\.60\d* rad outside"),
])
def test_bad_paths_are_refused_with_the_reason(waypoints, error, match):
    with pytest.raises(error, match=match):
        plan_path(G, LIM, SETTINGS.actuator_limits, MASS, waypoints)


@core
def test_a_path_leaving_the_stroke_between_inside_waypoints_is_refused_where_it_leaves():
    w = np.array([[0.15, 0.0, 0.2, 0.0, 1.08], [0.15, 0.0, 0.2, 0.0, 1.19], [0.15, 0.0, 0.2, 0.0, 1.185],
                  [0.15, 0.0, 0.2, 0.0, 1.08]])
    legs = independent_actuators(G, w)[:, :3]
    assert np.all((legs >= LIM.leg_min) & (legs <= LIM.leg_max))          # every waypoint is inside
    with pytest.raises(PathRefusedError, match="leg r. = .* outside") as info:
        plan_path(G, LIM, SETTINGS.actuator_limits, MASS, w)
    assert 1.0 < info.value.s < 2.0
    top = CubicSpline(np.arange(4), w)(info.value.s)
    assert np.max(independent_actuators(G, top)[:3]) > LIM.leg_max


@core
def test_a_load_beyond_the_effort_limits_is_refused_with_the_drive():
    with pytest.raises(PathRefusedError, match=r"\|Fa.\| = .* above limits.actuator_effort") as info:
        plan_path(G, LIM, MIXED, MASS, WAYPOINTS, PAPER_WRENCH)
    assert info.value.s == 0.0


@core
@pytest.mark.parametrize("name, value", [("limits.actuator_velocity", [0.2, 0.2, -0.2, 0.5, 0.5]),
                                         ("limits.actuator_effort", [0.0] * 5),
                                         ("limits.actuator_acceleration", [1.0] * 4),
                                         ("limits.actuator_jerk", "fast")])
def test_non_positive_or_malformed_limits_are_refused(name, value):
    with pytest.raises(ConfigError, match=f"{name} must be 5 positive finite values"):
        settings_from_values({name: value})
    assert settings_from_values({name: [1e6] * 5}).actuator_limits      # "no limit in practice" is admitted


def run_cli(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def write_path(tmp_path, waypoints, wrench=None):
    f = tmp_path / "path.yaml"
    data = {"waypoints": np.asarray(waypoints).tolist(), **({} if wrench is None else {"wrench": list(wrench)})}
    f.write_text(json.dumps(data))                                  # JSON is YAML
    return f


def test_cli_json_has_the_issues_fields_at_full_precision(tmp_path, capsys):
    f = write_path(tmp_path, WAYPOINTS[:2], PAPER_WRENCH)
    code, out, err = run_cli(capsys, "plan", f, "--json", "--rate", 250)
    assert code == 0, err
    r = json.loads(out)
    assert set(r) == {"duration", "rate", "grid_points", "solve_time_s", "samples"}
    smp = r["samples"]
    assert set(smp) == {"t", "q", "actuators", "velocity", "acceleration", "effort"}
    plan = plan_path(G, LIM, SETTINGS.actuator_limits, SETTINGS.mass, WAYPOINTS[:2], PAPER_WRENCH)
    assert r["rate"] == 250.0 and r["grid_points"] == plan.grid_points and r["duration"] == plan.duration
    assert smp["t"][-1] == r["duration"] and len(smp["t"]) == int(np.floor(r["duration"] * 250)) + 2
    assert np.array(smp["q"]).shape == (len(smp["t"]), 5) and np.array(smp["effort"]).shape == (len(smp["t"]), 6)
    assert np.array_equal(np.array(smp["q"]), plan.sample(250.0).q)            # full double precision


def test_cli_table_and_plot(tmp_path, capsys):
    f = write_path(tmp_path, WAYPOINTS[:2])
    code, out, err = run_cli(capsys, "plan", f, "--plot", tmp_path / "plan.png")
    assert code == 0, err
    assert "duration:" in out.splitlines()[-1] and (tmp_path / "plan.png").stat().st_size > 10_000


@pytest.mark.parametrize("content", [
    "waypoints: [[0.15, 0.0, 0.2, 0.0, 1.1]]\n",
    "waypoints: [[0.15, 0.0, 0.2, 0.0, 1.1], [.nan, 0.0, 0.2, 0.0, 1.1]]\n",
    "waypoints: [[0.1, 0.0, 0.1, 0.0, 1.1], [-0.1, 0.0, -0.1, 0.0, 1.1]]\n",
    "waypoints: [[0.15, 0.0, 0.2, 0.0, 1.08], [0.15, 0.0, 0.2, 0.0, 1.19], [0.15, 0.0, 0.2, 0.0, 1.185], "
    "[0.15, 0.0, 0.2, 0.0, 1.08]]\n",
    "waypoints: [[0.15, 0.0, 0.2], [0.1, 0.0, 0.2]]\n",
    "waypoints: [[a, b, c, d, e], [0.1, 0.0, 0.2, 0.0, 1.1]]\n",
    "waypoints: [[0.15, 0.0, 0.2, 0.0, 1.1], [0.25, 0.0, 0.2, 0.0, 1.1]]\nwrench: [1, 2]\n",
    "just: [a mapping without waypoints]\n",
    "{{{: [not yaml\n",
    "\x00\x01\x02\xff\xfe",
])
def test_cli_bad_input_gives_one_line_and_exit_2(tmp_path, capsys, content):
    f = tmp_path / "path.yaml"
    f.write_bytes(content.encode("latin-1"))
    code, out, err = run_cli(capsys, "plan", f)
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith("upu5dof: error:") and "Traceback" not in err


def test_cli_negative_limits_in_the_config_give_exit_2(tmp_path, capsys):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("/**:\n  ros__parameters:\n    limits:\n      actuator_velocity: [0.2, 0.2, 0.2, -0.5, 0.5]\n")
    code, out, err = run_cli(capsys, "plan", write_path(tmp_path, WAYPOINTS[:2]), "--config", cfg)
    assert code == 2 and "limits.actuator_velocity must be 5 positive" in err and len(err.splitlines()) == 1
    code, out, err = run_cli(capsys, "plan", write_path(tmp_path, WAYPOINTS[:2]), "--rate", -5)
    assert code == 2 and "--rate" in err
