"""The calibrated machine behind the nodes (issue 19; docs/calibration.md "In the nodes").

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

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..constants import POLICY_PROJECT
from ..errors import InputShapeError, Upu5dofError
from ..kernels import calibrated as kernel
from ..kernels import calibrated_ik as ik_kernel
from ..kernels import layout
from ..kernels.layout import CF_POS, CF_QUAT, CF_SIZE, CF_THETA
from ..motion import ForwardMode
from ..jacobian import forward_velocity
from ..solve import PoseSolver, solve_inverse
from ..solution import PoseBatch
from ..validation import as_array
from .model import CalibratedModel, CalibrationError


def measured_mode(model: CalibratedModel, mode: ForwardMode, readings: NDArray[np.float64],
                  rates: NDArray[np.float64] | None) -> ForwardMode:
    """`mode` (the nominal mode of these readings) with the calibrated machine's measured-frame position,
    quaternion and (with rates) twist; its acceleration stays the nominal model's. CalibrationError when the
    calibrated closures have no solution near it."""
    row, twist = np.empty(CF_SIZE), np.empty(6)
    rates_in = np.zeros(5) if rates is None else np.ascontiguousarray(rates, dtype=np.float64)
    code = kernel.measured_motion(model.geometry.packed, model.packed, np.ascontiguousarray(readings, np.float64),
                                  np.ascontiguousarray(mode.q, np.float64), rates_in, rates is not None, row, twist)
    if code == 1:
        raise CalibrationError("the calibrated machine has no assembly mode near the nominal one for these readings")
    if code == 2:
        raise CalibrationError("the calibrated machine's closure is singular here: forward velocity undefined")
    return ForwardMode(q=mode.q, position=row[CF_POS:CF_POS + 3], quaternion=row[CF_QUAT:CF_QUAT + 4],
                       condition=mode.condition, twist=twist if rates is not None else None, accel=mode.accel,
                       notes=mode.notes, upright=mode.upright, passive=row[CF_THETA:CF_THETA + 2])


class CalibratedPoseSolver:
    """PoseSolver's interface (solve, solve_batch) for targets of the calibrated machine's measured frame."""

    def __init__(self, model: CalibratedModel, policy: str, tolerance: float, limits=None, mass=None) -> None:
        self.model, self.policy, self.tolerance = model, policy, tolerance
        self.inner = PoseSolver(model.geometry, policy, tolerance, limits, mass)
        self.geom = model.geometry

    def equivalent(self, position: ArrayLike, quaternion: ArrayLike, twist: ArrayLike | None = None):
        """(nominal position, quaternion, twist or None, notes) with the target's calibrated readings (and rates):
        one kernel call (kernels.calibrated.equivalent_pose), and with a twist the calibrated J."""
        pos = as_array(position, 3, "position")
        quat = as_array(quaternion, 4, "quaternion (x, y, z, w)")
        n = float(np.linalg.norm(quat))
        if not 0.5 < n < 2.0:
            raise InputShapeError(f"quaternion must be a unit quaternion, got norm {n:.6g}")
        out = np.empty(27)
        out[26] = ik_kernel.equivalent_pose(self.geom.packed, self.model.packed, np.ascontiguousarray(pos),
                                         np.ascontiguousarray(quat / n), out)
        notes = self._judge(out)
        nominal_twist = None
        if twist is not None:
            readings = out[:5]
            cal = self.model.forward(readings)
            J = self.model.actuator_jacobian(readings, cal.passive[cal.nearest(out[5:8])])
            V = as_array(twist, 6, "twist")
            rates = np.linalg.lstsq(J, V, rcond=None)[0]
            residual = float(np.linalg.norm(J @ rates - V))
            if residual > self.tolerance:
                if self.policy != POLICY_PROJECT:
                    raise CalibrationError(f"twist is off the calibrated machine's velocity space by {residual:.3g} "
                                           f"(constraint_tolerance {self.tolerance:g}); policy '{self.policy}'")
                notes.append(f"twist projected onto the calibrated velocity space ({residual:.3g})")
            nominal_twist = forward_velocity(solve_inverse(self.geom, out[12:17]).J, rates)
        return out[17:20], out[20:24], nominal_twist, notes

    def solve(self, position, quaternion, twist=None, accel=None, wrench=None):
        """PoseSolver.solve for a target of the measured frame. Without a twist: one kernel call
        (kernels.calibrated.calibrated_inverse_chain: the equivalent nominal pose, then the nominal chain)."""
        if twist is not None:
            pos, quat, V, notes = self.equivalent(position, quaternion, twist)
            sol = self.inner.solve(pos, quat, V, accel, wrench)
            sol.notes.extend(notes)
            return sol
        inp = self.inner._template.copy()
        try:
            inp[layout.CI_POS:layout.CI_POS + 3] = position
            inp[layout.CI_QUAT:layout.CI_QUAT + 4] = quaternion
            if accel is not None:
                inp[layout.CI_A:layout.CI_A + 6] = accel
                inp[layout.CI_ACCEL_GIVEN] = 1.0
            if wrench is not None:
                inp[layout.CI_W:layout.CI_W + 6] = wrench
        except (ValueError, TypeError):
            pos, quat, V, notes = self.equivalent(position, quaternion, None)      # raises the shape error
        q = inp[layout.CI_QUAT:layout.CI_QUAT + 4]
        if not (np.all(np.isfinite(inp[layout.CI_POS:layout.CI_QUAT + 4])) and 0.5 < np.linalg.norm(q) < 2.0):
            self.equivalent(position, quaternion, None)                          # raises the reason
        q /= np.linalg.norm(q)
        extra = np.empty(27)
        out = ik_kernel.calibrated_inverse_chain(self.geom.packed, self.model.packed, inp, extra)
        notes = self._judge(extra)
        sol = self.inner._result(out, inp)
        sol.notes.extend(notes)
        return sol

    def _judge(self, extra: NDArray[np.float64]) -> list:
        """The notes of an equivalent_pose result (CalibrationError when it failed or the policy refuses it)."""
        code = int(extra[26])
        if code == 1 or not np.all(np.isfinite(extra[:12])):
            raise CalibrationError("calibrated IK did not converge for this pose (far outside the workspace?)")
        if code == 2:
            raise CalibrationError("the nominal machine has no upright pose for these calibrated readings")
        dp, dr = float(extra[24]), float(extra[25])
        if max(dp, dr * self.geom.e) > self.tolerance:
            if self.policy != POLICY_PROJECT:
                raise CalibrationError(f"pose is off the calibrated machine's 5-D pose set by {dp:.3g} m, {dr:.3g} "
                                       f"rad (constraint_tolerance {self.tolerance:g}); policy '{self.policy}'")
            return [f"pose projected onto the calibrated 5-D pose set ({dp:.3g} m, {dr:.3g} rad)"]
        return []

    def solve_batch(self, positions, quaternions, twists=None, accels=None, wrench=None, first: int = 0) -> PoseBatch:
        pos, quat = np.asarray(positions, float), np.asarray(quaternions, float)
        n = len(pos)
        P, Q, V = np.empty((n, 3)), np.empty((n, 4)), np.full((n, 6), np.nan)
        notes = []
        for i in range(n):
            given = twists is not None and not np.isnan(twists[i]).all()
            try:
                P[i], Q[i], v, extra = self.equivalent(pos[i], quat[i], twists[i] if given else None)
            except Upu5dofError as exc:
                raise type(exc)(f"point {i + first}: {exc}") from None
            if v is not None:
                V[i] = v
            notes.extend(f"point {i + first}: {x}" for x in extra)
        batch = self.inner.solve_batch(P, Q, V, accels, wrench, first)
        batch.notes.extend(notes)
        return batch
