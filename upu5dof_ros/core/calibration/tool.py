"""The tool-centre point (TCP) on a calibrated machine: the pose of the measured
frame, and its readings, that put the tool tip at a point and the tool axis along a direction.

On a calibrated machine "the platform pose" is the measured frame's (docs/calibration.md), so the tool sits in
it: a measured frame (t, R) puts the tip at p = t + R d and the axis at n = R a, with d = tool.offset and the
unit a = tool.axis. The machine's poses are T(j) = G(j) H over the UPU chain's five joint values
j = (alpha, theta2, r2, theta3, lambda) (kernels.calibrated): the calibrated 5-D pose set, five parameters for the
five constraints of a tip (3) and an axis direction (2). The nominal closed form cannot be used as it is: its pose
lies off that set by the calibration errors (a millimetre or so), and the calibrated IK's projection of it moves
the tip by about as much.

1. Start: the nominal closed form (core.tool_kinematics.tool_inverse; or a nominal pose q0 given) gives a pose with
   the tip and axis asked for; the calibrated IK (CalibratedModel.inverse) projects it onto the pose set, and its
   readings and passive angles give j (CalibratedModel.joints).
2. Newton on j: F(j) = [t(j) + R(j) d - p; u . R(j) a; v . R(j) a] = 0, (u, v) an orthonormal pair across n.
   The Jacobian comes from the chain's spatial screws at j (axis W_i, point P_i: kernels.calibrated.chain): a
   revolute joint moves the tip at W_i x (p(j) - P_i) and turns the axis at W_i x n(j); the prismatic joint moves
   the tip at W_i. Steps are capped at STEP_LIMIT; it stops at STOP (m, rad) and accepts at TOOL_TOLERANCE.
3. The readings by the calibrated IK of the pose reached (it lies on the set: its residual is rounding), and with
   `limits` the limits judged at its equivalent nominal pose (core.calibration.solver), as the nodes judge them.

On the nominal machine (every calibration parameter zero) the start is already on the pose set: no iteration, and
the result is the closed form's pose (to rounding of the calibrated IK, ~1e-15).

    sol = calibrated_tool_inverse(model, tool, tip, axis)   # CalibratedToolPose: position, quaternion, actuators
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..constants import (CAL_TOOL_ITERATIONS, CAL_TOOL_STEP_LIMIT, CAL_TOOL_STOP, CAL_TOOL_TOLERANCE, HALF_PI_DOMAIN,
                         POLICY_REJECT)
from ..errors import InputShapeError, Upu5dofError
from ..geometry import Limits
from ..kernels import calibrated as kernel
from ..kernels.layout import CAL_R2
from ..pose import q_to_position_quaternion, quaternion_from_matrix, validate_q
from ..tool import Tool, Workpiece
from ..tool_kinematics import ToolPoseError, tool_inverse, unit_axis
from ..validation import as_array
from .model import CalibratedModel, CalibrationError
from .solver import CalibratedPoseSolver

#: Newton on the chain's joints: at most ITERATIONS steps, each at most STEP_LIMIT (rad or m, largest component).
ITERATIONS, STEP_LIMIT = CAL_TOOL_ITERATIONS, CAL_TOOL_STEP_LIMIT
#: It stops once the tip is within STOP m and the axis within STOP rad (rounding: ~1e-15), and accepts a result
#: within TOOL_TOLERANCE (m, rad); the calibrated IK of the result must reach it within the same (core.constants,
#: which the batch form, kernels.calibrated_tool, reads too).
STOP, TOOL_TOLERANCE = CAL_TOOL_STOP, CAL_TOOL_TOLERANCE
#: The smallest singular value of the scaled 5 x 5 constraint Jacobian, relative to its largest, below which the
#: tip and axis do not determine the pose (a singular configuration of the tool constraints).
SINGULAR = 1e-12


@dataclass(frozen=True)
class CalibratedToolPose:
    """The calibrated machine's pose for a tool tip and axis: its measured frame and readings."""

    position: NDArray[np.float64]       # (3,) the measured frame's origin, base frame (m)
    quaternion: NDArray[np.float64]     # (4,) its orientation, xyzw
    actuators: NDArray[np.float64]      # (5,) readings r1 r2 r3 alpha lambda (m, m, m, rad, rad), calibrated IK
    passive: NDArray[np.float64]        # (2,) the UPU's passive angles theta2, theta3 there (rad)
    joints: NDArray[np.float64]         # (5,) the chain's joint values (alpha, theta2, r2, theta3, lambda)
    tip_error: float                    # m: |tip reached - tip asked for|
    axis_error: float                   # rad: the angle between the axis reached and the one asked for
    iterations: int                     # Newton steps (0: the start was on the pose set already)
    q: Optional[NDArray[np.float64]]    # (5,) the equivalent nominal pose (with `limits` only), else None


def _across(n: NDArray[np.float64]) -> NDArray[np.float64]:
    """(2, 3): an orthonormal pair perpendicular to the unit n."""
    ref = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = np.cross(n, ref)
    u /= np.linalg.norm(u)
    return np.array([u, np.cross(n, u)])


class _Chain:
    """The calibrated chain's measured frame and spatial screws at joint values j (kernels.calibrated.chain)."""

    def __init__(self, model: CalibratedModel) -> None:
        self.cal = model.packed
        self.RG, self.tG = np.empty((3, 3)), np.empty(3)
        self.W, self.P = np.empty((5, 3)), np.empty((5, 3))
        self.t, self.R = np.empty(3), np.empty((3, 3))

    def at(self, j: NDArray[np.float64]) -> None:
        kernel.chain(self.cal, np.ascontiguousarray(j, np.float64), self.RG, self.tG, self.W, self.P)
        kernel.frame_pose(self.cal, self.RG, self.tG, self.t, self.R)


def _errors(chain: _Chain, p, n, d, a) -> Tuple[NDArray[np.float64], NDArray[np.float64], float, float]:
    """(tip reached, axis reached, |tip error| m, axis angle error rad) at the chain's present joints."""
    tip, axis = chain.t + chain.R @ d, chain.R @ a
    angle = math.atan2(float(np.linalg.norm(np.cross(axis, n))), float(axis @ n))
    return tip, axis, float(np.linalg.norm(tip - p)), angle


def _jacobian(chain: _Chain, tip, axis, across) -> NDArray[np.float64]:
    """(5, 5): d [tip; across . axis] / d j at the chain's present joints."""
    J = np.empty((5, 5))
    J[0:3] = np.cross(chain.W, tip - chain.P).T                  # revolute i: the tip moves at W_i x (p - P_i)
    J[3:5] = across @ np.cross(chain.W, axis).T                  # ... and the axis turns at W_i x n
    J[0:3, CAL_R2], J[3:5, CAL_R2] = chain.W[CAL_R2], 0.0         # the prismatic joint: along W_i, no turn
    return J


def _where(p, n) -> str:
    return f"the tip {np.round(p, 9).tolist()} with the axis {np.round(n, 9).tolist()}"


def _start(model: CalibratedModel, tool: Tool, p, n, q0) -> Tuple[NDArray[np.float64], object]:
    """(the chain's joints, the calibrated IK's solution) of the start: the nominal pose projected onto the
    calibrated pose set."""
    q = tool_inverse(model.geometry, tool, p, n) if q0 is None else validate_q(as_array(q0, 5, "q0"))
    if q.shape != (5,):
        raise InputShapeError(f"q0: one pose (5,) expected, got shape {q.shape}")
    position, quaternion = q_to_position_quaternion(model.geometry, q)
    try:
        sol = model.inverse(position, quaternion)
    except CalibrationError as exc:
        raise ToolPoseError(f"{_where(p, n)} is out of the calibrated machine's reach: {exc}") from None
    return model.joints(sol.actuators, sol.passive), sol


def calibrated_tool_inverse(model: CalibratedModel, tool: Tool, tip: ArrayLike, axis: ArrayLike,
                            q0: ArrayLike | None = None, part: Workpiece | None = None,
                            limits: Limits | None = None) -> CalibratedToolPose:
    """The calibrated machine's measured-frame pose and readings that put the tool tip (tool.offset in the measured
    frame) at `tip` with the tool axis (tool.axis) along the unit `axis` (tip -> spindle), both in the base frame, or
    in the part frame of `part`. Started from the nominal closed form (or the nominal pose q0), Newton on the
    chain's joints (module docstring). ToolPoseError with the reason when the axis cannot be held (the closed
    form's refusal, or the pose left the domain |alpha|, |beta|, |lambda| < 90 deg), the tip is out of reach (the
    calibrated IK has no pose there), the constraints are singular, Newton does not converge, or, with `limits`,
    the equivalent nominal pose is outside them."""
    p = as_array(tip, 3, "tool tip")
    if p.shape != (3,):
        raise InputShapeError(f"tool tip: one point of 3 values expected, got shape {p.shape}")
    n = unit_axis(axis)
    if part is not None:
        p, n = part.rotation @ p + np.asarray(part.position), part.rotation @ n
    d, a = np.asarray(tool.offset, dtype=float), np.asarray(tool.axis, dtype=float)
    j, sol = _start(model, tool, p, n, q0)
    chain, across = _Chain(model), _across(n)
    chain.at(j)
    reached, turned, dp, dr = _errors(chain, p, n, d, a)
    iterations = 0
    while max(dp, dr) > STOP and iterations < ITERATIONS:
        J = _jacobian(chain, reached, turned, across)
        F = np.concatenate([reached - p, across @ turned])
        s = np.linalg.svd(J, compute_uv=False)
        if not s[-1] > SINGULAR * s[0]:
            raise ToolPoseError(f"{_where(p, n)}: the tip and the axis do not determine the calibrated machine's "
                                "pose here (the tool constraints are singular)")
        step = np.linalg.solve(J, -F)
        biggest = float(np.abs(step).max())
        if biggest > STEP_LIMIT:
            step *= STEP_LIMIT / biggest
        j = j + step
        iterations += 1
        chain.at(j)
        reached, turned, dp, dr = _errors(chain, p, n, d, a)
    if not (max(dp, dr) <= TOOL_TOLERANCE and turned @ n > 0.0):
        raise ToolPoseError(f"{_where(p, n)}: the calibrated tool IK did not converge ({iterations} Newton steps, "
                            f"the tip {dp:.3g} m and the axis {dr:.3g} rad off): out of reach?")
    # the pose domain: alpha, beta (theta2 + theta3, nominally) and lambda within 90 deg
    if not (abs(j[0]) < HALF_PI_DOMAIN and abs(j[1] + j[3]) < HALF_PI_DOMAIN and abs(j[4]) < HALF_PI_DOMAIN):
        raise ToolPoseError(f"{_where(p, n)}: the calibrated machine holds this axis only beyond the pose domain "
                            "(|alpha|, |beta|, |lambda| < 90 deg)")
    position, quaternion = chain.t.copy(), quaternion_from_matrix(chain.R)
    if iterations:                   # (none: the start's IK reached this very pose, T(j) of its readings)
        try:
            sol = model.inverse(position, quaternion)
        except CalibrationError as exc:
            raise ToolPoseError(f"{_where(p, n)}: {exc}") from None
        if not max(sol.position_residual, sol.orientation_residual) <= TOOL_TOLERANCE:
            raise ToolPoseError(f"{_where(p, n)}: the calibrated IK reaches the tool pose only within "
                                f"{sol.position_residual:.3g} m, {sol.orientation_residual:.3g} rad")
    return CalibratedToolPose(position, quaternion, sol.actuators.copy(), sol.passive.copy(), j, dp, dr, iterations,
                              _judged(model, limits, sol, position, quaternion, p, n))


def _judged(model: CalibratedModel, limits: Limits | None, sol, position, quaternion, p, n
            ) -> Optional[NDArray[np.float64]]:
    """The equivalent nominal pose's q, judged by `limits` (ToolPoseError "outside limits: ..."); None without.
    Where there is no equivalent nominal pose, the strokes the readings break are the reason, if any."""
    if limits is None:
        return None
    try:
        eq = CalibratedPoseSolver(model, POLICY_REJECT, TOOL_TOLERANCE).equivalent(position, quaternion)
        bad = limits.violations(eq.q, eq.readings[:3])
    except Upu5dofError as exc:
        inside = np.array([sum(limits.alpha) / 2, sum(limits.beta) / 2, sum(limits.lambda_) / 2, 0.0, 0.0])
        bad = limits.violations(inside, sol.actuators[:3])          # the strokes only: the angles are inside
        if not bad:
            raise ToolPoseError(f"{_where(p, n)}: {exc}") from None
    if bad:
        raise ToolPoseError(f"{_where(p, n)}: outside limits: {'; '.join(bad)}")
    return eq.q.copy()


__all__ = ["CalibratedToolPose", "calibrated_tool_inverse", "ITERATIONS", "STOP", "TOOL_TOLERANCE"]
