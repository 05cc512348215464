"""Certified workspace membership of a position, compiled (kernels of jit.py; UPU5DOF_JIT=0 interprets).
core/membership.py is the typed face of these kernels; nothing outside core/ calls them directly.

For a position p the constraint fixes alpha = atan(Xo / (E - Yo)) (Eq. 4c); what is left is whether some
(beta, lambda) in the limits box satisfies every constraint g_c(beta, lambda) >= 0:
  legs      s_i = min(r_i^2 - r_min^2, r_max^2 - r_i^2)                  Lipschitz 2 e (|p - A_i| + e)
  cone      leg_z - cos(limit) r_i  (leg i within `limit` of the base normal)   Lipschitz e (1 + |cos limit|)
  tilt      cos(beta) cos(lambda) - cos(max_tilt)  (platform normal vs Z)        Lipschitz 1
  distance  d(A_i a_i, A_j a_j) - d_min  (between the leg axes)                  Lipschitz 2 e
(a_i moves at most e per radian of beta or lambda, which gives every constant). A branch and bound over the
(beta, lambda) box evaluates the constraints (from equations.pose_terms) at box centres: a centre
where all hold is a witness (inside, constructive); a box where some g_c(centre) + L_c (h_beta + h_lambda) < 0
holds no feasible point (dropped). When every box is dropped, p is proved outside; boxes still open at the depth
or evaluation budget leave p undecided. Nothing is sampled: the cone, tilt and distance options are certified
like the leg limits.
"""
from __future__ import annotations

import math

import numpy as np

from .equations import pose_scratch, jacobian_rows, pose_terms
from .jit import A1, A2, B1, FLOAT, I1, INT, RO1, batch_kernel, kernel, prange, warm_with
from .layout import G_A, G_BASE_RADIUS, G_PLATFORM_RADIUS
from .linalg6 import condition_number

#: Status of a position: inside (with a witness pose), outside (proved), undecided (the budget ran out).
MB_INSIDE, MB_OUTSIDE, MB_UNDECIDED = 1, 0, -1
#: Packed options O: cone cos (or 2 = off), tilt cos (or -2 = off), min leg distance (or -1 = off), max depth,
#: evaluation budget per point.
MB_CONE, MB_TILT, MB_DIST, MB_DEPTH, MB_EVALS, MB_SIZE = 0, 1, 2, 3, 4, 5
#: Margins g: leg strokes 0-2, leg cones 3-5, platform tilt 6, leg-axis distances 7-9 (pairs 1-2, 1-3, 2-3).
MB_N_CONSTRAINTS = 10


@kernel
def segment_distance(p0, p1, q0, q1):
    """Smallest distance between the segments [p0, p1] and [q0, q1] (clamped closest points; Ericson 5.1.9)."""
    d1x, d1y, d1z = p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]
    d2x, d2y, d2z = q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2]
    rx, ry, rz = p0[0] - q0[0], p0[1] - q0[1], p0[2] - q0[2]
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    b = d1x * d2x + d1y * d2y + d1z * d2z
    c = d1x * rx + d1y * ry + d1z * rz
    den = a * e - b * b
    s = min(1.0, max(0.0, (b * f - c * e) / den)) if den > 1e-15 else 0.0
    t = (b * s + f) / e
    tc = min(1.0, max(0.0, t))
    if t != tc:
        s = min(1.0, max(0.0, (b * tc - c) / a))
    x, y, z = rx + d1x * s - d2x * tc, ry + d1y * s - d2y * tc, rz + d1z * s - d2z * tc
    return math.sqrt(x * x + y * y + z * z)


@kernel
def constraints(G, L, O, q, g, pose):
    """g (MB_N_CONSTRAINTS,) at pose q: the margins listed in the module docstring (0 where an option is off);
    pose (equations.pose_scratch) is scratch."""
    R, o, e, a, legs, delta, line = pose
    pose_terms(G, q, R, o, e, a, legs, delta, line)
    r2min, r2max = L[0] * L[0], L[1] * L[1]
    for i in range(3):
        r2 = legs[i] * legs[i]
        g[i] = min(r2 - r2min, r2max - r2)
        if O[MB_CONE] <= 1.0:
            g[3 + i] = (a[i, 2] - G[G_A + 3 * i + 2]) - O[MB_CONE] * legs[i]
        else:
            g[3 + i] = 0.0
    g[6] = math.cos(q[1]) * math.cos(q[2]) - O[MB_TILT] if O[MB_TILT] >= -1.0 else 0.0
    n = 7
    for i in range(3):
        for j in range(i + 1, 3):
            if O[MB_DIST] >= 0.0:
                g[n] = segment_distance(G[G_A + 3 * i:G_A + 3 * i + 3], a[i], G[G_A + 3 * j:G_A + 3 * j + 3],
                                        a[j]) - O[MB_DIST]
            else:
                g[n] = 0.0
            n += 1


@kernel
def alpha_of_position(E, p):
    """(alpha, defined): Xo = (E - Yo) tan(alpha) with |alpha| < pi/2 (E - Yo may be negative)."""
    K = E - p[1]
    if not abs(K) > 1e-12:
        return 0.0, False
    return math.atan(p[0] / K), True


@warm_with((FLOAT, A2, A1, B1))
@batch_kernel
def alphas_of_positions(E, points, alpha, defined):
    for n in prange(points.shape[0]):
        alpha[n], defined[n] = alpha_of_position(E, points[n])


@kernel
def member(G, L, O, p, w):
    """MB_INSIDE (w = a witness pose q), MB_OUTSIDE (proved) or MB_UNDECIDED for position p; L = Limits.packed."""
    alpha, defined = alpha_of_position(G[G_BASE_RADIUS], p)
    if not defined or not (L[2] <= alpha <= L[3]):
        return MB_OUTSIDE
    e = G[G_PLATFORM_RADIUS]
    lip = np.empty(MB_N_CONSTRAINTS)
    for i in range(3):
        dx, dy, dz = p[0] - G[G_A + 3 * i], p[1] - G[G_A + 3 * i + 1], p[2] - G[G_A + 3 * i + 2]
        lip[i] = 2.0 * e * (math.sqrt(dx * dx + dy * dy + dz * dz) + e)
        lip[3 + i] = e * (1.0 + abs(O[MB_CONE]))
    lip[6] = 1.0
    for n in range(7, MB_N_CONSTRAINTS):
        lip[n] = 2.0 * e
    depth_max, budget = int(O[MB_DEPTH]), int(O[MB_EVALS])
    stack = np.empty((depth_max + 2, 5))
    stack[0, 0], stack[0, 1], stack[0, 2], stack[0, 3], stack[0, 4] = L[4], L[5], L[6], L[7], 0.0
    sp = 1
    q, g = np.empty(5), np.empty(MB_N_CONSTRAINTS)
    pose = pose_scratch()
    q[0], q[3], q[4] = alpha, p[1], p[2]
    evals, undecided = 0, False
    while sp > 0:
        sp -= 1
        b0, b1, l0, l1, depth = stack[sp, 0], stack[sp, 1], stack[sp, 2], stack[sp, 3], stack[sp, 4]
        q[1], q[2] = 0.5 * (b0 + b1), 0.5 * (l0 + l1)
        constraints(G, L, O, q, g, pose)
        evals += 1
        slack = 0.5 * ((b1 - b0) + (l1 - l0))
        feasible, excluded = True, False
        for c in range(MB_N_CONSTRAINTS):
            if g[c] < 0.0:
                feasible = False
                if g[c] + lip[c] * slack < 0.0:
                    excluded = True
        if feasible:
            for k in range(5):
                w[k] = q[k]
            return MB_INSIDE
        if excluded:
            continue
        if depth >= depth_max or evals >= budget:
            undecided = True
            continue
        if b1 - b0 >= l1 - l0:                              # halve the wider side
            m = 0.5 * (b0 + b1)
            stack[sp, 0], stack[sp, 1], stack[sp, 2], stack[sp, 3] = b0, m, l0, l1
            stack[sp + 1, 0], stack[sp + 1, 1], stack[sp + 1, 2], stack[sp + 1, 3] = m, b1, l0, l1
        else:
            m = 0.5 * (l0 + l1)
            stack[sp, 0], stack[sp, 1], stack[sp, 2], stack[sp, 3] = b0, b1, l0, m
            stack[sp + 1, 0], stack[sp + 1, 1], stack[sp + 1, 2], stack[sp + 1, 3] = b0, b1, m, l1
        stack[sp, 4] = stack[sp + 1, 4] = depth + 1.0
        sp += 2
    return MB_UNDECIDED if undecided else MB_OUTSIDE


@warm_with((RO1, RO1, A1, A2, I1, A2))
@batch_kernel
def members(G, L, O, points, status, witness):
    for n in prange(points.shape[0]):
        status[n] = member(G, L, O, points[n], witness[n])


@kernel
def beta_condition(G, L, O, q, n_lambda, g, pose, J, ok):
    """The condition number of J on one beta (q's alpha, beta, Yo, Zo): at the middle one of the feasible samples
    among n_lambda lambdas (q[2] is left there); inf when none is feasible. The rest (pose: equations.pose_scratch)
    are scratch."""
    count = 0
    for il in range(n_lambda):
        q[2] = L[6] + (L[7] - L[6]) * il / max(1, n_lambda - 1)
        constraints(G, L, O, q, g, pose)
        ok[il] = True
        for c in range(MB_N_CONSTRAINTS):
            if g[c] < 0.0:
                ok[il] = False
        if ok[il]:
            count += 1
    if count == 0:
        return math.inf
    k, pick = 0, count // 2
    for il in range(n_lambda):
        if ok[il]:
            if k == pick:
                q[2] = L[6] + (L[7] - L[6]) * il / max(1, n_lambda - 1)
            k += 1
    R, o, e, a, legs, delta, line = pose
    pose_terms(G, q, R, o, e, a, legs, delta, line)
    jacobian_rows(q, e, delta, line, J)
    return condition_number(G[G_PLATFORM_RADIUS], J)


@kernel
def best_condition(G, L, O, p, n_beta, n_lambda):
    """Smallest condition number of J over feasible configurations at position p: on each of n_beta betas, the
    middle one of the feasible samples among n_lambda lambdas (inf when none is feasible)."""
    alpha, defined = alpha_of_position(G[G_BASE_RADIUS], p)
    if not defined:
        return math.inf
    q, g = np.empty(5), np.empty(MB_N_CONSTRAINTS)
    pose = pose_scratch()
    J = np.empty((6, 6))
    ok = np.empty(n_lambda, dtype=np.bool_)
    q[0], q[3], q[4] = alpha, p[1], p[2]
    best = math.inf
    for ib in range(n_beta):
        q[1] = L[4] + (L[5] - L[4]) * ib / max(1, n_beta - 1)
        best = min(best, beta_condition(G, L, O, q, n_lambda, g, pose, J, ok))
    return best


@warm_with((RO1, RO1, A1, A2, INT, INT, A1))
@batch_kernel
def best_conditions(G, L, O, points, n_beta, n_lambda, out):
    for n in prange(points.shape[0]):
        out[n] = best_condition(G, L, O, points[n], n_beta, n_lambda)


@warm_with((A2, A2, A2, A2, A1))
@batch_kernel
def segment_distances(p0, p1, q0, q1, out):
    for n in prange(p0.shape[0]):
        out[n] = segment_distance(p0[n], p1[n], q0[n], q1[n])
