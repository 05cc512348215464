"""Machining timing and blends (issue 28): every drive's velocity, acceleration and jerk within its limit by the
issue's judgement (finite differences of the reported samples at the output rate, computed here) on both shipped
programs at two rates and on seeded random programs; the dense programs at their feed; the blends added up stay
within the tolerances (distances computed here); a lone blend is the quintic Bezier of the first version (built
here from its control points); the checked samples' spacing; a run that still exceeds a limit is slowed whole."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from upu5dof_ros.config import load_settings
from upu5dof_ros.core.clearance import check_for
from upu5dof_ros.core.machining import plan as machining_plan
from upu5dof_ros.core.machining.path import machining_path
from upu5dof_ros.core.machining.plan import MachiningRefusedError, checked_samples, plan_program
from upu5dof_ros.core.machining.program import read_apt, read_program

ROOT = Path(__file__).resolve().parents[1]
PROGRAMS = {name: ROOT / "docs" / "programs" / f"{name}.apt" for name in ("cone_frustum", "freeform_finish")}


@pytest.fixture(scope="module")
def settings():
    return load_settings()


def _plan(settings, program, rate=1000.0, **kw):
    b = settings.bodies
    return plan_program(settings.geometry, settings.limits, settings.actuator_limits, settings.mass, b.tool,
                        b.workpiece, program, rate, clearance=check_for(settings), **kw)


@pytest.fixture(scope="module")
def shipped(settings):
    """Both shipped programs planned at 1 kHz (the default plan.rate) and at 250 Hz."""
    out = {}
    for name, path in PROGRAMS.items():
        program = read_program(path)
        for rate in (1000.0, 250.0):
            out[name, rate] = (program, _plan(settings, program, rate))
    return out


def _assert_within_limits(settings, plan):
    """The issue's judgement, written here: the jerk from differences of the reported accelerations over the
    output intervals, the acceleration from those of the velocities, the velocity from those of the actuators,
    and the reported values themselves."""
    smp, lim = plan.samples, settings.actuator_limits
    dt = np.diff(smp.t)[:, None]
    assert np.all(dt > 0)
    for x, key in ((np.diff(smp.acceleration, axis=0) / dt, "jerk"), (np.diff(smp.velocity, axis=0) / dt,
                                                                      "acceleration"),
                   (np.diff(smp.actuators, axis=0) / dt, "velocity"), (smp.acceleration, "acceleration"),
                   (smp.velocity, "velocity"), (smp.effort[:, :5], "effort")):
        peak = np.max(np.abs(x), axis=0) / lim.array(key)
        assert np.all(peak <= 1.0), (key, peak)
    return np.max(np.abs(np.diff(smp.acceleration, axis=0)) / dt, axis=0) / lim.array("jerk")


@pytest.mark.parametrize("name", sorted(PROGRAMS))
@pytest.mark.parametrize("rate", [1000.0, 250.0])
def test_shipped_programs_within_every_limit_by_the_samples(settings, shipped, name, rate):
    program, plan = shipped[name, rate]
    assert plan.rate == rate and np.allclose(plan.samples.t[:-1], np.arange(len(plan.samples.t) - 1) / rate)
    jerk = _assert_within_limits(settings, plan)
    assert np.max(jerk) > 0.5                     # the jerk limit is what shapes these plans
    assert plan.samples.contour_error.max() <= 1e-5 and plan.samples.axis_error.max() <= 1e-3


def _nearest_polyline_distance(tips, points, neighbours=6):
    """Distance of each tip to the polyline: the segments next to its nearest program points (written here)."""
    from scipy.spatial import cKDTree
    _, near = cKDTree(points).query(tips, k=min(neighbours, len(points)))
    best = np.full(len(tips), np.inf)
    for col in near.T:
        for k in (col - 1, col):
            k = np.clip(k, 0, len(points) - 2)
            a, b = points[k], points[k + 1]
            ab = b - a
            u = np.clip(np.sum((tips - a) * ab, axis=1) / np.maximum(np.sum(ab * ab, axis=1), 1e-300), 0, 1)
            best = np.minimum(best, np.linalg.norm(tips - a - u[:, None] * ab, axis=1))
    return best


def test_the_dense_freeform_pass_runs_at_its_feed_within_the_tolerance(shipped):
    """The first version spent 0.2 % of the 216 s at the feed (blends of half a 1 mm step: each point's turn within
    half a millimetre); blends added up over three steps run 73 % of the time at the feed, in about 97 s against
    79.6 s of length / F, the rest at the 41 sharp corners where the rows turn."""
    program, plan = shipped["freeform_finish", 1000.0]
    smp = plan.samples
    F = 2000e-3 / 60
    dt = np.diff(smp.t, append=smp.t[-1])
    share = np.sum(dt[smp.feed >= 0.99 * F]) / plan.duration
    assert share >= 0.65 and plan.time_at_feed == pytest.approx(np.sum(dt[smp.feed >= 0.99 * F]), rel=1e-9)
    assert plan.duration <= 1.3 * program.length / F
    assert np.all(smp.feed <= F * (1 + 1e-9))
    dist = _nearest_polyline_distance(smp.tool_position, program.points)
    assert dist.max() <= 1e-5 * (1 + 1e-6)
    lone = plan.path.lone_blends()
    assert np.count_nonzero(plan.path.blend_sizes > 0) > 2400 and np.count_nonzero(lone) < 100


def tilted_axis(rng, max_tilt_deg: float) -> tuple:
    """A unit axis tilted from +z by up to max_tilt_deg, in a random direction."""
    tilt, az = math.radians(rng.uniform(0, max_tilt_deg)), rng.uniform(0, 2 * math.pi)
    return math.sin(tilt) * math.cos(az), math.sin(tilt) * math.sin(az), math.cos(tilt)


def goto(p, axis) -> str:
    return "GOTO/" + ",".join(f"{x:.4f}" for x in (*p, *axis))


def _random_program(rng, n):
    """A random walk of the tip about (100, 0, 0) mm in the part frame, the axis tilted up to 12 deg, with feed
    moves (300-6000 mm/min) and a few rapids, some gentle and some sharp turns."""
    lines, p, heading = ["UNITS/MM"], np.array([100.0, 0.0, 0.0]), rng.uniform(0, 2 * math.pi)
    for k in range(n):
        heading += rng.choice([rng.normal(0, 0.05), rng.uniform(-2.5, 2.5)], p=[0.7, 0.3])
        step = rng.choice([rng.uniform(0.5, 2.0), rng.uniform(2.0, 15.0)])
        p = p + step * np.array([math.cos(heading), math.sin(heading), rng.normal(0, 0.1)])
        p = np.clip(p, [60, -40, -10], [140, 40, 10])
        n_ = tilted_axis(rng, 12.0)
        lines.append("RAPID" if rng.random() < 0.1 else f"FEDRAT/{rng.uniform(300, 6000):.0f}")
        lines.append(goto(p, n_))
    return "\n".join(lines) + "\n"


def test_seeded_random_programs_within_every_limit_by_the_samples(settings):
    rng = np.random.default_rng(2028)
    planned = 0
    for trial in range(8):
        program = read_apt(_random_program(rng, int(rng.integers(8, 40))), f"random{trial}.apt")
        try:
            plan = _plan(settings, program, rate=float(rng.choice([1000.0, 400.0])))
        except MachiningRefusedError:
            continue                              # a random walk may leave the reach: the refusals are tested
        planned += 1
        _assert_within_limits(settings, plan)
        dist = _nearest_polyline_distance(plan.samples.tool_position, program.points, neighbours=len(program))
        assert dist.max() <= 1e-5 * (1 + 1e-6)
    assert planned >= 5


def _bezier(ctrl, u):
    return sum(math.comb(5, i) * u[:, None] ** i * (1 - u[:, None]) ** (5 - i) * ctrl[i] for i in range(6))


def _turn(a, b, x):
    """The unit vector a turned toward b by the fraction x of their angle (Rodrigues, written here)."""
    w = np.cross(a, b)
    w /= np.linalg.norm(w)
    th = math.atan2(np.linalg.norm(np.cross(a, b)), a @ b) * x
    return a * np.cos(th)[:, None] + np.cross(w, a) * np.sin(th)[:, None] + w * (w @ a) * (1 - np.cos(th))[:, None]


def _slerp(a, b, x):
    """Rows of unit a turned toward unit b by the fractions x of their angles (written here)."""
    th = np.arccos(np.clip(np.sum(a * b, axis=1), -1, 1))
    sn = np.sin(th)
    small = sn < 1e-12
    wa = np.where(small, 1 - x, np.sin((1 - x) * th) / np.where(small, 1, sn))
    wb = np.where(small, x, np.sin(x * th) / np.where(small, 1, sn))
    return wa[:, None] * a + wb[:, None] * b


def test_a_lone_blend_is_the_quintic_bezier_and_its_axis_the_smoothstep_of_the_two_circles():
    """Two 20 mm moves with a 60 deg turn: the blend alone, at tolerance / dev1 (here about 33 um), is the quintic
    Bezier with control points at h, 3h/5, h/5 on either side of the corner, and its axis (1 - S) n_in + S n_out
    normalised, S the quintic smoothstep and n_in, n_out the moves' great circles continued."""
    t = math.radians(60.0)
    n1, n2 = np.array([0.1, 0.0, 1.0]), np.array([0.1, 0.05, 1.0])
    n1, n2 = n1 / np.linalg.norm(n1), n2 / np.linalg.norm(n2)
    text = ("UNITS/MM\nFEDRAT/1000\nGOTO/100,0,0,0,0,1\n" + "GOTO/120,0,0,{:.9f},{:.9f},{:.9f}\n".format(*n1)
            + "GOTO/{:.6f},{:.6f},0,{:.9f},{:.9f},{:.9f}\n".format(120 + 20 * math.cos(t), 20 * math.sin(t), *n2))
    program = read_apt(text, "corner.apt")
    path = machining_path(program, tolerance=1e-5, angle_tolerance=1.0)
    h = path.blend_sizes[1]
    assert path.lone_blends()[1] and 1e-5 < h < 1e-4
    corner = program.points[1]
    t1, t2 = np.array([1.0, 0, 0]), np.array([math.cos(t), math.sin(t), 0.0])
    ctrl = [corner + h * o * (t1 if o < 0 else t2) for o in (-1.0, -0.6, -0.2, 0.2, 0.6, 1.0)]
    u = np.linspace(0.0, 1.0, 41)
    s = path.point_s[1] + h * (2 * u - 1)
    tips, axes = path.evaluate(s, path.piece_at(s))
    np.testing.assert_allclose(tips, _bezier(ctrl, u), atol=1e-13)
    L0, L1 = 0.02, 0.02
    n_in = _turn(program.axes[0], program.axes[1], (s - 0.0) / L0)            # move 0's circle, continued
    n_out = _turn(program.axes[1], program.axes[2], (s - path.point_s[1]) / L1)
    S = u**3 * (10 - 15 * u + 6 * u**2)
    m = (1 - S)[:, None] * n_in + S[:, None] * n_out
    np.testing.assert_allclose(axes, m / np.linalg.norm(m, axis=1)[:, None], atol=1e-12)
    # its deviation: FILL of the tolerance at the middle, measured here against the two moves
    d = np.minimum(np.linalg.norm(np.cross(tips - corner, t1), axis=1), np.linalg.norm(np.cross(tips - corner, t2),
                                                                                            axis=1))
    assert 0.98e-5 <= d.max() <= 1e-5


def test_blends_added_up_stay_within_the_tolerances_and_never_cross_a_stop():
    """A dense gentle curve (0.8 mm steps on a 60 mm radius, the axis tilting) with a reversal in the middle: the
    blends overlap (wider than half a step) but the path stays within 10 um of the polyline and 1 mrad of the
    programmed axis (both measured here on 20 000 points), and it is the polyline itself at the reversal."""
    lines = ["UNITS/MM", "FEDRAT/3000"]
    pts = []
    for k in range(61):
        phi = k * 0.8 / 60.0
        pts.append((100 + 60 * math.sin(phi) - 25, 60 * (1 - math.cos(phi)) - 20, 0.0, 0.08 * math.sin(2 * phi)))
    pts += pts[-2::-1][:30]                                          # back along the same points: a reversal
    for x, y, z, tilt in pts:
        lines.append(f"GOTO/{x:.5f},{y:.5f},{z:.5f},{math.sin(tilt):.8f},0,{math.cos(tilt):.8f}")
    program = read_apt("\n".join(lines) + "\n", "gentle.apt")
    path = machining_path(program, tolerance=1e-5, angle_tolerance=1e-3)
    seg = np.diff(path.point_s)
    assert np.count_nonzero(path.blend_sizes[1:-1] > 0.6 * np.minimum(seg[:-1], seg[1:])) > 50
    assert len(path.stops) == 3 and path.blend_sizes[60] == 0.0
    s = np.linspace(0.0, path.length, 20000)
    tips, axes = path.evaluate(s, path.piece_at(s))
    dist = _nearest_polyline_distance(tips, program.points)
    assert dist.max() <= 1e-5
    # the axis against the programmed one at the nearest point of the nearest move (slerp, written here)
    P, N = program.points, program.axes
    k = np.clip(np.searchsorted(path.point_s, s, side="right") - 1, 0, len(P) - 2)
    best_d, worst = np.full(len(s), np.inf), np.zeros(len(s))
    for kk in (k - 1, k, k + 1):
        kk = np.clip(kk, 0, len(P) - 2)
        ab = P[kk + 1] - P[kk]
        u = np.clip(np.sum((tips - P[kk]) * ab, axis=1) / np.sum(ab * ab, axis=1), 0, 1)
        d = np.linalg.norm(tips - P[kk] - u[:, None] * ab, axis=1)
        ang = np.arccos(np.clip(np.sum(_slerp(N[kk], N[kk + 1], u) * axes, axis=1), -1, 1))
        worst, best_d = np.where(d < best_d, ang, worst), np.minimum(d, best_d)
    assert np.max(worst) <= 1e-3
    stop = np.array([path.point_s[60]])
    np.testing.assert_allclose(path.evaluate(stop, path.piece_at(stop))[0][0], P[60], atol=1e-15)
    k = np.flatnonzero(path.blend_sizes > 0)                # every blend within its run: none reaches the stop
    assert np.all((path.point_s[k] + path.blend_sizes[k] <= stop[0] + 1e-15) | (path.point_s[k] > stop[0]))
    assert np.all(path.point_s[k] - path.blend_sizes[k] >= np.where(path.point_s[k] > stop[0], stop[0], 0.0))


def test_checked_samples_are_at_most_the_step_apart_where_the_samples_are_closer():
    rng = np.random.default_rng(3)
    for _ in range(20):
        s = np.cumsum(np.abs(rng.normal(0, 1, 500)) * rng.choice([1e-6, 3e-5, 4e-4], 500))
        k = checked_samples(s, 2e-4)
        assert k[0] == 0 and k[-1] == len(s) - 1 and np.all(np.diff(k) > 0)
        gaps = np.diff(s[k])
        single = np.diff(k) == 1                     # consecutive samples farther apart: both are checked
        assert np.all(gaps[~single] <= 2e-4 + 1e-15)


RAPIDS = ("UNITS/MM\nRAPID\nGOTO/100,-120,0,0,0,1\nRAPID\nGOTO/100,120,0,0,0,1\nRAPID\nGOTO/100,-120,0,0,0,1\n"
          "RAPID\nGOTO/40,0,-30,0,0,1\nRAPID\nGOTO/160,0,30,0,0,1\n")


def test_a_run_that_still_exceeds_a_limit_is_slowed_whole(settings, monkeypatch):
    """Rapids (no feed cap: the drives set the speed) timed at 115 % of the limits with no round to correct it:
    that plan exceeds the limits; slowed run by run, every sample is within them by the judgement, in a longer
    cycle."""
    program = read_apt(RAPIDS, "rapids.apt")
    monkeypatch.setattr(machining_plan, "PLAN_MARGIN", 1.15)
    monkeypatch.setattr(machining_plan, "ROUNDS", 1)
    slowed = _plan(settings, program)
    _assert_within_limits(settings, slowed)
    monkeypatch.setattr(machining_plan, "_slowed", lambda *a: (a[10], a[13]))       # as timed: (duration, samples)
    raw = _plan(settings, program)
    with pytest.raises(AssertionError):
        _assert_within_limits(settings, raw)
    assert raw.duration < slowed.duration < 1.2 * raw.duration
