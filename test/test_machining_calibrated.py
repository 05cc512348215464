"""`upu5dof machine` on a calibrated machine (calibration.* set, errors of ~1 mm and ~1 mrad per parameter): the
batch tool IK (core.calibration.tool_batch) is the per-point calibrated tool IK (core.calibration.tool) to
rounding, whatever its start; the plan's reported readings put the calibrated machine's tip (its FK, the mode
nearest the equivalent nominal pose's origin, and the independent true machine of test/machine_truth.py, the tip
t + R tool.offset computed here) within the tolerance of the programmed polyline (distances computed here), where
the nominal plan's readings miss it by about the errors; every limit holds by finite differences of the samples
(test_machining_timing's judgement); a model without errors plans bit for bit as the nominal machine; a point out
of the calibrated reach (nominally inside) is refused with its program line."""
from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from calibration_oracles import conditioned_poses, random_errors, rotation, true_mode, truth_of
from helpers import Rx, Ry, Rz
from test_machining import CONE, _polyline_distance
from test_machining_timing import _assert_within_limits

from upu5dof_ros.cli import build_parser, main
from upu5dof_ros.cli_calibrate import calibrated_file
from upu5dof_ros.cli_machine import machine_command
from upu5dof_ros.config import load_settings
from upu5dof_ros.core.calibration.model import CalibratedModel
from upu5dof_ros.core.calibration.parameters import SIZE
from upu5dof_ros.core.calibration.solver import CalibratedPoseSolver
from upu5dof_ros.core.calibration.tool import TOOL_TOLERANCE, calibrated_tool_inverse
from upu5dof_ros.core.calibration.tool_batch import calibrated_tool_batch
from upu5dof_ros.core.clearance import check_for
from upu5dof_ros.core.constants import POLICY_REJECT
from upu5dof_ros.core.inverse import inverse_displacement
from upu5dof_ros.core.kernels import JIT
from upu5dof_ros.core.machining.joints import tool_inverse_batch
from upu5dof_ros.core.machining.plan import plan_program
from upu5dof_ros.core.machining.program import read_apt, read_program
from upu5dof_ros.core.tool_kinematics import tool_inverse

TOLERANCE = 1e-5
#: A small program (mm, part frame): feed moves with corners and a tilting axis, a rapid back.
SMALL = ("UNITS/MM\nFEDRAT/1500,MMPM\nGOTO/100,0,0,0,0,1\nGOTO/120,10,0\nGOTO/130,-10,2,0.0998334,0,0.9950042\n"
         "GOTO/105,-25,0,0,0.0998334,0.9950042\nRAPID\nGOTO/100,0,0,0,0,1\n")


@pytest.fixture(scope="module")
def machine(tmp_path_factory):
    """(the calibrated parameter file, its model, the nominal settings)."""
    nominal = load_settings()
    model = CalibratedModel(nominal.geometry, random_errors(np.random.default_rng(28), 1e-3, 1e-3))
    folder = tmp_path_factory.mktemp("cal")
    path = folder / "calibrated.yaml"
    path.write_text(yaml.safe_dump(calibrated_file(None, model)))
    assert load_settings(path).calibration is not None
    small = folder / "small.apt"
    small.write_text(SMALL)
    return path, model, nominal, small


def machined(program, config=None):
    """machine_command's report for `upu5dof machine PROGRAM [--config FILE]` (the CLI's own parser)."""
    argv = ["machine", str(program)] + ([] if config is None else ["--config", str(config)])
    return machine_command(build_parser().parse_args(argv), load_settings(config))


@pytest.fixture(scope="module")
def plans(machine):
    path, _, _, small = machine
    return {(name, cal): machined(prog, path if cal else None)
            for name, prog in (("small", small), ("cone", CONE)) for cal in (True, False)}


def nominal_origin(geom, q):
    """The nominal platform origin o = ((E - Yo) tan alpha, Yo, Zo) of poses q (Eq. 4c), written here."""
    return np.column_stack([(geom.E - q[:, 3]) * np.tan(q[:, 0]), q[:, 3], q[:, 4]])


def calibrated_tips(model, tool, part, readings, q):
    """The calibrated machine's tip and axis (part frame) at each reading: its FK, the mode nearest the nominal
    origin of q (the equivalent nominal pose, or any nominal pose near it), the tool in the measured frame."""
    near = nominal_origin(model.geometry, q)
    tips, axes, passive = [], [], []
    d, a = np.asarray(tool.offset), np.asarray(tool.axis)
    R, o = part.rotation, np.asarray(part.position)
    for x, p in zip(readings, near):
        modes = model.forward(x)
        k = modes.nearest(p)
        Rm = rotation(modes.quaternion[k])
        tips.append((modes.position[k] + Rm @ d - o) @ R)
        axes.append(Rm @ a @ R)
        passive.append(modes.passive[k])
    return np.array(tips), np.array(axes), np.array(passive)


def angle(u, v):
    return math.atan2(np.linalg.norm(np.cross(u, v)), float(u @ v))


@pytest.mark.core
def test_the_batch_is_the_per_point_calibrated_tool_ik_to_rounding(machine):
    """Random tips and axes (part frame) near conditioned poses: readings, passive angles, the tip reached and the
    equivalent nominal pose as calibrated_tool_inverse and CalibratedPoseSolver.equivalent give them; the batch in
    reverse order (other warm starts) gives the same to rounding; without errors the nominal closed form."""
    _, model, settings, _ = machine
    tool, part, geom = settings.bodies.tool, settings.bodies.workpiece, settings.geometry
    rng = np.random.default_rng(7)
    n = 200 if JIT else 12
    q = conditioned_poses(rng, n)
    R, o = part.rotation, np.asarray(part.position)
    tips, axes = [], []
    for x in q:                                   # near the nominal tip and axis at x (Eq. 4a written here)
        Rp = Rz(x[0]) @ Rx(x[1]) @ Ry(x[2])
        tip = nominal_origin(geom, x[None])[0] + Rp @ np.asarray(tool.offset) + rng.normal(0, 3e-3, 3)
        axis = Rp @ np.asarray(tool.axis) + rng.normal(0, 0.03, 3)
        tips.append((tip - o) @ R)
        axes.append(axis / np.linalg.norm(axis) @ R)
    tips, axes = np.array(tips), np.array(axes)
    start, ok = tool_inverse_batch(geom, tool, tips, axes, part)
    assert ok.all()
    batch = calibrated_tool_batch(model, tool, tips, axes, start, part)
    assert batch.ok.all() and batch.iterations.max() <= 6
    solver = CalibratedPoseSolver(model, POLICY_REJECT, TOOL_TOLERANCE)
    for i in range(n):
        sol = calibrated_tool_inverse(model, tool, tips[i], axes[i], part=part)
        np.testing.assert_allclose(batch.actuators[i], sol.actuators, atol=1e-12)
        np.testing.assert_allclose(batch.passive[i], sol.passive, atol=1e-12)
        np.testing.assert_allclose(batch.tip[i], sol.position + rotation(sol.quaternion) @ tool.offset, atol=1e-12)
        assert np.linalg.norm(batch.tip[i] - (R @ tips[i] + o)) <= 1e-13
        assert angle(batch.axis[i], R @ axes[i]) <= 1e-13
        np.testing.assert_allclose(batch.q[i], solver.equivalent(sol.position, sol.quaternion).q, atol=1e-10)
    back = calibrated_tool_batch(model, tool, tips[::-1], axes[::-1], start[::-1], part)
    np.testing.assert_allclose(back.actuators[::-1], batch.actuators, rtol=0, atol=2e-15)
    np.testing.assert_allclose(back.tip[::-1], batch.tip, rtol=0, atol=2e-15)
    flat = calibrated_tool_batch(CalibratedModel(geom, np.zeros(SIZE)), tool, tips, axes, start, part)
    np.testing.assert_allclose(flat.q, start, atol=1e-12)
    np.testing.assert_allclose(flat.actuators, inverse_displacement(geom, start, check_legs=False).actuators,
                               atol=1e-12)


@pytest.mark.parametrize("name", ["small", "cone"])
def test_the_calibrated_tip_stays_on_the_program_and_the_nominal_plan_misses(machine, plans, name):
    _, model, settings, small = machine
    program = read_program(small if name == "small" else CONE)
    tool, part = settings.bodies.tool, settings.bodies.workpiece
    report = plans[name, True]
    smp = {k: np.asarray(v) for k, v in report["samples"].items() if k != "limit"}
    tips, axes, passive = calibrated_tips(model, tool, part, smp["actuators"], smp["q"])
    dist = _polyline_distance(tips, program.points)
    assert dist.max() <= TOLERANCE * (1 + 1e-6)
    np.testing.assert_allclose(tips, smp["tool_position"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(axes, smp["tool_axis"], rtol=0, atol=1e-9)
    assert report["max_contour_error"] == pytest.approx(dist.max(), abs=1e-9)
    assert report["max_axis_error"] <= 1e-3
    # the independent true machine at some samples
    truth = truth_of(model)
    R, o = part.rotation, np.asarray(part.position)
    for k in np.linspace(0, len(tips) - 1, 25).round().astype(int):
        T = true_mode(truth, smp["actuators"][k], passive[k])
        tip = (T[:3, 3] + T[:3, :3] @ np.asarray(tool.offset) - o) @ R
        assert np.linalg.norm(tip - tips[k]) <= 1e-9
    # the nominal plan's readings on this machine: off by about the calibration errors
    nominal = plans[name, False]
    q_nom, act_nom = np.asarray(nominal["samples"]["q"]), np.asarray(nominal["samples"]["actuators"])
    pick = np.linspace(0, len(q_nom) - 1, 200).round().astype(int)
    off, _, _ = calibrated_tips(model, tool, part, act_nom[pick], q_nom[pick])
    miss = _polyline_distance(off, program.points)
    assert miss.min() > 10 * TOLERANCE and miss.max() > 100 * TOLERANCE, (miss.min(), miss.max())


@pytest.mark.parametrize("name", ["small", "cone"])
def test_every_limit_holds_by_finite_differences_of_the_calibrated_samples(machine, plans, name):
    settings = machine[2]

    class Plan:
        samples = type("Samples", (), {k: np.asarray(v) for k, v in plans[name, True]["samples"].items()
                                       if k != "limit"})
    jerk = _assert_within_limits(settings, Plan)
    assert np.max(jerk) > 0.5
    # the readings differ from the nominal plan's by about the errors (a different motion, not the same one)
    a, b = np.asarray(plans[name, True]["samples"]["actuators"]), np.asarray(plans[name, False]["samples"]["actuators"])
    k = min(len(a), len(b))
    assert np.abs(a[:k, :3] - b[:k, :3]).max() > 1e-4


def test_a_model_without_errors_plans_as_the_nominal_machine(machine):
    _, model, settings, _ = machine
    b = settings.bodies
    program = read_apt(SMALL, "small.apt")
    args = (settings.geometry, settings.limits, settings.actuator_limits, settings.mass, b.tool, b.workpiece,
            program, 1000.0)
    kw = dict(clearance=check_for(settings))
    plain = plan_program(*args, **kw).samples
    flat = plan_program(*args, **kw, calibration=CalibratedModel(settings.geometry, np.zeros(SIZE))).samples
    for f in ("t", "q", "actuators", "velocity", "acceleration", "effort", "tool_position", "contour_error"):
        assert np.array_equal(getattr(plain, f), getattr(flat, f)), f


#: A tip nominally inside the strokes whose calibrated readings are not (r3 is 2.9 mm longer on this machine).
OUTSIDE = ("UNITS/MM\nFEDRAT/1000\nGOTO/100,0,-140,0,0,1\n$$ down\nGOTO/100,0,-153,0,0,1\n")


def test_a_point_out_of_the_calibrated_reach_is_refused_with_its_line(machine, tmp_path, capsys):
    path, model, settings, _ = machine
    b = settings.bodies
    tip, axis = np.array([0.1, 0.0, -0.153]), np.array([0.0, 0.0, 1.0])
    nominal_r3 = inverse_displacement(settings.geometry, tool_inverse(settings.geometry, b.tool, tip, axis,
                                                                      b.workpiece)[None]).actuators[0, 2]
    calibrated_r3 = calibrated_tool_inverse(model, b.tool, tip, axis, part=b.workpiece).actuators[2]
    assert nominal_r3 < settings.limits.leg_max - 1e-3 < settings.limits.leg_max + 1e-3 < calibrated_r3
    program = tmp_path / "down.apt"
    program.write_text(OUTSIDE)
    assert machined(program)["duration"] > 0                      # the nominal machine reaches it
    assert main(["machine", str(program), "--config", str(path)]) != 0
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1
    assert f"{program}:5:" in err and "r3" in err and "outside" in err, err
    far = tmp_path / "far.apt"
    far.write_text("UNITS/MM\nFEDRAT/1000\nGOTO/100,0,0,0,0,1\n$$ far away\nGOTO/100,0,-900,0,0,1\n")
    assert main(["machine", str(far), "--config", str(path)]) != 0
    _, err = capsys.readouterr()
    assert f"{far}:5:" in err and "outside" in err, err             # the first point beyond a stroke on the way
    tilt = tmp_path / "tilt.apt"                                      # an axis no pose holds: the tool IK's reason
    tilt.write_text("UNITS/MM\nFEDRAT/1000\nGOTO/100,0,0,0,0,1\nGOTO/101,0,0\nRAPID\nGOTO/102,0,0,1,0,0\n")
    assert main(["machine", str(tilt), "--config", str(path)]) != 0
    _, err = capsys.readouterr()
    assert f"{tilt}:6:" in err and "cannot reach" in err, err
