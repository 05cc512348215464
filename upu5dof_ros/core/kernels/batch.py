"""Batch loops: the per-pose kernels of `equations`, `linalg6` and `forward` over a leading axis, in parallel.

Inputs are C-contiguous float64 arrays with the pose index first; outputs are preallocated by the wrappers in
core.inverse, core.jacobian, core.statics, core.acceleration, core.singularity and core.forward.
"""
from __future__ import annotations

import numpy as np

from .equations import (pose_scratch, jacobian_rows, origin_into, pose_distance, pose_terms, q_from_position_quaternion,
                        quaternion_from_q, rotation_into, velocity_bias)
from .chains import inverse_chain as one_inverse_chain
from .forward import assembly_modes, eliminant, leg_coefficients
from .jit import A1, A2, A3, B2, BOOL, FLOAT, I1, RO1, RO2, RO3, batch_kernel, prange, warm_with
from .linalg6 import affine_into, condition_number, mat_vec_into, solve_square


@warm_with((RO1, A2, A3, A2, A3, A3, A2, A3, A2, I1))
@batch_kernel
def inverse_displacement(G, q, R, o, e, a, legs, delta, line, status):
    for n in prange(q.shape[0]):
        status[n] = pose_terms(G, q[n], R[n], o[n], e[n], a[n], legs[n], delta[n], line[n])


@warm_with((A2, A3, A3, A2, A3))
@batch_kernel
def jacobian(q, e, delta, line, J):
    for n in prange(q.shape[0]):
        jacobian_rows(q[n], e[n], delta[n], line[n], J[n])


@warm_with((RO1, A2, A3, A3, A2, A2, A2, A2))
@batch_kernel
def bias(G, q, e, delta, legs, line, V, out):
    for n in prange(q.shape[0]):
        velocity_bias(G, q[n], e[n], delta[n], legs[n], line[n], V[n], out[n])


@warm_with((RO3, RO2, BOOL, A2, A1, A1))
@batch_kernel
def solve(M, rhs, transpose, x, det, ratio):
    for n in prange(M.shape[0]):
        det[n], ratio[n] = solve_square(M[n], rhs[n], x[n], transpose)


@warm_with((FLOAT, A3, A1))
@batch_kernel
def condition(e, J, out):
    for n in prange(J.shape[0]):
        out[n] = condition_number(e, J[n])


@warm_with((RO1, A2, A3, B2, I1, I1))
@batch_kernel
def forward(G, act, q, upright, count, status):
    for n in prange(act.shape[0]):
        status[n], count[n] = assembly_modes(G, act[n], q[n], upright[n])


@warm_with((A2, A2))
@batch_kernel
def quaternions(q, out):
    for n in prange(q.shape[0]):
        out[n, 0], out[n, 1], out[n, 2], out[n, 3] = quaternion_from_q(q[n])


@warm_with((FLOAT, A2, A2, A2, A1))
@batch_kernel
def decompose(E, position, quat, q, residual):
    for n in prange(q.shape[0]):
        p, u = position[n], quat[n]
        q[n, 0], q[n, 1], q[n, 2], q[n, 3], q[n, 4], residual[n] = q_from_position_quaternion(
            E, p[0], p[1], p[2], u[0], u[1], u[2], u[3])


@warm_with((FLOAT, A2, A2))
@batch_kernel
def origins(E, q, o):
    for n in prange(q.shape[0]):
        origin_into(E, q[n], o[n])


@warm_with((A2, A3))
@batch_kernel
def rotations(angles, R):
    for n in prange(angles.shape[0]):
        rotation_into(angles[n], R[n])


@warm_with((FLOAT, A2, A2, A1))
@batch_kernel
def distances(e, qa, qb, out):
    for n in prange(qa.shape[0]):
        out[n] = pose_distance(e, qa[n], qb[n])


@warm_with((RO1, A2, A1, A2, A2))
@batch_kernel
def eliminant_samples(G, act, betas, g, scale):
    for n in prange(act.shape[0]):
        C = np.empty((2, 8))
        leg_coefficients(G, act[n], C)
        for k in range(betas.shape[0]):
            g[n, k], scale[n, k] = eliminant(C, betas[k])


CHUNK = 256          # poses per task in the fused chain: its scratch arrays are allocated once per task


@warm_with((RO1, A2, A2, A2, A2, A2, A3, A2, A2, A2, A1), (RO1, A2, RO2, RO2, A2, A2, A3, A2, A2, A2, A1))
@batch_kernel
def inverse_chain(G, q, V, A, W, act, J, rates, ain, f, ratio):
    """IK, J, actuator rates and accelerations (J V, J A + V^T H V) and efforts (J^T f = -W) of every pose in one
    pass: the per-pose kernels of `equations` and `linalg6`, fused (no intermediate arrays for the caller)."""
    n_tasks = (q.shape[0] + CHUNK - 1) // CHUNK
    for t in prange(n_tasks):
        R, o, e, a, legs, delta, line = pose_scratch()
        bias, rhs = np.empty(6), np.empty(6)
        for n in range(t * CHUNK, min(q.shape[0], (t + 1) * CHUNK)):
            pose_terms(G, q[n], R, o, e, a, legs, delta, line)
            jacobian_rows(q[n], e, delta, line, J[n])
            velocity_bias(G, q[n], e, delta, legs, line, V[n], bias)
            affine_into(J[n], A[n], bias, 6, ain[n])
            mat_vec_into(J[n], V[n], 5, rates[n])
            for i in range(6):
                rhs[i] = -W[n, i]
            det, ratio[n] = solve_square(J[n], rhs, f[n], True)
            act[n, 0], act[n, 1], act[n, 2], act[n, 3], act[n, 4] = legs[0], legs[1], legs[2], q[n, 0], q[n, 2]


@warm_with((RO1, A2, A2))
@batch_kernel
def inverse_chains(G, inp, out):
    """chains.inverse_chain (the whole per-pose chain, from-pose mode, limits and checks included) for every row of
    inp (n, CI_SIZE) into out (n, CX_SIZE): a trajectory's points in one call."""
    for n in prange(inp.shape[0]):
        one_inverse_chain(G, inp[n], out[n])
