"""The calibrated machine (kinematic calibration): a constant model (the nominal geometry, the error vector, the packed
form the kernels read) and its kinematics, FK of the measured frame in every assembly mode, IK of a 6-D pose onto the
calibrated 5-D pose set, and the actuator Jacobian (velocities and statics), all in kernels.calibrated.

    model = CalibratedModel.from_values(geom, {"offsets": [1e-3, 0, 0, 0, 0]})
    modes = model.forward(readings)                       # CalibratedModes: position, quaternion per mode
    sol = model.inverse(position, quaternion)             # CalibratedInverse: readings, residuals, projection
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..constants import MAX_SOLUTIONS, STATUSES
from ..errors import InputShapeError, NonFiniteInputError, Upu5dofError
from ..geometry import Geometry, Rebuilt
from ..kernels import calibrated as kernel
from ..kernels import calibrated_ik as ik_kernel
from ..kernels import calibrated_motion as motion_kernel
from ..kernels import chains
from ..kernels.layout import (CAL_AXES, CAL_BASE_BALLS, CAL_HOME_BALLS, CAL_HOME_R, CAL_HOME_T, CAL_OFFSETS,
                              CAL_POINTS, CF_POS, CF_QUAT, CF_SIZE, CF_THETA, CF_UPRIGHT, EQ_ACT, EQ_CLOSURE, EQ_POS,
                              EQ_QUAT, EQ_RES_POS, EQ_RES_ROT, EQ_SIZE, EQ_THETA)
from ..validation import as_array, unit_quaternion
from . import parameters as table


class CalibrationError(Upu5dofError):
    """A calibrated-kinematics request that cannot be answered (no assembly mode, IK did not converge, ...)."""


#: Why the calibrated machine has no actuator Jacobian at a pose (every path that needs one says this).
CLOSURE_SINGULAR = "the closure of the SPS legs is singular here (a singular pose)"


@dataclass(frozen=True)
class CalibratedModes:
    """Every assembly mode of the calibrated machine for one reading vector (k modes, k <= 6)."""

    position: NDArray[np.float64]       # (k, 3) the measured frame's origin, base frame (m)
    quaternion: NDArray[np.float64]     # (k, 4) its orientation, xyzw
    passive: NDArray[np.float64]        # (k, 2) the UPU's passive angles theta2 (R2), theta3 (R3) (rad)
    upright: NDArray[np.bool_]          # (k,) the nominal mode it started from is upright (|beta| < 90 deg)
    status: str                         # the nominal FK's status ('ok', 'no_solution', 'continuum')

    @property
    def count(self) -> int:
        return len(self.position)

    def nearest(self, position: ArrayLike) -> int:
        """Index of the mode whose measured-frame origin is nearest `position` (3,)."""
        if self.count == 0:
            raise CalibrationError("no assembly mode of the calibrated machine for these readings")
        return int(np.argmin(np.linalg.norm(self.position - np.asarray(position, float), axis=1)))


@dataclass(frozen=True)
class CalibratedInverse:
    """IK of one 6-D pose of the measured frame on the calibrated machine (views of one result row,
    layout.EQ_*)."""

    actuators: NDArray[np.float64]      # (5,) readings r1 r2 r3 alpha lambda (m, m, m, rad, rad)
    position_residual: float            # m: distance from the target's origin to the reached one
    orientation_residual: float         # rad: the turn between them
    position: NDArray[np.float64]       # (3,) the pose reached: the target projected onto the 5-D pose set
    quaternion: NDArray[np.float64]     # (4,) xyzw
    iterations: int
    passive: NDArray[np.float64]        # (2,) the UPU's passive angles theta2, theta3 there (rad)
    jacobian: Optional[NDArray[np.float64]]  # (6, 5) the actuator Jacobian there (CalibratedModel.actuator_jacobian);
    #                                          None where the SPS closure is singular


@dataclass(frozen=True)
class CalibratedModel(Rebuilt):
    """A built machine: the nominal geometry and its error vector (parameters.NAMES), packed for the kernels."""

    geometry: Geometry
    errors: NDArray[np.float64]
    packed: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        p = np.array(self.errors, dtype=np.float64).reshape(-1)
        if p.shape != (table.SIZE,):
            raise InputShapeError(f"a calibration error vector has {table.SIZE} values, got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise NonFiniteInputError("calibration error vector contains NaN or Inf")
        p.flags.writeable = False
        object.__setattr__(self, "errors", p)
        object.__setattr__(self, "packed", table.pack(self.geometry, p))

    @classmethod
    def from_values(cls, geom: Geometry, values: Mapping[str, object]) -> "CalibratedModel":
        return cls(geom, table.vector_from_values(values))

    @property
    def is_nominal(self) -> bool:
        """Every calibration parameter zero: the package's nominal kinematics apply, bit for bit."""
        return not np.any(self.errors)

    def values(self) -> dict:
        return table.values_from_vector(self.errors)

    # -- kinematics --------------------------------------------------------------------------------------------
    def forward(self, readings: ArrayLike) -> CalibratedModes:
        """Every assembly mode for readings (5,) = (r1, r2, r3, alpha, lambda)."""
        act = _readings(readings)
        out = np.empty((MAX_SOLUTIONS, CF_SIZE))
        code, n = kernel.calibrated_modes(self.geometry.packed, self.packed, act, out)
        return _modes(out[:n], STATUSES[code])

    def track(self, readings: ArrayLike, passive: ArrayLike) -> Optional[CalibratedModes]:
        """The one mode reached by Newton from the previous passive angles (2,), or None when it did not converge."""
        act = _readings(readings)
        theta = _passive(passive).copy()
        row = np.empty((1, CF_SIZE))
        if not kernel.track_mode(self.packed, act, theta, row[0]):
            return None
        return _modes(row, STATUSES[0])

    def inverse(self, position: ArrayLike, quaternion: ArrayLike) -> CalibratedInverse:
        """Readings that put the measured frame at (position, quaternion xyzw), or nearest it on the calibrated 5-D
        pose set (the residuals say how far: the caller's constraint policy decides). One kernel call
        (kernels.calibrated_ik.checked_inverse_pose, which also checks the target); the validators say why a
        target is refused."""
        target = np.empty(7)
        try:
            target[0:3] = position
            target[3:7] = quaternion
        except (ValueError, TypeError):
            target = None
        out, J = np.empty(EQ_SIZE), np.empty((6, 5))
        iterations = -2 if target is None else ik_kernel.checked_inverse_pose(self.geometry.packed, self.packed,
                                                                              target, out, J)
        if iterations == -2:
            as_array(position, 3, "position")
            unit_quaternion(quaternion)
            raise InputShapeError("a target is one position (3,) and one quaternion (4,)")
        if iterations < 0:
            raise CalibrationError("calibrated IK did not converge for this pose (far outside the workspace?)")
        return CalibratedInverse(out[EQ_ACT:EQ_ACT + 5], float(out[EQ_RES_POS]), float(out[EQ_RES_ROT]),
                                 out[EQ_POS:EQ_POS + 3], out[EQ_QUAT:EQ_QUAT + 4], int(iterations),
                                 out[EQ_THETA:EQ_THETA + 2], J if out[EQ_CLOSURE] > 0.0 else None)

    # -- the chain, for descriptions (URDF) and tests -------------------------------------------------------------
    def joints(self, readings: ArrayLike, passive: ArrayLike) -> NDArray[np.float64]:
        """The chain's joint values (alpha, theta2, r2, theta3, lambda) for readings (5,) and passive angles (2,)."""
        act, th = _readings(readings), _passive(passive)
        j = np.empty(5)
        kernel.joints_from(self.packed, act, float(th[0]), float(th[1]), j)
        return j

    def prefixes(self, joints: ArrayLike) -> NDArray[np.float64]:
        """(6, 3, 4): the motion of the joints before joint i (rotation | translation); [5] is the whole chain G."""
        out = np.empty((6, 3, 4))
        kernel.prefixes(self.packed, np.ascontiguousarray(joints, np.float64), out)
        return out

    @property
    def screws(self) -> tuple:
        """(axes (5, 3), points (5, 3)) of R1, R2, P, R3, R4 at zero joint values, base frame."""
        c = self.packed
        return c[CAL_AXES:CAL_AXES + 15].reshape(5, 3), c[CAL_POINTS:CAL_POINTS + 15].reshape(5, 3)

    @property
    def home(self) -> NDArray[np.float64]:
        """(3, 4): the measured frame at zero joint values (rotation | origin)."""
        c = self.packed
        return np.column_stack([c[CAL_HOME_R:CAL_HOME_R + 9].reshape(3, 3), c[CAL_HOME_T:CAL_HOME_T + 3]])

    @property
    def balls(self) -> tuple:
        """(A_1, A_3 (2, 3) in the base frame, a_1, a_3 (2, 3) at zero joint values)."""
        c = self.packed
        return c[CAL_BASE_BALLS:CAL_BASE_BALLS + 6].reshape(2, 3), c[CAL_HOME_BALLS:CAL_HOME_BALLS + 6].reshape(2, 3)

    @property
    def offsets(self) -> NDArray[np.float64]:
        return self.packed[CAL_OFFSETS:CAL_OFFSETS + 5]

    def actuator_jacobian(self, readings: ArrayLike, passive: ArrayLike) -> NDArray[np.float64]:
        """J (6, 5): the measured frame's twist (origin velocity, angular velocity; base frame) per unit reading
        rate, at the mode with these passive angles. Efforts balancing a wrench W (force, moment about the measured
        frame's origin) on the platform are -J^T W; the wrench the drives exert is J^T f (virtual work)."""
        act = _readings(readings)
        J = np.empty((6, 5))
        if motion_kernel.actuator_jacobian(self.packed, act, _passive(passive), J) == 0.0:
            raise CalibrationError(CLOSURE_SINGULAR)
        return J


def _readings(readings: ArrayLike) -> NDArray[np.float64]:
    act = np.asarray(readings, dtype=np.float64)
    if act.shape == (5,) and act.flags.c_contiguous and chains.finite_span(act, 0, 5):  # the check in a kernel
        return act
    act = as_array(readings, 5, "actuator readings (r1, r2, r3, alpha, lambda)")
    if act.shape != (5,):
        raise InputShapeError(f"one reading vector (5,) at a time, got shape {act.shape}")
    return np.ascontiguousarray(act)


def _passive(passive: ArrayLike) -> NDArray[np.float64]:
    th = as_array(passive, 2, "passive angles (theta2, theta3)")
    if th.shape != (2,):
        raise InputShapeError(f"passive angles (theta2, theta3) must have shape (2,), got {th.shape}")
    return np.ascontiguousarray(th)


def _modes(rows: NDArray[np.float64], status: str) -> CalibratedModes:
    """The typed modes as views of the kernel's rows (a buffer of their own)."""
    return CalibratedModes(position=rows[:, CF_POS:CF_POS + 3], quaternion=rows[:, CF_QUAT:CF_QUAT + 4],
                           passive=rows[:, CF_THETA:CF_THETA + 2], upright=rows[:, CF_UPRIGHT] > 0.5,
                           status=status)
