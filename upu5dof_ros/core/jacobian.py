"""Jacobian J (Eq. 12a), Euler-rate rows (Eq. 10d), the UPU constraint line (Eqs. 11b-11e), velocities (Eq. 12a).

J V = [v_r1, v_r2, v_r3, alpha_dot, lambda_dot, 0] for V = [v of o; omega] in the base frame.
Row 6 is [c; d x c] (the Eq. 12a sign; Eq. 11a's printed c x d is wrong) with Q from the corrected Eq. 11d.
The rows are computed by core.kernels.equations.jacobian_rows; `euler_rate_rows` is the matrix form that the
Hessian layers of test/reference_model.py (the second derivation of V^T H V) are built from.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InadmissibleMotionError
from .batching import flat, unflat
from .inverse import InverseDisplacement
from .kernels import batch
from .linalg import matrix, solve_checked
from .validation import as_array, first_bad


def euler_rate_rows(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rows q_alpha, q_beta, q_lambda (..., 3, 3) with [alpha_dot, beta_dot, lambda_dot] = rows @ omega (Eq. 10d)."""
    ca, sa = np.cos(q[..., 0]), np.sin(q[..., 0])
    cb, tb = np.cos(q[..., 1]), np.tan(q[..., 1])
    return matrix([[sa * tb, -ca * tb, 1.0], [ca, sa, 0.0], [-sa / cb, ca / cb, 0.0]])


@dataclass(frozen=True)
class ConstraintLine:
    """The UPU constraint force line: unit direction c (Eq. 11b), point Q on R1 and R4 (Eq. 11d), d = Q - o (11e)."""

    c: NDArray[np.float64]   # (..., 3)
    Q: NDArray[np.float64]   # (..., 3)
    d: NDArray[np.float64]   # (..., 3)


def constraint_line(ik: InverseDisplacement) -> ConstraintLine:
    """c = R2 = (cos a, sin a, 0); Q = intersection of R1 (x = 0, y = E) with R4 (o + t y): t = (E - Yo)/(c_a c_b)."""
    return ConstraintLine(c=ik.line[..., 0:3], Q=ik.line[..., 3:6], d=ik.line[..., 6:9])


def jacobian(ik: InverseDisplacement) -> NDArray[np.float64]:
    """The 6x6 Jacobian (..., 6, 6) of Eq. 12a built from the vector definitions."""
    q, lead = flat(ik.q)
    J = np.empty((len(q), 6, 6))
    batch.jacobian(q, flat(ik.e, 2)[0], flat(ik.delta, 2)[0], flat(ik.line)[0], J)
    return unflat(J, lead)


def forward_velocity(J: NDArray[np.float64], actuator_rates: ArrayLike) -> NDArray[np.float64]:
    """V = J^-1 [v_r1, v_r2, v_r3, alpha_dot, lambda_dot, 0] (Eq. 12a); SingularPoseError at singular J."""
    rates = as_array(actuator_rates, 5, "actuator rates")
    rhs = np.concatenate([rates, np.zeros(rates.shape[:-1] + (1,))], axis=-1)
    return solve_checked(J, np.broadcast_to(rhs, J.shape[:-1]), "forward velocity")


def twist_residual(J: NDArray[np.float64], V: ArrayLike) -> NDArray[np.float64]:
    """Admissibility residual [c; d x c] . V (m/s) of a 6-D twist: 0 exactly for twists of the 5-DoF motion."""
    V = as_array(V, 6, "twist")
    return np.einsum("...j,...j->...", J[..., 5, :], V)


def project_twist(J: NDArray[np.float64], V: ArrayLike) -> NDArray[np.float64]:
    """Admissible twist keeping omega, v_y, v_z and recomputing v_x (the rate form of recomputing Xo, Eq. 4c)."""
    V = np.array(as_array(V, 6, "twist"), copy=True)
    V[..., 0] -= twist_residual(J, V) / J[..., 5, 0]
    return V


def require_admissible(residual: NDArray[np.float64], tolerance: float, what: str) -> None:
    """Raise InadmissibleMotionError if any |residual| exceeds tolerance."""
    bad = np.abs(residual) > tolerance
    if np.any(bad):
        worst = float(np.max(np.abs(residual)))
        raise InadmissibleMotionError(f"{what} violates the 5-DoF constraint (row 6 of J): residual {worst:.3g} > "
                                      f"tolerance {tolerance:g}{first_bad(bad)}")
