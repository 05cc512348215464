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
from ..errors import Upu5dofError
from ..forward import forward_displacement
from ..kernels import calibrated as kernel
from ..kernels.layout import CF_POS, CF_QUAT, CF_SIZE, CF_THETA
from ..motion import ForwardMode
from ..pose import q_to_position_quaternion
from ..jacobian import forward_velocity
from ..solve import PoseSolver, solve_inverse
from ..solution import PoseBatch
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
        """(nominal position, quaternion, twist or None, notes) with the target's calibrated readings (and rates)."""
        sol = self.model.inverse(position, quaternion)
        notes = []
        off = max(sol.position_residual, sol.orientation_residual * self.geom.e)
        if off > self.tolerance:
            if self.policy != POLICY_PROJECT:
                raise CalibrationError(
                    f"pose is off the calibrated machine's 5-D pose set by {sol.position_residual:.3g} m, "
                    f"{sol.orientation_residual:.3g} rad (constraint_tolerance {self.tolerance:g}); policy "
                    f"'{self.policy}'")
            notes.append(f"pose projected onto the calibrated 5-D pose set ({sol.position_residual:.3g} m, "
                         f"{sol.orientation_residual:.3g} rad)")
        modes = forward_displacement(self.geom, sol.actuators)
        q_all = modes.solutions()
        if len(q_all) == 0:
            raise CalibrationError("the nominal machine has no upright pose for these calibrated readings")
        pos_all, quat_all = q_to_position_quaternion(self.geom, q_all)
        k = int(np.argmin(np.linalg.norm(pos_all - sol.position, axis=1)))
        nominal_twist = None
        if twist is not None:
            cal = self.model.forward(sol.actuators)
            J = self.model.actuator_jacobian(sol.actuators, cal.passive[cal.nearest(sol.position)])
            V = np.asarray(twist, dtype=np.float64)
            rates = np.linalg.lstsq(J, V, rcond=None)[0]
            residual = float(np.linalg.norm(J @ rates - V))
            if residual > self.tolerance:
                if self.policy != POLICY_PROJECT:
                    raise CalibrationError(f"twist is off the calibrated machine's velocity space by {residual:.3g} "
                                           f"(constraint_tolerance {self.tolerance:g}); policy '{self.policy}'")
                notes.append(f"twist projected onto the calibrated velocity space ({residual:.3g})")
            nominal_twist = forward_velocity(solve_inverse(self.geom, q_all[k]).J, rates)
        return pos_all[k], quat_all[k], nominal_twist, notes

    def solve(self, position, quaternion, twist=None, accel=None, wrench=None):
        pos, quat, V, notes = self.equivalent(position, quaternion, twist)
        sol = self.inner.solve(pos, quat, V, accel, wrench)
        sol.notes.extend(notes)
        return sol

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
