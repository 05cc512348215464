"""Compiled helpers of the design evaluation (jit.py: numba, or the interpreter with UPU5DOF_JIT=0); called through
core/membership.py.

`usable_at` answers what analysis.design.usable answers for one cell, "membership.best_condition <= threshold",
with the very same samples (n_beta betas, on each the middle feasible one of n_lambda lambdas) and the same
condition number, but visits the betas from the middle of their range outwards and stops at the first that shows
it: the usable mask is identical (an "exists" does not depend on the order) and most cells cost one condition
number instead of n_beta. `pose_margins` evaluates the workspace's constraint margins (membership.constraints) at
given poses.
"""
from __future__ import annotations

import numpy as np

from .equations import pose_scratch
from .jit import A1, A2, B1, FLOAT, INT, RO1, batch_kernel, kernel, prange, warm_with
from .layout import G_BASE_RADIUS
from .membership import MB_N_CONSTRAINTS, alpha_of_position, beta_condition, constraints


@kernel
def usable_at(G, L, O, p, n_beta, n_lambda, threshold):
    """True when membership.best_condition(G, L, O, p, n_beta, n_lambda) <= threshold (early exit)."""
    alpha, defined = alpha_of_position(G[G_BASE_RADIUS], p)
    if not defined:
        return False
    q, g = np.empty(5), np.empty(MB_N_CONSTRAINTS)
    pose = pose_scratch()
    J = np.empty((6, 6))
    ok = np.empty(n_lambda, dtype=np.bool_)
    q[0], q[3], q[4] = alpha, p[1], p[2]
    mid = (n_beta - 1) // 2
    for k_beta in range(n_beta):                    # the betas from the middle outwards: the same set, any order
        ib = mid + (k_beta + 1) // 2 if k_beta % 2 else mid - k_beta // 2
        q[1] = L[4] + (L[5] - L[4]) * ib / max(1, n_beta - 1)
        if beta_condition(G, L, O, q, n_lambda, g, pose, J, ok) <= threshold:
            return True
    return False


@warm_with((RO1, RO1, A1, A2, INT, INT, FLOAT, B1))
@batch_kernel
def usable_flags(G, L, O, points, n_beta, n_lambda, threshold, out):
    for n in prange(points.shape[0]):
        out[n] = usable_at(G, L, O, points[n], n_beta, n_lambda, threshold)


@kernel
def margins_at(G, L, O, q, g):
    constraints(G, L, O, q, g, pose_scratch())


@warm_with((RO1, RO1, A1, A2, A2))
@batch_kernel
def pose_margins(G, L, O, qs, out):
    """out (N, MB_N_CONSTRAINTS): membership.constraints at each pose qs[n] (>= 0 where it holds; 0 where off)."""
    for n in prange(qs.shape[0]):
        margins_at(G, L, O, qs[n], out[n])


__all__ = ["usable_flags", "pose_margins"]
