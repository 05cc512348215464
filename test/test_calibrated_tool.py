"""The tool IK on a calibrated machine (core.calibration.tool): on perturbed machines (random errors of ~1 mm and
~2 mrad per parameter) the readings it returns put the tool tip (tool.offset in the measured frame) on the tip and
the tool axis along the axis asked for, judged by the calibrated FK and by the independent true machine
(test/machine_truth.py) with the tip and axis computed here; the nominal closed form followed by the calibrated IK
(what the node did before) misses the tip by about the errors; on the nominal machine it is tool_inverse's pose;
and every refusal."""
import math

import numpy as np
import pytest
from calibration_oracles import ZERO, conditioned_poses, random_errors, rotation, true_mode, truth_of
from helpers import GEOM, Rx, Ry, Rz, independent_actuators

from upu5dof_ros.core.calibration import tool as calibrated_tool
from upu5dof_ros.core.calibration.model import CalibratedModel
from upu5dof_ros.core.calibration.tool import calibrated_tool_inverse
from upu5dof_ros.core.errors import InputShapeError
from upu5dof_ros.core.geometry import Limits
from upu5dof_ros.core.kernels import JIT
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.core.tool import Tool, Workpiece
from upu5dof_ros.core.tool_kinematics import ToolPoseError, tool_inverse

pytestmark = pytest.mark.core
#: Random tips per machine and tool: the interpreted kernels (UPU5DOF_JIT=0) are ~1000x slower.
N = 25 if JIT else 4
HOME = np.array([0.15, 0.0, 0.2, 0.0, 1.1])
#: What the tip and axis must meet (m, rad): the brief's 1e-9 (the solve stops at ~1e-13; the FK's Newton ~1e-11).
TOL = 1e-9


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


def tools():
    return [Tool(), Tool(offset=(0.03, -0.02, 0.12), axis=tuple(unit([0.1, 0.2, -1.0])))]


def nominal_tip_axis(q, tool):
    """The nominal machine's tip and axis at q, from the paper's R = Rz Rx Ry and Eq. 4c written here."""
    R = Rz(q[0]) @ Rx(q[1]) @ Ry(q[2])
    o = np.array([(GEOM.E - q[3]) * math.tan(q[0]), q[3], q[4]])
    return o + R @ np.array(tool.offset), R @ np.array(tool.axis)


def random_targets(rng, tool, n):
    """n tips and unit axes (base frame) of nominal poses inside the limits, away from singularities and folds
    (calibration_oracles.conditioned_poses: a fold's mode may vanish with errors of a millimetre)."""
    return [nominal_tip_axis(x, tool) for x in conditioned_poses(rng, n)]


def tip_of(position, R, tool):
    """(tip, axis) of a measured frame (origin, rotation): the tool sits in the measured frame."""
    return position + R @ np.array(tool.offset), R @ np.array(tool.axis)


def angle(u, v):
    return math.atan2(np.linalg.norm(np.cross(u, v)), float(u @ v))


@pytest.mark.parametrize("tool", tools(), ids=["default", "off-axis"])
def test_the_calibrated_fk_of_the_readings_puts_the_tip_on_the_tip(tool):
    """Three perturbed machines, N random tips and axes each: the calibrated FK of the readings (the mode nearest
    the returned pose) and the true machine at them both give the tip and axis asked for within TOL, and the pose
    returned is that FK's pose; the nominal closed form projected by the calibrated IK misses by > 0.1 mm."""
    for seed in (11, 12, 13):
        rng = np.random.default_rng(seed)
        model = CalibratedModel(GEOM, random_errors(rng))
        truth = truth_of(model)
        worst_nominal = 0.0
        for p, n in random_targets(rng, tool, N):
            sol = calibrated_tool_inverse(model, tool, p, n)
            modes = model.forward(sol.actuators)
            k = modes.nearest(sol.position)
            tip, axis = tip_of(modes.position[k], rotation(modes.quaternion[k]), tool)
            assert np.linalg.norm(tip - p) <= TOL and angle(axis, n) <= TOL, (seed, p, n)
            np.testing.assert_allclose(modes.position[k], sol.position, atol=TOL)
            np.testing.assert_allclose(rotation(modes.quaternion[k]), rotation(sol.quaternion), atol=TOL)
            T = true_mode(truth, sol.actuators, modes.passive[k])                  # the independent machine
            tip, axis = tip_of(T[:3, 3], T[:3, :3], tool)
            assert np.linalg.norm(tip - p) <= TOL and angle(axis, n) <= TOL, (seed, p, n)
            assert sol.tip_error <= 1e-11 and sol.axis_error <= 1e-11 and 1 <= sol.iterations <= 8
            assert sol.q is None
            # before: the nominal closed form's pose, then the calibrated IK's projection of it
            nominal = model.inverse(*q_to_position_quaternion(GEOM, tool_inverse(GEOM, tool, p, n)))
            tip, _ = tip_of(nominal.position, rotation(nominal.quaternion), tool)
            worst_nominal = max(worst_nominal, float(np.linalg.norm(tip - p)))
        assert worst_nominal > 1e-4, worst_nominal


@pytest.mark.parametrize("tool", tools(), ids=["default", "off-axis"])
def test_on_the_nominal_machine_it_is_the_closed_form(tool):
    """All calibration zero: the pose is tool_inverse's (to ~1e-12), no Newton step, and the readings are the
    nominal IK's, recomputed independently."""
    model = CalibratedModel(GEOM, ZERO)
    rng = np.random.default_rng(5)
    for p, n in random_targets(rng, tool, N):
        q = tool_inverse(GEOM, tool, p, n)
        position, quaternion = q_to_position_quaternion(GEOM, q)
        sol = calibrated_tool_inverse(model, tool, p, n)
        np.testing.assert_allclose(sol.position, position, atol=1e-12)
        np.testing.assert_allclose(sol.quaternion, quaternion, atol=1e-12)
        np.testing.assert_allclose(sol.actuators, independent_actuators(GEOM, q[None])[0], atol=1e-12)
        assert sol.iterations == 0


def test_a_start_and_the_part_frame_give_the_same_pose():
    """q0 (a nominal pose 2 cm / 0.05 rad away) reaches the pose the closed-form start reaches; a tip and axis in
    the part frame are the base-frame ones moved by the part's pose; with limits the equivalent nominal pose q is
    given and is within them."""
    rng = np.random.default_rng(21)
    model, tool = CalibratedModel(GEOM, random_errors(rng)), tools()[1]
    part = Workpiece(position=(0.02, -0.01, 1.2), orientation=tuple(unit([0.99, 0.05, -0.02, 0.1])))
    for p, n in random_targets(rng, tool, 4):
        ref = calibrated_tool_inverse(model, tool, p, n, limits=Limits())
        q0 = tool_inverse(GEOM, tool, p, n) + rng.uniform(-1, 1, 5) * [0.05, 0.05, 0.05, 0.02, 0.02]
        got = calibrated_tool_inverse(model, tool, p, n, q0=q0)
        np.testing.assert_allclose(got.position, ref.position, atol=1e-11)
        np.testing.assert_allclose(got.actuators, ref.actuators, atol=1e-11)
        R = part.rotation
        moved = calibrated_tool_inverse(model, tool, R.T @ (p - np.array(part.position)), R.T @ n, part=part)
        np.testing.assert_allclose(moved.actuators, ref.actuators, atol=1e-11)
        assert ref.q is not None and not Limits().violations(ref.q, ref.actuators[:3])


def test_refusals(monkeypatch):
    rng = np.random.default_rng(3)
    model, tool = CalibratedModel(GEOM, random_errors(rng)), Tool()
    p, n = nominal_tip_axis(HOME, tool)
    with pytest.raises(ToolPoseError, match=r"the tool axis \[0.0, 0.0, 1.0\] cannot be held"):
        calibrated_tool_inverse(model, tool, p, [0.0, 0.0, 1.0])                # the spindle below the tip
    with pytest.raises(ToolPoseError, match=r"outside limits: leg r1 = 9\.\d+ m outside \[1.0, 1.3\] m"):
        calibrated_tool_inverse(model, tool, [0.0, 0.0, 10.0], [0.0, 0.0, -1.0], limits=Limits())
    tilted_p, tilted = nominal_tip_axis(np.array([0.1, 0.65, 0.1, 0.0, 1.1]), tool)
    with pytest.raises(ToolPoseError, match=r"outside limits: .*beta = 0\.6\d+ rad outside \[-0.6, 0.6\] rad"):
        calibrated_tool_inverse(model, tool, tilted_p, tilted, limits=Limits())
    assert calibrated_tool_inverse(model, tool, tilted_p, tilted).q is None    # no limits: the machine takes it
    with pytest.raises(ToolPoseError, match=r"did not converge \(30 Newton steps, the tip .* m .* off\): out of reach"):
        calibrated_tool_inverse(model, tool, [0.0, 0.0, 1e7], [0.0, 0.0, -1.0])
    with pytest.raises(InputShapeError, match="tool axis must be a unit vector"):
        calibrated_tool_inverse(model, tool, p, [0.0, 0.0, -1.1])
    with pytest.raises(InputShapeError, match="tool tip must have 3 values"):
        calibrated_tool_inverse(model, tool, [0.0, 1.0], n)
    with pytest.raises(InputShapeError, match="q0"):
        calibrated_tool_inverse(model, tool, p, n, q0=[0.0, 1.0])
    monkeypatch.setattr(calibrated_tool, "ITERATIONS", 1)
    with pytest.raises(ToolPoseError, match=r"did not converge \(1 Newton steps"):
        calibrated_tool_inverse(model, tool, p, n)
    monkeypatch.setattr(calibrated_tool, "SINGULAR", 1.0)
    with pytest.raises(ToolPoseError, match="the tool constraints are singular"):
        calibrated_tool_inverse(model, tool, p, n)
