"""Batch loops: the per-pose kernels of `equations`, `linalg6` and `forward` over a leading axis, in parallel.

Inputs are C-contiguous float64 arrays with the pose index first; outputs are preallocated by the wrappers in
core.inverse, core.jacobian, core.statics, core.acceleration, core.singularity and core.forward.
"""
from __future__ import annotations

import numpy as np

from .equations import (jacobian_rows, pose_distance, pose_terms, q_from_position_quaternion, quaternion_from_q,
                        rotation_into, velocity_bias)
from .forward import eliminant, forward_modes, leg_coefficients
from .jit import batch_kernel, prange
from .linalg6 import condition_number, solve_square


@batch_kernel
def inverse_displacement(G, q, R, o, e, a, legs, delta, line, status):
    for n in prange(q.shape[0]):
        status[n] = pose_terms(G, q[n], R[n], o[n], e[n], a[n], legs[n], delta[n], line[n])


@batch_kernel
def jacobian(q, e, delta, line, J):
    for n in prange(q.shape[0]):
        jacobian_rows(q[n], e[n], delta[n], line[n], J[n])


@batch_kernel
def bias(G, q, e, delta, legs, line, V, out):
    for n in prange(q.shape[0]):
        velocity_bias(G, q[n], e[n], delta[n], legs[n], line[n], V[n], out[n])


@batch_kernel
def solve(M, rhs, transpose, x, det, ratio):
    for n in prange(M.shape[0]):
        det[n], ratio[n] = solve_square(M[n], rhs[n], x[n], transpose)


@batch_kernel
def condition(e, J, out):
    for n in prange(J.shape[0]):
        out[n] = condition_number(e, J[n])


@batch_kernel
def forward(G, act, q, upright, count, status):
    for n in prange(act.shape[0]):
        status[n], count[n] = forward_modes(G, act[n], q[n], upright[n])


@batch_kernel
def quaternions(q, out):
    for n in prange(q.shape[0]):
        out[n, 0], out[n, 1], out[n, 2], out[n, 3] = quaternion_from_q(q[n])


@batch_kernel
def decompose(E, position, quat, q, residual):
    for n in prange(q.shape[0]):
        p, u = position[n], quat[n]
        q[n, 0], q[n, 1], q[n, 2], q[n, 3], q[n, 4], residual[n] = q_from_position_quaternion(
            E, p[0], p[1], p[2], u[0], u[1], u[2], u[3])


@batch_kernel
def rotations(angles, R):
    for n in prange(angles.shape[0]):
        rotation_into(angles[n], R[n])


@batch_kernel
def distances(e, qa, qb, out):
    for n in prange(qa.shape[0]):
        out[n] = pose_distance(e, qa[n], qb[n])


@batch_kernel
def eliminant_samples(G, act, betas, g, scale):
    for n in prange(act.shape[0]):
        C = np.empty((2, 8))
        leg_coefficients(G, act[n], C)
        for k in range(betas.shape[0]):
            g[n, k], scale[n, k] = eliminant(C, betas[k])
