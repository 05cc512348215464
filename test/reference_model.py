"""The paper's forms, kept as oracles: J V and J A + V^T H V in numpy (Eqs. 12a, 17; the kernels' linalg6.mat_vec_into
and affine_into are the production forms), the Hessian layers h1..h6 of Eqs. 14b, 15b, 15c, 16b-16g and 17 written as
numpy arrays from the vector definitions, the quadratic form V^T H V with them, and the acceleration projection in
numpy. Production computes V^T H V without H (core.acceleration.velocity_bias_direct, kernel
equations.velocity_bias); the tests check the two against each other and against finite differences. A test
module, not shipped in the package (it was upu5dof_ros/core/reference.py); benchmarks/bench_core.py imports it too.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.inverse import InverseDisplacement
from upu5dof_ros.core.jacobian import ConstraintLine, euler_rate_rows
from upu5dof_ros.core.linalg import cross, hat, matrix, vector
from upu5dof_ros.core.validation import as_array


def _outer(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    return a[..., :, None] * b[..., None, :]


def leg_hessians(ik: InverseDisplacement) -> NDArray[np.float64]:
    """h1, h2, h3 (..., 3, 6, 6) of Eq. 14b: a_ri = J_ri A + V^T h_i V.

    Evaluated with hat(d)^2 = d d^T - I (|d| = 1) and hat(a) hat(b) = b a^T - (a.b) I, which turn the matrix
    products of Eq. 14b into outer products (same values, far fewer operations).
    """
    d, e = ik.delta, ik.e
    r = ik.legs[..., None, None]
    I3 = np.eye(3)
    Eh = hat(e)
    exd = cross(e, d)
    h = np.empty(ik.legs.shape + (6, 6))
    h[..., 0:3, 0:3] = (I3 - _outer(d, d)) / r                                  # -hat(d)^2 / r
    h[..., 0:3, 3:6] = (-_outer(d, exd) - Eh) / r                               # hat(d)^2 hat(e) / r
    h[..., 3:6, 0:3] = (Eh - _outer(exd, d)) / r                                # -hat(e) hat(d)^2 / r
    ee = np.einsum("...j,...j->...", e, e)[..., None, None]
    ed = np.einsum("...j,...j->...", e, d)[..., None, None]
    h[..., 3:6, 3:6] = (_outer(d, e) - ed * I3                                  # hat(e) hat(d)
                        + (-_outer(exd, exd) - _outer(e, e) + ee * I3) / r)     # + hat(e) hat(d)^2 hat(e) / r
    return h


def _angle_rate_partials(q: NDArray[np.float64]):
    """M (rows q_alpha, q_beta, q_lambda) and N_alpha, N_lambda: rows = d q_alpha / d(alpha, beta, lambda), etc."""
    ca, sa = np.cos(q[..., 0]), np.sin(q[..., 0])
    cb, tb = np.cos(q[..., 1]), np.tan(q[..., 1])
    N_alpha = matrix([[ca * tb, sa * tb, 0.0], [sa / cb**2, -ca / cb**2, 0.0], [0.0, 0.0, 0.0]])
    N_lambda = matrix([[-ca / cb, -sa / cb, 0.0], [-sa * tb / cb, ca * tb / cb, 0.0], [0.0, 0.0, 0.0]])
    return euler_rate_rows(q), N_alpha, N_lambda


def angle_hessians(q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """J_alpha and J_lambda (..., 3, 3) of Eqs. 15b, 15c: alpha_ddot = q_alpha.eps + omega^T J_alpha omega, etc."""
    M, N_alpha, N_lambda = _angle_rate_partials(q)
    Mt = np.swapaxes(M, -1, -2)
    return Mt @ N_alpha, Mt @ N_lambda


def _constraint_partials(geom: Geometry, q: NDArray[np.float64]):
    """u = dc/dalpha and dd = d d / d(alpha, beta, Yo) (columns), with d = (K / c_a)(-s_a, c_a, t_b) (Eq. 11e)."""
    ca, sa = np.cos(q[..., 0]), np.sin(q[..., 0])
    cb, tb, ta = np.cos(q[..., 1]), np.tan(q[..., 1]), np.tan(q[..., 0])
    K = geom.E - q[..., 3]
    dd = matrix([[-K / ca**2, 0.0, sa / ca],
                 [0.0, 0.0, -1.0],
                 [K * ta * tb / ca, K / (ca * cb**2), -tb / ca]])
    return vector(-sa, ca, 0.0), dd


def constraint_hessian(geom: Geometry, ik: InverseDisplacement, line: ConstraintLine) -> NDArray[np.float64]:
    """h6 (..., 6, 6) of Eq. 16g with J_c (16b) and the corrected J_d (16d)."""
    q = ik.q
    M = euler_rate_rows(q)
    u, dd = _constraint_partials(geom, q)
    Jc = u[..., :, None] * M[..., 0, None, :]                        # c_dot = Jc omega (16b)
    S = np.zeros(q.shape[:-1] + (3, 6))                              # [alpha_dot, beta_dot, Yo_dot] = S V (16c)
    S[..., 0, 3:6] = M[..., 0, :]
    S[..., 1, 3:6] = M[..., 1, :]
    S[..., 2, 1] = 1.0
    Jd = dd @ S                                                      # d_dot = Jd V (16d, corrected)
    h6 = np.zeros(q.shape[:-1] + (6, 6))
    h6[..., 3:6, 0:3] = np.swapaxes(Jc, -1, -2)
    h6[..., 3:6, 3:6] = np.swapaxes(hat(line.d) @ Jc, -1, -2)
    h6[..., :, 3:6] -= np.swapaxes(hat(line.c) @ Jd, -1, -2)
    return h6


def hessian(geom: Geometry, ik: InverseDisplacement, line: ConstraintLine) -> NDArray[np.float64]:
    """The six-layer Hessian H (..., 6, 6, 6), H[k] = h_{k+1} (Eq. 17)."""
    H = np.empty(ik.q.shape[:-1] + (6, 6, 6))
    H[..., 0:3, :, :] = leg_hessians(ik)
    Ja, Jl = angle_hessians(ik.q)
    H[..., 3:5, :, :] = 0.0
    H[..., 3, 3:6, 3:6] = Ja
    H[..., 4, 3:6, 3:6] = Jl
    H[..., 5, :, :] = constraint_hessian(geom, ik, line)
    return H


def velocity_bias(H: NDArray[np.float64], V: ArrayLike) -> NDArray[np.float64]:
    """V^T H V (..., 6) (Eq. 17): the velocity-product part of the actuator accelerations."""
    V = as_array(V, 6, "twist")
    HV = np.matmul(H, V[..., None, :, None])[..., 0]          # (..., 6, 6): H_k V
    return np.einsum("...ki,...i->...k", HV, V)


def acceleration_residual(J: NDArray[np.float64], bias: NDArray[np.float64], A: ArrayLike) -> NDArray[np.float64]:
    """Row 6 of a_in (m/s^2): 0 exactly for accelerations of the 5-DoF motion with the twist behind `bias`."""
    return inverse_acceleration(J, bias, A)[..., 5]


def project_acceleration(J: NDArray[np.float64], bias: NDArray[np.float64], A: ArrayLike) -> NDArray[np.float64]:
    """Admissible acceleration keeping epsilon, a_y, a_z and recomputing a_x (as project_twist does for v_x)."""
    A = np.array(as_array(A, 6, "acceleration"), copy=True)
    A[..., 0] -= acceleration_residual(J, bias, A) / J[..., 5, 0]
    return A


def inverse_velocity(J: NDArray[np.float64], V: ArrayLike) -> NDArray[np.float64]:
    """[v_r1, v_r2, v_r3, alpha_dot, lambda_dot, residual] = J V (Eq. 12a); residual is 0 for admissible V."""
    V = as_array(V, 6, "twist")
    return np.einsum("...ij,...j->...i", J, V)


def inverse_acceleration(J: NDArray[np.float64], bias: NDArray[np.float64], A: ArrayLike) -> NDArray[np.float64]:
    """a_in = J A + V^T H V (Eq. 17): [a_r1, a_r2, a_r3, alpha_ddot, lambda_ddot, residual]; bias = V^T H V."""
    A = as_array(A, 6, "acceleration")
    return np.einsum("...ij,...j->...i", J, A) + bias
