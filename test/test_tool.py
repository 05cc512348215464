"""The tool-centre point (core.tool_kinematics): the tool IK against the tool FK both ways, against a numeric solve
that shares no code with it (its own rotation and Eq. 4c, scipy least squares), the tool Jacobian against finite
differences of the tool FK, and the refusals."""
import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from upu5dof_ros.core.errors import ConfigError, InputShapeError, NonFiniteInputError
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.inverse import actuator_positions
from upu5dof_ros.core.tool import Tool, Workpiece
from upu5dof_ros.core.tool_kinematics import ToolPoseError, tool_forward, tool_inverse, tool_jacobian, tool_pose

pytestmark = pytest.mark.core
GEOM = Geometry()


def rot(a, b, lam):
    """Rz(a) Rx(b) Ry(lam), written again from the elementary rotations."""
    Rz = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, math.cos(b), -math.sin(b)], [0, math.sin(b), math.cos(b)]])
    Ry = np.array([[math.cos(lam), 0, math.sin(lam)], [0, 1, 0], [-math.sin(lam), 0, math.cos(lam)]])
    return Rz @ Rx @ Ry


def tip_axis(q, tool, E=GEOM.E):
    R = rot(*q[:3])
    o = np.array([(E - q[3]) * math.tan(q[0]), q[3], q[4]])
    return o + R @ np.array(tool.offset), R @ np.array(tool.axis)


def numeric_inverse(p, n, tool, start):
    def residual(x):
        pp, nn = tip_axis(x, tool)
        return np.concatenate([pp - p, nn - n])
    return least_squares(residual, start, xtol=1e-15, ftol=1e-15, gtol=1e-15).x


def random_pose(rng):
    return np.array([*rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.2, 0.2), rng.uniform(1.0, 1.25)])


def tools():
    off_axis = np.array([0.1, 0.2, -1.0]) / np.linalg.norm([0.1, 0.2, -1.0])
    return [Tool(), Tool(offset=(0.0, 0.0, -0.2), axis=(0.0, 0.0, 1.0)),
            Tool(offset=(0.03, -0.02, 0.12), axis=tuple(off_axis))]


@pytest.mark.parametrize("tool", tools(), ids=["default", "below", "off-axis"])
def test_tool_inverse_inverts_the_tool_pose_and_agrees_with_a_numeric_solve(tool):
    rng = np.random.default_rng(7)
    for _ in range(60):
        q = random_pose(rng)
        p, n = tool_pose(GEOM, tool, q)
        assert np.allclose((p, n), tip_axis(q, tool), atol=1e-14)           # our FK against the rewritten one
        got = tool_inverse(GEOM, tool, p, n)
        assert np.allclose(got, q, atol=1e-12)
        ref = numeric_inverse(p, n, tool, q + rng.normal(0, 0.02, 5))
        assert np.allclose(got, ref, atol=1e-9)


def test_tool_forward_finds_the_mode_of_the_pose_over_every_assembly_mode():
    rng = np.random.default_rng(3)
    tool = tools()[2]
    for _ in range(20):
        q = random_pose(rng)
        modes = tool_forward(GEOM, tool, actuator_positions(GEOM, q))
        assert len(modes) >= 1
        best = min(modes, key=lambda m: np.abs(m.q - q).max())
        assert np.allclose(best.q, q, atol=1e-9)
        for m in modes:                                    # every mode's tip and axis is its pose's
            assert np.allclose((m.tip, m.axis), tip_axis(m.q, tool), atol=1e-12)
        every = tool_forward(GEOM, tool, actuator_positions(GEOM, q), upright_only=False)   # flipped ones too
        assert len(every) >= len(modes)
        for m in every:
            assert np.allclose((m.tip, m.axis), tip_axis(m.q, tool), atol=1e-12)


@pytest.mark.parametrize("tool", tools(), ids=["default", "below", "off-axis"])
def test_tool_jacobian_against_finite_differences_of_the_tool_fk(tool):
    rng = np.random.default_rng(11)
    for _ in range(5):
        q = random_pose(rng)
        act = actuator_positions(GEOM, q)
        T = tool_jacobian(GEOM, tool, q)
        h = 1e-6

        cols = [(np.concatenate(_fk(act + h * e, tool, q)) - np.concatenate(_fk(act - h * e, tool, q))) / (2 * h)
                for e in np.eye(5)]
        assert np.allclose(T, np.column_stack(cols), atol=1e-6)


def _fk(act, tool, near):
    """The tip and axis of actuators act on the mode nearest `near`, by least squares on the legs (no core FK)."""
    A = GEOM.base_joints
    am = GEOM.platform_joints

    def residual(x):
        q = np.array([act[3], x[0], act[4], x[1], x[2]])
        R = rot(*q[:3])
        o = np.array([(GEOM.E - q[3]) * math.tan(q[0]), q[3], q[4]])
        return np.linalg.norm((R @ am.T).T + o - A, axis=1) - act[:3]
    x = least_squares(residual, [near[1], near[3], near[4]], xtol=1e-15, ftol=1e-15, gtol=1e-15).x
    return tip_axis(np.array([act[3], x[0], act[4], x[1], x[2]]), tool)


def test_part_frame_targets_are_the_base_frame_ones_moved():
    part = Workpiece(position=(0.05, -0.02, 1.2), orientation=(1.0, 0.0, 0.0, 0.0))
    q = np.array([0.1, 0.05, -0.1, 0.03, 1.1])
    p, n = tool_pose(GEOM, Tool(), q)
    R = part.rotation                                        # half a turn about x: (x, y, z) -> (x, -y, -z)
    assert np.allclose(R, np.diag([1.0, -1.0, -1.0]))
    p_part, n_part = R.T @ (p - np.array(part.position)), R.T @ n
    assert np.allclose(tool_inverse(GEOM, Tool(), p_part, n_part, part=part), q, atol=1e-12)


def test_refusals():
    tool = Tool()
    p = np.array([0.1, 0.0, 1.2])
    with pytest.raises(InputShapeError, match="unit vector"):
        tool_inverse(GEOM, tool, p, [0.0, 0.0, -2.0])
    with pytest.raises(NonFiniteInputError, match="NaN"):
        tool_inverse(GEOM, tool, [np.nan, 0, 1], [0.0, 0.0, -1.0])
    with pytest.raises(ToolPoseError, match="cannot be held"):
        tool_inverse(GEOM, tool, p, [0.0, 0.0, 1.0])        # the tool pointing down: beta or lambda at 180 deg
    with pytest.raises(ToolPoseError, match="R1 axis"):
        tool_inverse(GEOM, tool, [0.0, GEOM.E, 1.2 + 0.1], [0.0, 0.0, -1.0])
    with pytest.raises(ConfigError, match="unit vector"):
        Tool(axis=(0.0, 0.0, 0.5))
