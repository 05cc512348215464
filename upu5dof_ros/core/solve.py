"""One-call solvers that chain the core for a target (inverse) or a set of actuator values (forward).

They apply a constraint policy to 6-D inputs ('reject': InadmissibleMotionError; 'project': recompute the x
component, Xo, v_x or a_x, and say so in `notes`) and return plain arrays: used by the CLI and both nodes.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .acceleration import forward_acceleration, inverse_acceleration, project_acceleration, velocity_bias_direct
from .errors import InadmissibleMotionError, Upu5dofError
from .forward import STATUS_OK, forward_displacement
from .geometry import Geometry
from .inverse import InverseDisplacement, inverse_displacement
from .jacobian import (ConstraintLine, constraint_line, forward_velocity, inverse_velocity, jacobian,
                       project_twist)
from .linalg import cross, is_singular
from .pose import POLICY_PROJECT, POLICY_REJECT, POLICIES, quaternion_from_matrix
from .singularity import condition_number, jacobian_determinant
from .statics import RodLoads, actuator_efforts, paper_constraint_torque, rod_loads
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


@dataclass(frozen=True)
class InverseSolution:
    """Everything the inverse chain gives for one pose (arrays are for a single pose)."""

    ik: InverseDisplacement
    line: ConstraintLine
    J: NDArray[np.float64]
    condition: float
    det: float
    twist: NDArray[np.float64]
    accel: NDArray[np.float64]
    wrench: NDArray[np.float64]
    velocity: NDArray[np.float64]          # (5,) actuator rates
    acceleration: NDArray[np.float64]      # (5,) actuator accelerations
    efforts: Optional[NDArray[np.float64]]  # (6,) [Fa1, Fa2, Fa3, T_alpha, T_lambda, Fc] or None when singular
    Tc: Optional[float]
    Tb: Optional[float]
    rod: Optional[RodLoads]
    notes: list[str] = field(default_factory=list)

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
    """IK, J, actuator rates and accelerations, efforts and rod loads for one pose q (5,).

    A missing twist is zero. A missing acceleration is the admissible one with epsilon = a_y = a_z = 0 (a_x follows
    from the constraint): with V != 0 a plain zero acceleration would leave the 5-DoF motion.
    """
    check_policy(policy)
    q = as_array(q, 5, "pose parameters q")
    if q.ndim != 1:
        raise ValueError("solve_inverse takes one pose; use the core functions for batches")
    V = np.zeros(6) if twist is None else as_array(twist, 6, "twist")
    A = np.zeros(6) if accel is None else as_array(accel, 6, "acceleration")
    W = np.zeros(6) if wrench is None else as_array(wrench, 6, "wrench")
    notes: list[str] = []
    ik = inverse_displacement(geom, q)
    line = constraint_line(geom, ik)
    J = jacobian(geom, ik)
    if apply_policy(float(J[5] @ V), twist_tolerance, policy, "twist", "m/s", notes):
        V = project_twist(J, V)
    bias = velocity_bias_direct(geom, ik, line, V)
    if accel is None:
        A = project_acceleration(J, bias, A)
    a_in = inverse_acceleration(J, bias, A)
    if apply_policy(float(a_in[5]), accel_tolerance, policy, "acceleration", "m/s^2", notes):
        A = project_acceleration(J, bias, A)
        a_in = inverse_acceleration(J, bias, A)
    rates = inverse_velocity(J, V)
    efforts = Tc = Tb = rod = None
    if is_singular(J):
        notes.append("J is singular at this pose: efforts and constraint loads are undefined")
    else:
        efforts = actuator_efforts(J, W)
        Tc, Tb = (float(x) for x in paper_constraint_torque(ik, line, efforts))
        rod = rod_loads(J, efforts, ik, geom.base_joints[1])
    return InverseSolution(ik=ik, line=line, J=J, condition=float(condition_number(geom, J)),
                           det=float(jacobian_determinant(J)), twist=V, accel=A, wrench=W,
                           velocity=rates[[0, 1, 2, 3, 4]], acceleration=a_in[[0, 1, 2, 3, 4]],
                           efforts=efforts, Tc=Tc, Tb=Tb, rod=rod, notes=notes)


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
    """Pose, forward velocity and forward acceleration of one known assembly mode q."""
    ik = inverse_displacement(geom, q)
    J = jacobian(geom, ik)
    notes: list[str] = []
    twist = accel = None
    if rates is not None or accels is not None:
        try:
            twist = forward_velocity(J, np.zeros(5) if rates is None else rates)
            if accels is not None:
                bias = velocity_bias_direct(geom, ik, constraint_line(geom, ik), twist)
                accel = forward_acceleration(J, bias, accels)
        except Upu5dofError as exc:
            notes.append(str(exc))
            twist = accel = None
    return ForwardMode(q=q, position=ik.o, quaternion=quaternion_from_matrix(ik.R),
                       condition=float(condition_number(geom, J)), twist=None if rates is None else twist,
                       accel=accel, notes=notes)


__all__ = ["solve_inverse", "forward_modes", "mode_motion", "InverseSolution", "ForwardMode", "STATUS_OK",
           "POLICY_PROJECT", "POLICY_REJECT"]
