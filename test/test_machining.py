"""5-axis machining (issue 28): the blended path within the tolerance, the feed and every drive limit from finite
differences of the samples, exact stop against blending, the refusals with their program lines, and the CLI's
functions (upu5dof_ros.cli_machine). Expected values are computed here independently: the polyline distance from
the tip of the tool FK of the reported actuators, the limits from differences of the samples."""
from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from upu5dof_ros.cli_machine import add_machine_parser, machine_command, print_machine_table
from upu5dof_ros.config import load_settings
from upu5dof_ros.core.clearance import check_for
from upu5dof_ros.core.machining.joints import tool_inverse_batch
from upu5dof_ros.core.machining.plan import MachiningRefusedError, plan_program
from upu5dof_ros.core.machining.program import ProgramError, read_apt, read_program
from upu5dof_ros.core.forward import forward_displacement
from upu5dof_ros.core.tool_kinematics import ToolPoseError, tool_inverse, tool_pose

ROOT = Path(__file__).resolve().parents[1]
CONE = ROOT / "docs" / "programs" / "cone_frustum.apt"
#: Finite differences of the samples against the limits: the plan judges its own samples this way and corrects
#: any excess (core.machining.plan), so none is allowed here.
SLACK = 1.0


@pytest.fixture(scope="module")
def settings():
    return load_settings()


def _plan(settings, program, **kw):
    b = settings.bodies
    return plan_program(settings.geometry, settings.limits, settings.actuator_limits, settings.mass, b.tool,
                        b.workpiece, program, kw.pop("rate", 1000.0), clearance=check_for(settings), **kw)


def _polyline_distance(tips, points):
    """The distance of each tip to the polyline (every segment), written here (no planner code)."""
    a, b = points[:-1], points[1:]
    best = np.full(len(tips), np.inf)
    for k in range(len(a)):
        ab = b[k] - a[k]
        den = float(ab @ ab)
        u = np.zeros(len(tips)) if den == 0 else np.clip((tips - a[k]) @ ab / den, 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(tips - a[k] - u[:, None] * ab, axis=1))
    return best


@pytest.fixture(scope="module")
def cone(settings):
    program = read_program(CONE)
    return program, _plan(settings, program)


def test_batch_tool_ik_matches_tool_inverse(settings):
    rng = np.random.default_rng(28)
    b = settings.bodies
    tips = np.column_stack([rng.uniform(-0.2, 0.2, 300), rng.uniform(-0.2, 0.2, 300), rng.uniform(-0.05, 0.05, 300)])
    axes = rng.normal(size=(300, 3)) * 0.4 + [0, 0, 1]
    axes /= np.linalg.norm(axes, axis=1)[:, None]
    q, ok = tool_inverse_batch(settings.geometry, b.tool, tips, axes, b.workpiece)
    for i in range(300):
        try:
            expected = tool_inverse(settings.geometry, b.tool, tips[i], axes[i], b.workpiece)
        except ToolPoseError:
            assert not ok[i]
            continue
        assert ok[i]
        np.testing.assert_allclose(q[i], expected, atol=1e-12)


def test_cone_frustum_within_tolerance_from_fk_of_reported_actuators(settings, cone):
    program, plan = cone
    smp, b = plan.samples, settings.bodies
    R, o = b.workpiece.rotation, np.asarray(b.workpiece.position)
    tips, axes = [], []
    for k in range(len(smp.t)):
        modes = forward_displacement(settings.geometry, smp.actuators[k]).solutions(upright_only=False)
        m = min((m for m in modes if abs(m[1]) < 1.5), key=lambda m: float(np.abs(m - smp.q[k]).max()))
        tip, axis = tool_pose(settings.geometry, b.tool, m)
        tips.append((tip - o) @ R)
        axes.append(axis @ R)
    tips, axes = np.array(tips), np.array(axes)
    dist = _polyline_distance(tips, program.points)
    assert dist.max() <= 1e-5 * (1 + 1e-6)
    np.testing.assert_allclose(tips, smp.tool_position, atol=1e-9)
    # the axis: within the angle tolerance of the nearest programmed axis (the points' axes, interpolated)
    assert plan.samples.axis_error.max() <= 1e-3
    assert plan.samples.contour_error.max() == pytest.approx(dist.max(), abs=1e-9)


def test_cone_frustum_feed_and_every_limit_from_finite_differences(settings, cone):
    program, plan = cone
    smp, lim = plan.samples, settings.actuator_limits
    dt = np.diff(smp.t)[:, None]
    assert np.all(dt > 0) and np.allclose(smp.t[:-1], np.arange(len(smp.t) - 1) / 1000.0)
    vel = np.diff(smp.actuators, axis=0) / dt
    acc = np.diff(smp.velocity, axis=0) / dt
    jerk = np.diff(smp.acceleration, axis=0) / dt
    for x, key in ((vel, "velocity"), (acc, "acceleration"), (jerk, "jerk")):
        assert np.all(np.abs(x) <= lim.array(key) * SLACK), key
    for x, key in ((smp.velocity, "velocity"), (smp.acceleration, "acceleration")):
        assert np.all(np.abs(x) <= lim.array(key)), key
    assert np.all(np.abs(smp.effort[:, :5]) <= lim.array("effort"))
    # the feed: the tip's speed from its positions, never above FEDRAT (1000 mm/min)
    speed = np.linalg.norm(np.diff(smp.tool_position, axis=0), axis=1) / dt[:, 0]
    assert np.flatnonzero(program.rapid).tolist() == [0]          # every move is a feed move
    assert np.all(speed <= 1000e-3 / 60 * (1 + 1e-6))
    assert np.all(smp.feed <= 1000e-3 / 60 * (1 + 1e-6))
    # near the optimum: the cycle is within 10 % of length / feed
    assert plan.duration <= 1.1 * program.length / (1000e-3 / 60) + 1.0
    assert set(smp.limit) <= {"feed", "corner", "stop", "effort"} | {f"{k} {d}" for k in ("velocity",
                                                                                             "acceleration", "jerk",
                                                                                             "effort")
                                                                     for d in ("r1", "r2", "r3", "alpha", "lambda")}


def _dense(n=150, step=1.0, feed=2000):
    """A dense gently curved program in mm: a 1 mm step arc of radius 200 mm, the axis tilting along it."""
    lines = ["UNITS/MM", f"FEDRAT/{feed},MMPM"]
    for k in range(n):
        phi = k * step / 200.0
        x, y = 100.0 + 200.0 * math.sin(phi) - 60.0, 200.0 * (1 - math.cos(phi)) - 30.0
        tilt = 0.1 * math.sin(3 * phi)
        lines.append(f"GOTO/{x:.4f},{y:.4f},0,{math.sin(tilt):.7f},0,{math.cos(tilt):.7f}")
    return "\n".join(lines) + "\n"


def test_exact_stop_is_slower_than_blended_on_a_dense_program(settings):
    program = read_apt(_dense(), "dense.apt")
    blended = _plan(settings, program)
    stopped = _plan(settings, program, exact_stop=True)
    assert stopped.duration > 2.0 * blended.duration
    assert stopped.samples.contour_error.max() <= 1e-9
    assert blended.samples.contour_error.max() <= 1e-5
    jerk = np.diff(blended.samples.acceleration, axis=0) / np.diff(blended.samples.t)[:, None]
    assert np.all(np.abs(jerk) <= settings.actuator_limits.array("jerk") * SLACK)
    nojerk = _plan(settings, program, jerk_limit=False)
    assert nojerk.duration <= blended.duration * 1.05


def test_refused_point_outside_the_reach_names_its_line(settings):
    text = "UNITS/MM\nFEDRAT/1000\nGOTO/100,0,0,0,0,1\n$$ far away\nGOTO/100,0,-900,0,0,1\n"
    with pytest.raises(MachiningRefusedError, match=r"^far\.apt:5: .*") as info:
        _plan(settings, read_apt(text, "far.apt"))
    assert info.value.line == 5


def test_refused_axis_beyond_the_angle_limits_names_its_line(settings):
    t = math.radians(50.0)
    text = ("UNITS/MM\nFEDRAT/1000\nGOTO/100,0,0,0,0,1\nGOTO/101,0,0\n"
            f"GOTO/102,0,0,{math.sin(t):.6f},0,{math.cos(t):.6f}\n")
    with pytest.raises(MachiningRefusedError, match=r"tilt\.apt:5: .*(beta|lambda|alpha)") as info:
        _plan(settings, read_apt(text, "tilt.apt"))
    assert info.value.line == 5


def test_refused_collision_with_a_fat_spindle_names_its_line_and_the_pair(settings):
    fat = dataclasses.replace(settings, bodies=dataclasses.replace(settings.bodies, spindle_radius=0.32))
    clear = "GOTO/80,0,0,0,0,1\nGOTO/90,0,0,0,0,1\n"          # 6.5 mm between r1_rod and the fat spindle
    _plan(fat, read_apt("UNITS/MM\nFEDRAT/1000\n" + clear, "ok.apt"))
    text = "UNITS/MM\nFEDRAT/1000\n" + clear + "GOTO/90,0,0,0.450035,0,0.892995\n"   # tilting: -11 mm
    with pytest.raises(MachiningRefusedError, match=r"^fat\.apt:5: .*spindle") as info:
        _plan(fat, read_apt(text, "fat.apt"))
    assert "r1_rod" in str(info.value)


def test_cli_functions_report_and_bad_lines(settings, tmp_path, capsys):
    parser = argparse.ArgumentParser()
    add_machine_parser(parser.add_subparsers(dest="command"))
    prog = tmp_path / "dense.apt"
    prog.write_text(_dense(60))
    args = parser.parse_args(["machine", str(prog), "--rate", "500", "--wrench", "10", "0", "-50", "0", "0", "0",
                              "--plot", str(tmp_path / "m.png")])
    report = machine_command(args, settings)
    smp = report["samples"]
    assert report["points"] == 60 and report["rate"] == 500.0
    assert report["length"] == pytest.approx(59 * 1e-3, rel=1e-3)
    assert smp["t"][-1] == report["duration"] and len(smp["limit"]) == len(smp["t"])
    for key, width in (("q", 5), ("actuators", 5), ("velocity", 5), ("acceleration", 5), ("effort", 6),
                       ("tool_position", 3), ("tool_axis", 3)):
        assert np.asarray(smp[key]).shape == (len(smp["t"]), width)
    assert len(report["peak_jerk"]) == 5 and (tmp_path / "m.png").stat().st_size > 0
    print_machine_table(report)
    out = capsys.readouterr().out
    assert "cycle time" in out and "limited by" in out
    bad = tmp_path / "bad.apt"
    bad.write_text("UNITS/MM\nFEDRAT/1000\nGOTO/0,0,0,0,0,0\n")
    with pytest.raises(ProgramError, match=r"bad\.apt:3: .*zero"):
        machine_command(parser.parse_args(["machine", str(bad)]), settings)
    with pytest.raises(ProgramError, match="rate"):
        machine_command(parser.parse_args(["machine", str(prog), "--rate", "0"]), settings)


def test_the_tip_deflection_under_the_wrench_is_the_stiffness_of_each_pose(settings, tmp_path):
    """upu5dof machine --wrench reports the largest tip deflection along the program (issue 30): against
    core.stiffness.stiffness of single poses (not the batch the command uses) under the wrench turned from the part
    frame into the base frame by hand (the default part frame: half a turn about x, (x, y, z) -> (x, -y, -z)); a
    deflection beyond the tolerance is warned about; none without a wrench."""
    from upu5dof_ros.core.stiffness import stiffness
    parser = argparse.ArgumentParser()
    add_machine_parser(parser.add_subparsers(dest="command"))
    prog = tmp_path / "dense.apt"
    prog.write_text(_dense(30))
    F_part = np.array([200.0, -100.0, -500.0, 0.0, 0.0, 5.0])
    report = machine_command(parser.parse_args(["machine", str(prog), "--rate", "200", "--wrench",
                                                *map(str, F_part)]), settings)
    assert np.allclose(settings.bodies.workpiece.rotation, np.diag([1.0, -1.0, -1.0]))
    W = F_part * [1, -1, -1, 1, -1, -1]
    q = np.asarray(report["samples"]["q"])
    direct = [np.linalg.norm(stiffness(settings.geometry, settings.stiffness, settings.bodies.tool, qk, W,
                                       mass=settings.mass).deflection[:3]) for qk in q]
    assert report["max_deflection"] == pytest.approx(max(direct), rel=1e-9)
    assert ("beyond the contour tolerance" in " ".join(report["warnings"])) == (max(direct) > 1e-5)
    quiet = machine_command(parser.parse_args(["machine", str(prog), "--rate", "200"]), settings)
    assert quiet["max_deflection"] is None and quiet["max_deflection_rotation"] is None
