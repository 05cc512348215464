"""One-call solvers that chain the core for a target (inverse) or a set of actuator values (forward).

They apply a constraint policy to 6-D inputs ('reject': InadmissibleMotionError; 'project': recompute the x
component, Xo, v_x or a_x, and say so in `notes`) and return plain arrays: used by the CLI and both nodes.
"""
from __future__ import annotations

import operator
from dataclasses import dataclass, field
from functools import cached_property
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import scalar
from .errors import InadmissibleMotionError, Upu5dofError
from .forward import STATUS_OK, forward_displacement
from .geometry import Geometry
from .inverse import InverseDisplacement
from .jacobian import ConstraintLine
from .linalg import cross
from .pose import POLICY_PROJECT, POLICY_REJECT, POLICIES, quaternion_from_matrix
from .statics import RodLoads, paper_constraint_torque, rod_loads
from .validation import as_array


def _dot(a, b) -> float:
    return sum(map(operator.mul, a, b))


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


@dataclass(frozen=True)
class InverseSolution:
    """Everything the inverse chain gives for one pose (arrays are for a single pose)."""

    ik: InverseDisplacement
    line: ConstraintLine
    geometry_base_joint_2: NDArray[np.float64]
    J: NDArray[np.float64]
    condition: float
    det: float
    twist: NDArray[np.float64]
    accel: NDArray[np.float64]
    wrench: NDArray[np.float64]
    velocity: NDArray[np.float64]          # (5,) actuator rates
    acceleration: NDArray[np.float64]      # (5,) actuator accelerations
    efforts: Optional[NDArray[np.float64]]  # (6,) [Fa1, Fa2, Fa3, T_alpha, T_lambda, Fc] or None when singular
    notes: list[str] = field(default_factory=list)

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
        return quaternion_from_matrix(self.ik.R)

    @property
    def constraint_wrench(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The UPU constraint force on the platform, Fc c (N), and its moment about o, d x Fc c (N m)."""
        force = self.efforts[5] * self.line.c
        return force, cross(self.line.d, force)


def solve_inverse(geom: Geometry, q: ArrayLike, twist: ArrayLike | None = None, accel: ArrayLike | None = None,
                  wrench: ArrayLike | None = None, policy: str = POLICY_REJECT, twist_tolerance: float = 1e-9,
                  accel_tolerance: float = 1e-9) -> InverseSolution:
    """IK, J, actuator rates and accelerations, efforts and rod loads for one pose q (5,) (scalar fast path).

    A missing twist is zero. A missing acceleration is the admissible one with epsilon = a_y = a_z = 0 (a_x follows
    from the constraint): with V != 0 a plain zero acceleration would leave the 5-DoF motion.
    """
    check_policy(policy)
    q = as_array(q, 5, "pose parameters q")
    if q.ndim != 1:
        raise ValueError("solve_inverse takes one pose; use the core functions for batches")
    V = [0.0] * 6 if twist is None else as_array(twist, 6, "twist").tolist()
    A = [0.0] * 6 if accel is None else as_array(accel, 6, "acceleration").tolist()
    W = [0.0] * 6 if wrench is None else as_array(wrench, 6, "wrench").tolist()
    notes: list[str] = []
    p = scalar.pose_terms(geom, q)
    J = scalar.jacobian_rows(p)
    J6 = J[5]
    residual = _dot(J6, V)
    if apply_policy(residual, twist_tolerance, policy, "twist", "m/s", notes):
        V[0] -= residual / J6[0]                                 # jacobian.project_twist
    bias = scalar.velocity_bias(p, V)
    a_in = [_dot(row, A) + bi for row, bi in zip(J, bias)]
    if accel is None or apply_policy(a_in[5], accel_tolerance, policy, "acceleration", "m/s^2", notes):
        A[0] -= a_in[5] / J6[0]                                  # acceleration.project_acceleration
        a_in = [_dot(row, A) + bi for row, bi in zip(J, bias)]
    rates = [_dot(row, V) for row in J[:5]]
    Jm = np.array(J)
    efforts, det = scalar.solve6(Jm.T, [-w for w in W])                      # Eq. 12b
    ik = InverseDisplacement(q=q, o=np.array(p.o), R=np.array([p.x, p.y, scalar.cross(p.x, p.y)]).T,
                             a=np.array(p.a), e=np.array(p.e), legs=np.array(p.legs), delta=np.array(p.delta))
    line = ConstraintLine(c=np.array(p.c), Q=np.array(p.Q), d=np.array(p.d))
    if efforts is None:
        notes.append("J is singular at this pose: efforts and constraint loads are undefined")
    return InverseSolution(ik=ik, line=line, geometry_base_joint_2=geom.base_joints[1], J=Jm,
                           condition=scalar.condition_number(geom, Jm), det=float(det), twist=np.array(V),
                           accel=np.array(A), wrench=np.array(W), velocity=np.array(rates),
                           acceleration=np.array(a_in[:5]), efforts=None if efforts is None else np.array(efforts),
                           notes=notes)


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


def forward_modes(geom: Geometry, actuators: ArrayLike, rates: ArrayLike | None = None,
                  accels: ArrayLike | None = None) -> tuple[str, list[ForwardMode], int]:
    """(status, modes, n_outside_domain) for one actuator vector: every real assembly mode with its motion."""
    act = as_array(actuators, 5, "actuators")
    if act.ndim != 1:
        raise ValueError("forward_modes takes one actuator vector; use forward_displacement for batches")
    rates = None if rates is None else as_array(rates, 5, "actuator rates")
    accels = None if accels is None else as_array(accels, 5, "actuator accelerations")
    sols = forward_displacement(geom, act)
    modes = []
    for q in sols.solutions():
        modes.append(mode_motion(geom, q, rates, accels))
    return str(sols.status), modes, int(sols.n_outside_domain)


def mode_motion(geom: Geometry, q: NDArray[np.float64], rates: NDArray[np.float64] | None,
                accels: NDArray[np.float64] | None) -> ForwardMode:
    """Pose, forward velocity and forward acceleration (Eqs. 12a, 17) of one known assembly mode q."""
    p = scalar.pose_terms(geom, q)
    J = np.array(scalar.jacobian_rows(p))
    notes: list[str] = []
    twist = accel = None
    if rates is not None or accels is not None:
        try:
            V = scalar.require_regular(scalar.solve6(J, [*([0.0] * 5 if rates is None else rates), 0.0])[0],
                                       "forward velocity")
            if accels is not None:
                bias = scalar.velocity_bias(p, V)
                rhs = [float(accels[k]) - bias[k] for k in range(5)] + [-bias[5]]
                accel = np.array(scalar.require_regular(scalar.solve6(J, rhs)[0], "forward acceleration"))
            twist = np.array(V)
        except Upu5dofError as exc:
            notes.append(str(exc))
            twist = accel = None
    return ForwardMode(q=np.asarray(q, dtype=float), position=np.array(p.o), quaternion=np.array(scalar.quaternion_from_q(q)),
                       condition=scalar.condition_number(geom, J), twist=None if rates is None else twist,
                       accel=accel, notes=notes)


__all__ = ["solve_inverse", "forward_modes", "mode_motion", "InverseSolution", "ForwardMode", "STATUS_OK",
           "POLICY_PROJECT", "POLICY_REJECT"]
