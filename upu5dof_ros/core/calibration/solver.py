"""The calibrated machine behind the nodes (docs/calibration.md "On the calibrated machine", its "In the nodes").

Both nodes keep their nominal pipeline and meet the calibrated model at the readings: a pose of the calibrated
machine and the nominal pose with the same readings (its "equivalent nominal pose") share every actuator value.
- Forward: the nominal tracking gives the equivalent nominal pose (assembly-mode continuity, limits, condition);
  the published pose is the calibrated FK's measured frame (Newton from the nominal mode's passive angles) and the
  twist is the calibrated J times the rates (`measured_mode`).
- Inverse: a target pose of the measured frame gives its readings by the calibrated IK (the constraint policy
  judges its distance to the calibrated 5-D pose set); the nominal FK of those readings gives the equivalent nominal
  pose, and a target twist gives the rates by the calibrated J (its least-squares residual judged the same way),
  whose nominal twist there is exactly admissible. The nominal solver then gives J, rates, efforts and dynamics at
  that pose (`CalibratedPoseSolver`): readings and rates are the calibrated machine's; efforts and accelerations
  are the nominal model's at the same readings (different by the order of the geometric errors over the size of
  the machine, ~1e-3).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..constants import POLICY_PROJECT
from ..errors import Upu5dofError
from ..kernels import calibrated_ik as ik_kernel
from ..kernels import calibrated_motion as motion_kernel
from ..kernels import layout
from ..kernels.layout import CF_POS, CF_QUAT, CF_SIZE, CF_THETA
from ..motion import ForwardMode
from ..jacobian import forward_velocity
from ..solve import PoseSolver, solve_inverse
from ..solution import InverseSolution, PoseBatch
from ..validation import as_array, unit_quaternion
from .model import CLOSURE_SINGULAR, CalibratedModel, CalibrationError


def measured_mode(model: CalibratedModel, mode: ForwardMode, readings: NDArray[np.float64],
                  rates: NDArray[np.float64] | None) -> ForwardMode:
    """`mode` (the nominal mode of these readings) with the calibrated machine's measured-frame position,
    quaternion and (with rates) twist; its acceleration stays the nominal model's. CalibrationError when the
    calibrated closures have no solution near it."""
    row, twist = np.empty(CF_SIZE), np.empty(6)
    rates_in = np.zeros(5) if rates is None else np.ascontiguousarray(rates, dtype=np.float64)
    code = motion_kernel.measured_motion(model.geometry.packed, model.packed,
                                         np.ascontiguousarray(readings, np.float64),
                                         np.ascontiguousarray(mode.q, np.float64), rates_in, rates is not None, row,
                                         twist)
    if code == layout.MEASURED_NO_MODE:
        raise CalibrationError("the calibrated machine has no assembly mode near the nominal one for these readings")
    if code == layout.MEASURED_SINGULAR:
        raise CalibrationError("the calibrated machine's closure is singular here: forward velocity undefined")
    return ForwardMode(q=mode.q, position=row[CF_POS:CF_POS + 3], quaternion=row[CF_QUAT:CF_QUAT + 4],
                       condition=mode.condition, twist=twist if rates is not None else None, accel=mode.accel,
                       notes=mode.notes, upright=mode.upright, passive=row[CF_THETA:CF_THETA + 2])


#: Why a calibrated target has no statics (the same words on every path).
SINGULAR_STATICS = "the calibrated machine's SPS closure is singular at this pose: efforts undefined"


def pose_set_notes(geom, policy: str, tolerance: float, position_residual: float, orientation_residual: float
                   ) -> List[str]:
    """The constraint policy on a 6-D target's distance to the calibrated 5-D pose set (position m, orientation rad
    times the platform radius e): [] when within tolerance, the projection's note under 'project', else
    CalibrationError (the node, the CLI and the batch paths all judge here)."""
    dp, dr = position_residual, orientation_residual
    if max(dp, dr * geom.e) <= tolerance:
        return []
    if policy != POLICY_PROJECT:
        raise CalibrationError(f"pose is off the calibrated machine's 5-D pose set by {dp:.3g} m, {dr:.3g} rad "
                               f"(constraint_tolerance {tolerance:g}); policy '{policy}': project it with "
                               "constraint_policy project (CLI --project)")
    return [f"pose projected onto the calibrated 5-D pose set: moved {dp:.3g} m, {dr:.3g} rad"]


@dataclass(frozen=True)
class Equivalent:
    """A target of the calibrated machine as the nominal machine's pose with the same readings."""

    readings: NDArray[np.float64]           # (5,) the calibrated IK's readings
    passive: NDArray[np.float64]            # (2,) the calibrated machine's passive angles there
    position: NDArray[np.float64]           # (3,) the equivalent nominal pose: origin o ...
    quaternion: NDArray[np.float64]         # (4,) ... and orientation
    q: NDArray[np.float64]                  # (5,) ... as pose parameters
    twist: Optional[NDArray[np.float64]]    # the nominal twist with the calibrated rates (None: no twist given)
    notes: List[str]
    reached_position: NDArray[np.float64]   # (3,) the calibrated pose reached (the target projected) ...
    reached_quaternion: NDArray[np.float64]  # (4,) ... its orientation
    residuals: tuple                        # (m, rad) from the target to it
    jacobian: Optional[NDArray[np.float64]]  # (6, 5) the calibrated actuator Jacobian there; None: closure singular


class CalibratedPoseSolver:
    """PoseSolver's interface (solve, solve_batch) for targets of the calibrated machine's measured frame."""

    def __init__(self, model: CalibratedModel, policy: str, tolerance: float, limits=None, mass=None) -> None:
        self.model, self.policy, self.tolerance = model, policy, tolerance
        self.inner = PoseSolver(model.geometry, policy, tolerance, limits, mass)
        self.geom = model.geometry

    def _judge(self, out: NDArray[np.float64]) -> List[str]:
        """The notes of an equivalent_pose result (layout.EQ_*; CalibrationError when it failed or the policy
        refuses it)."""
        code = int(out[layout.EQ_CODE])
        if code == layout.TARGET_NO_IK:                      # the kernel also says so for a non-finite result
            raise CalibrationError("calibrated IK did not converge for this pose (far outside the workspace?)")
        if code == layout.TARGET_NO_NOMINAL:
            raise CalibrationError("the nominal machine has no upright pose for these calibrated readings")
        if code == layout.TARGET_SINGULAR:
            raise CalibrationError(SINGULAR_STATICS)
        return pose_set_notes(self.geom, self.policy, self.tolerance, float(out[layout.EQ_RES_POS]),
                              float(out[layout.EQ_RES_ROT]))

    def equivalent(self, position: ArrayLike, quaternion: ArrayLike, twist: ArrayLike | None = None) -> Equivalent:
        """The target's equivalent nominal pose (one kernel call: kernels.calibrated_ik.equivalent_pose) and, with
        a twist, the rates by the calibrated J (least squares: the residual is judged by the policy)."""
        pos = as_array(position, 3, "position")
        quat = unit_quaternion(quaternion)
        out, J = np.empty(layout.EQ_SIZE), np.empty((6, 5))
        out[layout.EQ_CODE] = ik_kernel.equivalent_pose(self.geom.packed, self.model.packed, np.ascontiguousarray(pos),
                                                        np.ascontiguousarray(quat), out, J)
        notes = self._judge(out)
        readings, passive = out[layout.EQ_ACT:layout.EQ_ACT + 5], out[layout.EQ_THETA:layout.EQ_THETA + 2]
        q = out[layout.EQ_Q:layout.EQ_Q + 5]
        nominal_twist = None
        if twist is not None:
            if out[layout.EQ_CLOSURE] == 0.0:
                raise CalibrationError(CLOSURE_SINGULAR)
            V = as_array(twist, 6, "twist")
            rates = np.linalg.lstsq(J, V, rcond=None)[0]
            residual = float(np.linalg.norm(J @ rates - V))
            if residual > self.tolerance:
                if self.policy != POLICY_PROJECT:
                    raise CalibrationError(f"twist is off the calibrated machine's velocity space by {residual:.3g} "
                                           f"(constraint_tolerance {self.tolerance:g}); policy '{self.policy}'")
                notes.append(f"twist projected onto the calibrated velocity space ({residual:.3g})")
            nominal_twist = forward_velocity(solve_inverse(self.geom, q).J, rates)
        return Equivalent(readings, passive, out[layout.EQ_NOM_POS:layout.EQ_NOM_POS + 3],
                          out[layout.EQ_NOM_QUAT:layout.EQ_NOM_QUAT + 4], q, nominal_twist, notes,
                          out[layout.EQ_POS:layout.EQ_POS + 3], out[layout.EQ_QUAT:layout.EQ_QUAT + 4],
                          (float(out[layout.EQ_RES_POS]), float(out[layout.EQ_RES_ROT])),
                          J if out[layout.EQ_CLOSURE] > 0.0 else None)

    def solve_equivalent(self, eq: Equivalent, accel=None, wrench=None):
        """The nominal solver at a target's equivalent pose, with the calibrated statics and the target's notes."""
        sol = self.inner.solve(eq.position, eq.quaternion, eq.twist, accel, wrench)
        self._calibrated_statics(sol, eq, wrench)
        sol.notes.extend(eq.notes)
        return sol

    @staticmethod
    def _calibrated_statics(sol: InverseSolution, eq: Equivalent, wrench) -> None:
        """The static efforts of one solution made the calibrated machine's, -J^T W, and the total moved by as
        much (InverseSolution.replace_static_efforts; what kernels.calibrated_ik.calibrated_inverse_chain does in
        the kernel)."""
        if wrench is None or sol.status != layout.CHAIN_OK:
            return
        if eq.jacobian is None:
            raise CalibrationError(SINGULAR_STATICS)
        sol.replace_static_efforts(-eq.jacobian.T @ np.asarray(wrench, dtype=np.float64))

    def solve(self, position, quaternion, twist=None, accel=None, wrench=None):
        """PoseSolver.solve for a target of the measured frame. Without a twist: one kernel call
        (kernels.calibrated_ik.calibrated_inverse_chain: the equivalent nominal pose, the nominal chain, the
        calibrated statics)."""
        if twist is not None:
            return self.solve_equivalent(self.equivalent(position, quaternion, twist), accel, wrench)
        try:
            inp = self.inner.input_for(position, quaternion, None, accel, wrench)
        except (ValueError, TypeError):
            self.equivalent(position, quaternion, None)                  # raises the shape error
            raise
        extra, out = np.empty(layout.EQ_SIZE), np.empty(layout.CX_SIZE)
        ik_kernel.calibrated_inverse_chain(self.geom.packed, self.model.packed, inp, extra, out)
        code = extra[layout.EQ_CODE]
        if code == layout.TARGET_OK:                                      # on the pose set, within tolerance
            return self.inner.solution_of(out, inp)
        if code == layout.TARGET_BAD_INPUT:
            self.equivalent(position, quaternion, None)                  # the validators say why
            raise CalibrationError("calibrated IK refused this target")
        notes = self._judge(extra)              # raises why it failed, or the policy's verdict on TARGET_OFF_SET
        sol = self.inner.solution_of(out, inp)
        sol.notes.extend(notes)
        return sol

    def solve_batch(self, positions, quaternions, twists=None, accels=None, wrench=None, first: int = 0) -> PoseBatch:
        """PoseSolver.solve_batch for targets of the measured frame: each point's equivalent nominal pose, one
        batch of the nominal chain, then the calibrated statics per point."""
        pos, quat = np.asarray(positions, float), np.asarray(quaternions, float)
        n = len(pos)
        P, Q, V = np.empty((n, 3)), np.empty((n, 4)), np.full((n, 6), np.nan)
        notes, eqs = [], []
        for i in range(n):
            given = twists is not None and not np.isnan(twists[i]).all()
            try:
                eq = self.equivalent(pos[i], quat[i], twists[i] if given else None)
            except Upu5dofError as exc:
                raise type(exc)(f"point {i + first}: {exc}") from None
            P[i], Q[i] = eq.position, eq.quaternion
            if eq.twist is not None:
                V[i] = eq.twist
            notes.extend(f"point {i + first}: {x}" for x in eq.notes)
            eqs.append(eq)
        batch = self.inner.solve_batch(P, Q, V, accels, wrench, first)
        for i, eq in enumerate(eqs):
            try:
                self._calibrated_statics(batch.solution(i), eq, wrench)
            except Upu5dofError as exc:
                raise type(exc)(f"point {i + first}: {exc}") from None
        batch.notes.extend(notes)
        return batch
