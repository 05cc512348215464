"""One-call solvers that chain the core for a target (inverse) or a set of actuator values (forward).

They apply a constraint policy to 6-D inputs ('reject': InadmissibleMotionError; 'project': recompute the x
component, Xo, v_x or a_x, and say so in `notes`) and return plain arrays: used by the CLI and both nodes.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .constants import MIN_LEG, POLICIES, POLICY_PROJECT, POLICY_REJECT, SINGULAR_RATIO, STATUS_OK  # noqa: F401
from .errors import InadmissibleMotionError, InputShapeError, LegLengthError, NonFiniteInputError
from .forward import forward_displacement, validate_actuators
from .geometry import Geometry
from .inverse import InverseDisplacement
from .jacobian import ConstraintLine
from .kernels import chains as k
from .kernels.equations import quaternion_from_q
from .linalg import cross
from .pose import validate_q
from .statics import RodLoads, paper_constraint_torque, rod_loads
from .validation import as_array


def check_policy(policy: str) -> None:
    if policy not in POLICIES:
        raise ValueError(f"constraint policy must be one of {POLICIES}, got {policy!r}")


def apply_policy(residual: float, tolerance: float, policy: str, what: str, unit: str, notes: list[str]) -> bool:
    """True if a projection is needed; raise under 'reject' when |residual| > tolerance."""
    if abs(residual) <= tolerance:
        return False
    if policy == POLICY_REJECT:
        raise InadmissibleMotionError(f"{what} is off the 5-DoF constraint by {residual:.3g} {unit} "
                                      f"(tolerance {tolerance:g}); policy 'reject'")
    notes.append(f"{what} projected onto the 5-DoF constraint (residual was {residual:.3g} {unit})")
    return True


class InverseSolution:
    """Everything the inverse chain gives for one pose, as views into the kernel's buffer (layout in
    core.kernels.chains), built on first use: a node that publishes four vectors pays for four views."""

    def __init__(self, geom: Geometry, out: NDArray[np.float64], inp: NDArray[np.float64], notes: list[str]):
        self.buffer, self._inp, self.notes = out, inp, notes
        self.geometry_base_joint_2 = geom.base_joints[1]
        self.regular = bool(out[k.X_RATIO] >= SINGULAR_RATIO)
        if not self.regular:
            notes.append("J is singular at this pose: efforts and constraint loads are undefined")
        self.condition = float(out[k.X_COND])
        self.det = float(out[k.X_DET])

    def _mat(self, at: int) -> NDArray[np.float64]:
        return self.buffer[at:at + 9].reshape(3, 3)

    @cached_property
    def ik(self) -> InverseDisplacement:
        out = self.buffer
        return InverseDisplacement(q=self._inp[k.IN_Q:k.IN_Q + 5], o=out[k.X_O:k.X_O + 3], R=self._mat(k.X_R),
                                   a=self._mat(k.X_A), e=self._mat(k.X_E), legs=out[k.X_LEGS:k.X_LEGS + 3],
                                   delta=self._mat(k.X_DELTA), line=out[k.X_LINE:k.X_LINE + 9])

    @cached_property
    def line(self) -> ConstraintLine:
        at = k.X_LINE
        return ConstraintLine(c=self.buffer[at:at + 3], Q=self.buffer[at + 3:at + 6], d=self.buffer[at + 6:at + 9])

    @property
    def actuators(self) -> NDArray[np.float64]:
        """(r1, r2, r3, alpha, lambda)."""
        return self.buffer[k.X_ACT:k.X_ACT + 5]

    @property
    def J(self) -> NDArray[np.float64]:
        return self.buffer[k.X_J:k.X_J + 36].reshape(6, 6)

    @property
    def twist(self) -> NDArray[np.float64]:
        """The twist used: admissible (projected under 'project'), zero when none was given."""
        return self.buffer[k.X_V:k.X_V + 6]

    @property
    def accel(self) -> NDArray[np.float64]:
        """The acceleration used (see solve_inverse for a missing one)."""
        return self.buffer[k.X_ACC:k.X_ACC + 6]

    @property
    def wrench(self) -> NDArray[np.float64]:
        return self._inp[k.IN_W:k.IN_W + 6]

    @property
    def velocity(self) -> NDArray[np.float64]:
        """(5,) actuator rates."""
        return self.buffer[k.X_RATES:k.X_RATES + 5]

    @property
    def acceleration(self) -> NDArray[np.float64]:
        """(5,) actuator accelerations."""
        return self.buffer[k.X_AIN:k.X_AIN + 5]

    @property
    def efforts(self) -> Optional[NDArray[np.float64]]:
        """(6,) [Fa1, Fa2, Fa3, T_alpha, T_lambda, Fc] on the platform, or None when J is singular."""
        return self.buffer[k.X_EFF:k.X_EFF + 6] if self.regular else None

    # Rod loads are computed on first use (the nodes need them only for their 1 Hz diagnostics).
    @cached_property
    def _paper_torques(self) -> tuple[Optional[float], Optional[float]]:
        if self.efforts is None:
            return None, None
        Tc, Tb = paper_constraint_torque(self.ik, self.line, self.efforts)
        return float(Tc), float(Tb)

    @property
    def Tc(self) -> Optional[float]:
        """Eq. 12c's constrained torque (N m), evaluated with Q; None at a singular pose."""
        return self._paper_torques[0]

    @property
    def Tb(self) -> Optional[float]:
        """Eq. 12c's bending moment Tb = Fc r2 (N m); None at a singular pose."""
        return self._paper_torques[1]

    @cached_property
    def rod(self) -> Optional[RodLoads]:
        """True torsion and bending moments of rod r2; None at a singular pose."""
        if self.efforts is None:
            return None
        return rod_loads(self.J, self.efforts, self.ik, self.geometry_base_joint_2)

    @property
    def quaternion(self) -> NDArray[np.float64]:
        """Unit quaternion xyzw (w >= 0) of the platform."""
        return np.array(quaternion_from_q(self.ik.q))

    @property
    def constraint_wrench(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The UPU constraint force on the platform, Fc c (N), and its moment about o, d x Fc c (N m)."""
        force = self.efforts[5] * self.line.c
        return force, cross(self.line.d, force)


def _one(x: ArrayLike, n: int, name: str) -> NDArray[np.float64]:
    """One vector of n floats (finiteness is the kernel's check; shape errors are those of as_array)."""
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (n,):
        a = as_array(a, n, name)                      # raises the batch path's error for a wrong last axis
        raise InputShapeError(f"{name}: one vector of {n} values expected here, got shape {a.shape}; use the core "
                              f"functions for batches")
    return a


_INPUT_NAMES = {k.CHAIN_NONFINITE_Q: "pose parameters q", k.CHAIN_NONFINITE_V: "twist",
                k.CHAIN_NONFINITE_A: "acceleration", k.CHAIN_NONFINITE_W: "wrench"}


def solve_inverse(geom: Geometry, q: ArrayLike, twist: ArrayLike | None = None, accel: ArrayLike | None = None,
                  wrench: ArrayLike | None = None, policy: str = POLICY_REJECT, twist_tolerance: float = 1e-9,
                  accel_tolerance: float = 1e-9) -> InverseSolution:
    """IK, J, actuator rates and accelerations, efforts and rod loads for one pose q (5,): one kernel call
    (core.kernels.chains.inverse_chain), which also checks the input (finite, pose domain).

    A missing twist is zero. A missing acceleration is the admissible one with epsilon = a_y = a_z = 0 (a_x follows
    from the constraint): with V != 0 a plain zero acceleration would leave the 5-DoF motion.
    """
    if policy not in POLICIES:
        check_policy(policy)
    inp = np.zeros(k.IN_SIZE)
    inp[k.IN_Q:k.IN_Q + 5] = _one(q, 5, "pose parameters q")
    if twist is not None:
        inp[k.IN_V:k.IN_V + 6] = _one(twist, 6, "twist")
    if accel is not None:
        inp[k.IN_A:k.IN_A + 6] = _one(accel, 6, "acceleration")
    if wrench is not None:
        inp[k.IN_W:k.IN_W + 6] = _one(wrench, 6, "wrench")
    inp[k.IN_PROJECT] = policy == POLICY_PROJECT
    inp[k.IN_ACCEL_GIVEN] = accel is not None
    inp[k.IN_TWIST_TOL], inp[k.IN_ACCEL_TOL] = twist_tolerance, accel_tolerance
    out = k.inverse_chain(geom.packed, inp)
    status = out[k.X_STATUS]
    notes: list[str] = []
    if status != k.CHAIN_OK:
        if status in _INPUT_NAMES:
            raise NonFiniteInputError(f"{_INPUT_NAMES[status]} contains NaN or Inf")
        if status == k.CHAIN_DOMAIN:
            validate_q(inp[k.IN_Q:k.IN_Q + 5])           # raises the domain error with its message
        if status == k.CHAIN_LEG:
            raise LegLengthError(f"a platform joint coincides with its base joint (leg length <= {MIN_LEG:g} m)")
        if status == k.CHAIN_TWIST:
            apply_policy(out[k.X_TWIST_RES], twist_tolerance, policy, "twist", "m/s", notes)
        apply_policy(out[k.X_ACCEL_RES], accel_tolerance, policy, "acceleration", "m/s^2", notes)
    if out[k.X_TWIST_PROJECTED]:
        apply_policy(out[k.X_TWIST_RES], twist_tolerance, policy, "twist", "m/s", notes)
    if out[k.X_ACCEL_PROJECTED]:
        apply_policy(out[k.X_ACCEL_RES], accel_tolerance, policy, "acceleration", "m/s^2", notes)
    return InverseSolution(geom, out, inp, notes)


@dataclass(frozen=True)
class ForwardMode:
    """One assembly mode: pose, and twist/acceleration where rates/accelerations were given (None if singular)."""

    q: NDArray[np.float64]
    position: NDArray[np.float64]
    quaternion: NDArray[np.float64]
    condition: float
    twist: Optional[NDArray[np.float64]]
    accel: Optional[NDArray[np.float64]]
    notes: list[str]
    upright: bool = True                    # False: |beta| >= 90 deg, the platform flipped (a real mode all the same)


def forward_modes(geom: Geometry, actuators: ArrayLike, rates: ArrayLike | None = None,
                  accels: ArrayLike | None = None) -> tuple[str, list[ForwardMode], int]:
    """(status, modes, n_flipped) for one actuator vector: every real assembly mode with its motion, upright
    first-class and flipped ones (|beta| >= 90 deg) flagged `upright=False`, each group sorted by beta."""
    act = validate_actuators(actuators)
    if act.ndim != 1:
        raise InputShapeError(f"forward_modes takes one actuator vector, got shape {act.shape}")
    rates = None if rates is None else _one(rates, 5, "actuator rates")
    accels = None if accels is None else _one(accels, 5, "actuator accelerations")
    sols = forward_displacement(geom, act)
    modes = [mode_motion(geom, q, rates, accels) for q in sols.solutions()]
    modes += [mode_motion(geom, q, rates, accels, upright=False) for q in sols.q[sols.real & ~sols.upright]]
    return str(sols.status), modes, int(sols.n_outside_domain)


_NO_RATES = np.zeros(5)


def mode_motion(geom: Geometry, q: NDArray[np.float64], rates: NDArray[np.float64] | None,
                accels: NDArray[np.float64] | None, upright: bool = True) -> ForwardMode:
    """Pose, forward velocity and forward acceleration (Eqs. 12a, 17) of one known assembly mode q: one kernel call
    (core.kernels.chains.forward_motion)."""
    q = np.ascontiguousarray(q, dtype=np.float64)
    out = k.forward_motion(geom.packed, q, _NO_RATES if rates is None else rates,
                           _NO_RATES if accels is None else accels, rates is not None, accels is not None)
    notes: list[str] = []
    twist = accel = None
    status = out[k.M_STATUS]
    if status == k.MOTION_SINGULAR_VELOCITY:
        notes.append(f"forward velocity needs J^-1 but J is singular at this pose (|det J| / prod(row norms) < "
                     f"{SINGULAR_RATIO:g})")
    elif rates is not None or accels is not None:
        twist = out[k.M_TWIST:k.M_TWIST + 6]
        accel = out[k.M_ACCEL:k.M_ACCEL + 6] if accels is not None else None
    return ForwardMode(q=q, position=out[k.M_POS:k.M_POS + 3], quaternion=np.array(quaternion_from_q(q)),
                       condition=float(out[k.M_COND]), twist=None if rates is None else twist, accel=accel,
                       notes=notes, upright=upright)


__all__ = ["solve_inverse", "forward_modes", "mode_motion", "InverseSolution", "ForwardMode", "STATUS_OK",
           "POLICY_PROJECT", "POLICY_REJECT"]
