"""The stiffness of one pose (core.stiffness wraps it; the model and its formulas: docs/stiffness.md): K at o and at
the tool tip, the tip's compliance, the weakest directions, and under a load the efforts, the load term and the
tip's deflection, in one call per pose (and a parallel loop over poses).

    K_o = J^T diag(k) J + G - M,  G = -sum_i f_i H_i,  M = [[0, 0], [0, [F]x [r]x]]   (G - M only under a load)
    K_tool = A^-T K_o A^-1,  A^-1 = [[I, [r]x], [0, I]],  C_tool = K_tool^-1,  deflection = C_tool [F; T]

with r = R d (d the tool offset) and f the efforts, J^T f + W_o = 0 (plus a preload, the weights). Without a load
C_tool = Jt^-1 diag(1/k) Jt^-T, Jt = J A^-1, is taken directly (one inverse of J's conditioning, not K's).
The chain terms (R, o, e, legs, J) come from `equations` (stiffness_pose) or from an inverse-chain buffer CX_*
(stiffness_chain: a pose solve_inverse has solved); J's regularity is the chain's own test (solve_square of J^T,
its Hadamard ratio against SINGULAR_RATIO), so a pose is singular here exactly when InverseSolution.regular is False.

The buffer `io` of one pose is declared once below (layout.ST: name, shape, meaning); the caller preallocates it
(ST_SIZE floats, or a row per pose) and writes the inputs, the kernel writes the outputs.
"""
from __future__ import annotations

import math

import numpy as np

from ..constants import HALF_PI_DOMAIN, SINGULAR_RATIO
from .equations import jacobian_rows, pose_scratch, pose_terms
from .jit import A1, A2, A3, FLOAT, INT, RO1, batch_kernel, kernel, prange, warm_with
from .layout import (CX_E, CX_J, CX_LEGS, CX_O, CX_Q, CX_R, G_BASE_RADIUS, ST_C_TOOL, ST_DEFL, ST_DIR, ST_EFF,  # noqa: F401
                     ST_FORCE_DIR, ST_FORCE_K, ST_HAS_PRE, ST_HAS_W, ST_K_O, ST_K_TOOL, ST_LOAD, ST_MIN_K, ST_PRE,
                     ST_Q, ST_SIZE, ST_STATUS, ST_TIP, ST_W, ST_WANT_FORCE, STIFF_BAD_Q, STIFF_BAD_WRENCH,
                     STIFF_LEG, STIFF_NONFINITE, STIFF_OK, STIFF_SINGULAR)
from .linalg6 import invert_into, solve_square



@warm_with((A2, A1, A2))
@kernel
def sym_eig3(M, lam, V):
    """The eigenvalues lam (3, ascending) and unit eigenvectors (the columns of V, 3x3) of the symmetric part of the
    3x3 M, by cyclic Jacobi rotations until every off-diagonal entry is below 1e-18 of its diagonal's (an ulp; a
    few sweeps). Exact to a few ulps of |M|, double roots included (any orthonormal pair there)."""
    A = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            A[i, j] = 0.5 * (M[i, j] + M[j, i])
            V[i, j] = 1.0 if i == j else 0.0
    for _sweep in range(50):
        rotated = False
        for n in range(3):
            p, r = (0, 1) if n == 0 else ((0, 2) if n == 1 else (1, 2))
            m = 3 - p - r
            apr = A[p, r]
            if abs(apr) <= 1e-18 * math.sqrt(abs(A[p, p] * A[r, r])):
                A[p, r] = A[r, p] = 0.0
                continue
            rotated = True
            theta = (A[r, r] - A[p, p]) / (2.0 * apr)
            if abs(theta) > 1e150:                       # tan of the rotation angle without overflow
                t = 0.5 / theta
            else:
                t = math.copysign(1.0, theta) / (abs(theta) + math.sqrt(theta * theta + 1.0))
            c = 1.0 / math.sqrt(t * t + 1.0)
            s = t * c
            A[p, p] -= t * apr
            A[r, r] += t * apr
            A[p, r] = A[r, p] = 0.0
            amp, amr = A[m, p], A[m, r]
            A[m, p] = A[p, m] = c * amp - s * amr
            A[m, r] = A[r, m] = s * amp + c * amr
            for k in range(3):
                vkp, vkr = V[k, p], V[k, r]
                V[k, p] = c * vkp - s * vkr
                V[k, r] = s * vkp + c * vkr
        if not rotated:
            break
    for j in range(2):                                   # ascending: selection sort, swapping V's columns
        lo = j
        for i in range(j + 1, 3):
            if A[i, i] < A[lo, lo]:
                lo = i
        if lo != j:
            A[j, j], A[lo, lo] = A[lo, lo], A[j, j]
            for k in range(3):
                V[k, j], V[k, lo] = V[k, lo], V[k, j]
    for j in range(3):
        lam[j] = A[j, j]


@warm_with((A2, INT, A1, INT))
@kernel
def signed_into(V, j, out, at):
    """out[at:at + 3] = column j of V, with its largest component (the first of equal ones) positive."""
    big = 0
    for k in range(1, 3):
        if abs(V[k, j]) > abs(V[big, j]):
            big = k
    sign = -1.0 if V[big, j] < 0.0 else 1.0
    for k in range(3):
        out[at + k] = sign * V[k, j]


@warm_with((A2, A1, INT, A1, A2))
@kernel
def force_figure_into(C, out, at, lam, V):
    """out[at] = 1 / the largest eigenvalue of sym(C[0:3, 0:3]) (the smallest's when that is <= 0: unstable),
    out[at + 1:at + 4] its direction: the tip's stiffness under a pure force, the platform free to turn. lam (3),
    V (3, 3): scratch."""
    sym_eig3(C, lam, V)
    j = 2 if lam[0] > 0.0 else 0
    out[at] = 1.0 / lam[j]
    signed_into(V, j, out, at + 1)


@kernel
def load_term_into(E, q, J, e, legs, f, L):
    """L = G = -sum_i f_i H_i (6x6, the derivative of J^T f along a platform twist at fixed efforts f), with e the rows
    e_i = R a_i^m and legs r_i. H_i: the legs' [[P, -P S], [S P, -S P S]] / r_i + [[0, 0], [0, s delta^T - (delta . s)
    I]] (P = I - delta delta^T, S = [e_i]x), r2's -J6^T J6 / r2, the angles' Euler-rate Hessians, u's c_perp terms
    (docs/stiffness.md, "The formulas")."""
    for a in range(6):
        for b in range(6):
            L[a, b] = 0.0
    work = np.empty(27)
    P, S, PS = work[0:9].reshape((3, 3)), work[9:18].reshape((3, 3)), work[18:27].reshape((3, 3))
    for i in range(3):
        dx, dy, dz = J[i, 0], J[i, 1], J[i, 2]
        sx, sy, sz = e[i, 0], e[i, 1], e[i, 2]
        d = (dx, dy, dz)
        s = (sx, sy, sz)
        for a in range(3):
            for b in range(3):
                P[a, b] = (1.0 if a == b else 0.0) - d[a] * d[b]
        S[0, 0], S[0, 1], S[0, 2] = 0.0, -sz, sy
        S[1, 0], S[1, 1], S[1, 2] = sz, 0.0, -sx
        S[2, 0], S[2, 1], S[2, 2] = -sy, sx, 0.0
        for a in range(3):
            for b in range(3):
                PS[a, b] = P[a, 0] * S[0, b] + P[a, 1] * S[1, b] + P[a, 2] * S[2, b]
        w = f[i] / legs[i]
        ds = dx * sx + dy * sy + dz * sz
        for a in range(3):
            for b in range(3):
                sps = S[a, 0] * PS[0, b] + S[a, 1] * PS[1, b] + S[a, 2] * PS[2, b]
                L[a, b] += w * P[a, b]
                L[a, 3 + b] += -(w * PS[a, b])
                L[3 + a, b] += -(w * PS[b, a])
                L[3 + a, 3 + b] += -(w * sps) + f[i] * (s[a] * d[b] - (ds if a == b else 0.0))
    c2 = f[1] / legs[1]                                  # r2 = sqrt(|a2 - A2|^2 - u^2)
    for a in range(6):
        for b in range(6):
            L[a, b] -= c2 * (J[5, a] * J[5, b])
    ca, sa, cb, tb = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.tan(q[1])
    qa, qb = (sa * tb, -ca * tb, 1.0), (ca, sa, 0.0)
    da_qa, db_qa = (ca * tb, sa * tb, 0.0), (sa / (cb * cb), -ca / (cb * cb), 0.0)
    da_ql, db_ql = (-ca / cb, -sa / cb, 0.0), (-sa * (tb / cb), ca * (tb / cb), 0.0)
    kappa = -(E - q[3]) / ca                             # c_perp . (o - A2)
    ga, gl = f[3] + f[5] * kappa, f[4]
    cv = (-sa, ca, 0.0)                                  # u's Hessian: c_perp (x) q_alpha, both ways
    for a in range(3):
        for b in range(3):
            L[3 + a, 3 + b] += (ga * (da_qa[a] * qa[b] + db_qa[a] * qb[b])
                                + gl * (da_ql[a] * qa[b] + db_ql[a] * qb[b]))
            ct = f[5] * (cv[a] * qa[b])
            L[a, 3 + b] += ct
            L[3 + b, a] += ct
    for a in range(6):
        for b in range(6):
            L[a, b] = -L[a, b]


@kernel
def _tip_columns(M, r):
    """M[:, 3:6] += M[:, 0:3] [r]x in place (M A^-1: a twist at the tip -> the same twist at o, row by row)."""
    for i in range(M.shape[0]):
        m0, m1, m2 = M[i, 0], M[i, 1], M[i, 2]
        M[i, 3] += m1 * r[2] - m2 * r[1]
        M[i, 4] += m2 * r[0] - m0 * r[2]
        M[i, 5] += m0 * r[1] - m1 * r[0]


@kernel
def figures_into(G, k, d0, d1, d2, q, R, o, e, legs, J, io):
    """Every output field of io (ST_*) from one pose's chain terms; returns the status (STIFF_OK, STIFF_BAD_WRENCH,
    STIFF_SINGULAR: the figures NaN, or STIFF_NONFINITE: some output not finite)."""
    scratch = np.empty(3 + 6 + 6 + 6 + 36 + 36 + 3 + 9)
    r, W, rhs, f = scratch[0:3], scratch[3:9], scratch[9:15], scratch[15:21]
    Jt, Ji = scratch[21:57].reshape((6, 6)), scratch[57:93].reshape((6, 6))
    lam, V = scratch[93:96], scratch[96:105].reshape((3, 3))
    for a in range(3):
        r[a] = R[a, 0] * d0 + R[a, 1] * d1 + R[a, 2] * d2
        io[ST_TIP + a] = o[a] + r[a]
    has_w, has_pre = io[ST_HAS_W] != 0.0, io[ST_HAS_PRE] != 0.0
    end = ST_SIZE if io[ST_WANT_FORCE] != 0.0 else ST_FORCE_K   # the output fields asked for
    for a in range(6):
        W[a] = io[ST_W + a] if has_w else 0.0
        if not math.isfinite(W[a]):
            return STIFF_BAD_WRENCH
    rhs[0], rhs[1], rhs[2] = -W[0], -W[1], -W[2]         # -[F; T + r x F]: the load about o
    rhs[3] = -(W[3] + (r[1] * W[2] - r[2] * W[1]))
    rhs[4] = -(W[4] + (r[2] * W[0] - r[0] * W[2]))
    rhs[5] = -(W[5] + (r[0] * W[1] - r[1] * W[0]))
    det, ratio = solve_square(J, rhs, f, True)           # J^T f + W_o = 0 (Eq. 12b), and J's regularity
    if not ratio >= SINGULAR_RATIO:
        for a in range(ST_K_O, end):                     # no figure but the tip
            if not ST_TIP <= a < ST_TIP + 3:
                io[a] = math.nan
        return STIFF_SINGULAR
    K = io[ST_K_O:ST_K_O + 36].reshape((6, 6))
    Kt = io[ST_K_TOOL:ST_K_TOOL + 36].reshape((6, 6))
    C = io[ST_C_TOOL:ST_C_TOOL + 36].reshape((6, 6))
    L = io[ST_LOAD:ST_LOAD + 36].reshape((6, 6))
    for a in range(6):
        for b in range(a, 6):
            s = 0.0
            for i in range(6):
                s += J[i, a] * (k[i] * J[i, b])
            K[a, b] = K[b, a] = s
    if not (has_w or has_pre):
        for a in range(6):                               # J A^-1: the coordinates' rates per tip twist
            for b in range(6):
                Jt[a, b] = J[a, b]
        _tip_columns(Jt, r)
        invert_into(Jt, Ji)
        for a in range(6):
            for b in range(a, 6):
                s, c = 0.0, 0.0
                for i in range(6):
                    s += Jt[i, a] * (k[i] * Jt[i, b])
                    c += (Ji[a, i] / k[i]) * Ji[b, i]
                Kt[a, b] = Kt[b, a] = s
                C[a, b] = C[b, a] = c
        for a in range(36):
            io[ST_LOAD + a] = 0.0
        for a in range(6):
            io[ST_EFF + a] = 0.0
            io[ST_DEFL + a] = 0.0
    else:
        if has_pre:
            for a in range(6):
                f[a] += io[ST_PRE + a]
        load_term_into(G[G_BASE_RADIUS], q, J, e, legs, f, L)
        fr = W[0] * r[0] + W[1] * r[1] + W[2] * r[2]     # - M: the lever arm r turning under the force F
        for a in range(3):
            for b in range(3):
                L[3 + a, 3 + b] -= r[a] * W[b] - (fr if a == b else 0.0)
        for a in range(6):
            io[ST_EFF + a] = f[a]
            for b in range(6):
                K[a, b] += L[a, b]
                Kt[a, b] = K[a, b]
        _tip_columns(Kt, r)                              # K_o A^-1, then A^-T (K_o A^-1): rows 3:6 += [r]x^T rows 0:3
        for b in range(6):
            t0, t1, t2 = Kt[0, b], Kt[1, b], Kt[2, b]
            Kt[3, b] += t1 * r[2] - t2 * r[1]
            Kt[4, b] += t2 * r[0] - t0 * r[2]
            Kt[5, b] += t0 * r[1] - t1 * r[0]
        invert_into(Kt, C)
        for a in range(6):
            s = 0.0
            for b in range(6):
                s += C[a, b] * W[b]
            io[ST_DEFL + a] = s
    sym_eig3(Kt, lam, V)
    io[ST_MIN_K] = lam[0]
    signed_into(V, 0, io, ST_DIR)
    if end == ST_SIZE:
        force_figure_into(C, io, ST_FORCE_K, lam, V)
    for a in range(ST_K_O, end):
        if not math.isfinite(io[a]):
            return STIFF_NONFINITE
    return STIFF_OK


@warm_with((RO1, RO1, FLOAT, FLOAT, FLOAT, A1))
@kernel
def stiffness_pose(G, k, d0, d1, d2, io):
    """One pose from io[ST_Q] up: inverse_chain's input checks (finite q, |alpha|, |beta| < HALF_PI_DOMAIN), the
    pose terms and J (equations), then figures_into. Sets and returns io[ST_STATUS]."""
    q = io[ST_Q:ST_Q + 5]
    for j in range(5):
        if not math.isfinite(q[j]):
            io[ST_STATUS] = STIFF_BAD_Q
            return STIFF_BAD_Q
    if not (abs(q[0]) < HALF_PI_DOMAIN and abs(q[1]) < HALF_PI_DOMAIN):
        io[ST_STATUS] = STIFF_BAD_Q
        return STIFF_BAD_Q
    R, o, e, a, legs, delta, line = pose_scratch()
    if pose_terms(G, q, R, o, e, a, legs, delta, line) != 0:
        io[ST_STATUS] = STIFF_LEG
        return STIFF_LEG
    J = np.empty((6, 6))
    jacobian_rows(q, e, delta, line, J)
    status = figures_into(G, k, d0, d1, d2, q, R, o, e, legs, J, io)
    io[ST_STATUS] = status
    return status


@warm_with((RO1, RO1, FLOAT, FLOAT, FLOAT, A1, A1))
@kernel
def stiffness_chain(G, k, d0, d1, d2, cx, io):
    """One pose that the inverse chain has solved (its buffer cx, CX_*: q, R, o, e, legs, J): figures_into.
    Sets and returns io[ST_STATUS]."""
    status = figures_into(G, k, d0, d1, d2, cx[CX_Q:CX_Q + 5], cx[CX_R:CX_R + 9].reshape((3, 3)),
                          cx[CX_O:CX_O + 3], cx[CX_E:CX_E + 9].reshape((3, 3)), cx[CX_LEGS:CX_LEGS + 3],
                          cx[CX_J:CX_J + 36].reshape((6, 6)), io)
    io[ST_STATUS] = status
    return status


@warm_with((RO1, RO1, FLOAT, FLOAT, FLOAT, A2))
@batch_kernel
def stiffness_poses(G, k, d0, d1, d2, io):
    """stiffness_pose for every row of io (n, ST_SIZE), in parallel."""
    for n in prange(io.shape[0]):
        stiffness_pose(G, k, d0, d1, d2, io[n])


@warm_with((RO1, RO1, FLOAT, FLOAT, FLOAT, A3, A2, A3, A2, A3, A2))
@kernel
def figures_rows(G, k, d0, d1, d2, R, o, e, legs, J, io):
    """figures_into for every row of io (n, ST_SIZE) from given chain terms (R, o, e (n, 3, 3), legs (n, 3), J
    (n, 6, 6)); q from io[:, ST_Q]. Serial: core.stiffness.figures, not a hot path."""
    for n in range(io.shape[0]):
        row = io[n]
        row[ST_STATUS] = figures_into(G, k, d0, d1, d2, row[ST_Q:ST_Q + 5], R[n], o[n], e[n], legs[n], J[n], row)


@warm_with((FLOAT, A2, A3, A3, A2, A2, A3))
@kernel
def load_terms(E, q, J, e, legs, f, L):
    """load_term_into for n poses: q (n, 5), J (n, 6, 6), e (n, 3, 3), legs (n, 3), f (n, 6) -> L (n, 6, 6)."""
    for n in range(q.shape[0]):
        load_term_into(E, q[n], J[n], e[n], legs[n], f[n], L[n])
