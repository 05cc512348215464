"""Small dense linear algebra for the kernels: a 6x6 LU solve with its singularity test, an inverse, and the condition
number.

Written out instead of np.linalg so that numba needs no LAPACK (and so no SciPy) and one pose costs no library
call. The condition number is sigma_max / sigma_min from a one-sided (Hestenes) Jacobi SVD, which is accurate to
a few ulps in every singular value, including the small ones (tested against np.linalg.svd).
"""
from __future__ import annotations

import math

import numpy as np

from ..constants import SINGULAR_RATIO
from .jit import kernel


@kernel
def mat_vec_into(M, x, rows, out):
    """out[i] = sum_j M[i, j] x[j] for i < rows (J V: the actuator rates of a twist, Eq. 12a)."""
    for i in range(rows):
        s = 0.0
        for j in range(M.shape[1]):
            s += M[i, j] * x[j]
        out[i] = s


@kernel
def affine_into(M, x, b, rows, out):
    """out[i] = b[i] + sum_j M[i, j] x[j] for i < rows (J A + V^T H V: the actuator accelerations, Eq. 17)."""
    for i in range(rows):
        s = b[i]
        for j in range(M.shape[1]):
            s += M[i, j] * x[j]
        out[i] = s


@kernel
def solve_square(M, b, x, transpose):
    """x with M x = b (M^T x = b if transpose) by Gaussian elimination with partial pivoting on a copy.

    Returns (det M, Hadamard ratio |det| / prod(row norms of the solved matrix)). When the ratio is below
    SINGULAR_RATIO the system counts as singular and x is set to zero.
    """
    n = b.shape[0]
    A = np.empty((n, n + 1))
    norms = 1.0
    for i in range(n):
        s = 0.0
        for j in range(n):
            v = M[j, i] if transpose else M[i, j]
            A[i, j] = v
            s += v * v
        A[i, n] = b[i]
        norms *= math.sqrt(s)
    det = 1.0
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(A[i, k]) > abs(A[p, k]):
                p = i
        if p != k:
            det = -det
            for j in range(n + 1):
                A[k, j], A[p, j] = A[p, j], A[k, j]
        det *= A[k, k]
        if A[k, k] == 0.0:
            break
        for i in range(k + 1, n):
            f = A[i, k] / A[k, k]
            for j in range(k, n + 1):
                A[i, j] -= f * A[k, j]
    ratio = abs(det) / norms if norms > 0.0 else 0.0
    if not ratio >= SINGULAR_RATIO:
        for i in range(n):
            x[i] = 0.0
        return det, ratio
    for k in range(n - 1, -1, -1):
        s = A[k, n]
        for j in range(k + 1, n):
            s -= A[k, j] * x[j]
        x[k] = s / A[k, k]
    return det, ratio


@kernel
def singular_value_ratio(B):
    """sigma_max / sigma_min of the square matrix B (overwritten), by one-sided Jacobi; inf when singular."""
    n = B.shape[0]
    for _sweep in range(60):
        rotated = False
        for p in range(n - 1):
            for r in range(p + 1, n):
                alpha, beta, gamma = 0.0, 0.0, 0.0
                for k in range(n):
                    alpha += B[k, p] * B[k, p]
                    beta += B[k, r] * B[k, r]
                    gamma += B[k, p] * B[k, r]
                if abs(gamma) <= 1e-15 * math.sqrt(alpha * beta):
                    continue
                rotated = True
                diff = beta - alpha
                if abs(diff) > 1e150 * abs(gamma):     # tan of the rotation angle, 1 / (2 zeta), without overflow
                    t = gamma / diff
                else:
                    zeta = diff / (2.0 * gamma)
                    t = math.copysign(1.0, zeta) / (abs(zeta) + math.sqrt(1.0 + zeta * zeta))
                c = 1.0 / math.sqrt(1.0 + t * t)
                s = c * t
                for k in range(n):
                    bp, br = B[k, p], B[k, r]
                    B[k, p] = c * bp - s * br
                    B[k, r] = s * bp + c * br
        if not rotated:
            break
    smax, smin = 0.0, math.inf
    for j in range(n):
        s = 0.0
        for k in range(n):
            s += B[k, j] * B[k, j]
        s = math.sqrt(s)
        smax = max(smax, s)
        smin = min(smin, s)
    return smax / smin if smin > 0.0 else math.inf


@kernel
def condition_number(e, J):
    """Unit-free condition number of J (core.singularity): rows/columns scaled with Lc = e, unit rows, then SVD."""
    B = np.empty((6, 6))
    for i in range(6):
        s = 0.0
        for j in range(6):
            if i == 3 or i == 4:                       # angle-rate rows: (1/rad) per m/s and per rad/s
                v = J[i, j] * e if j < 3 else J[i, j]
            else:                                      # length rows: (m/s) per m/s and per rad/s
                v = J[i, j] if j < 3 else J[i, j] / e
            B[i, j] = v
            s += v * v
        s = math.sqrt(s)
        for j in range(6):
            B[i, j] /= s
    return singular_value_ratio(B)


@kernel
def invert_into(M, X):
    """X = M^-1 (n x n) by Gaussian elimination with partial pivoting on [M | I], then back substitution (what
    np.linalg.inv does, without LAPACK). No singularity test: the callers have tested M (or the J it is made of)
    with solve_square's Hadamard ratio; an exactly zero pivot gives inf/NaN. Returns det M."""
    n = M.shape[0]
    A = np.empty((n, 2 * n))
    for i in range(n):
        for j in range(n):
            A[i, j] = M[i, j]
            A[i, n + j] = 1.0 if i == j else 0.0
    det = 1.0
    for k in range(n):
        p = k
        for i in range(k + 1, n):
            if abs(A[i, k]) > abs(A[p, k]):
                p = i
        if p != k:
            det = -det
            for j in range(2 * n):
                A[k, j], A[p, j] = A[p, j], A[k, j]
        det *= A[k, k]
        for i in range(k + 1, n):
            f = A[i, k] / A[k, k]
            for j in range(k + 1, 2 * n):
                A[i, j] -= f * A[k, j]
    for c in range(n):
        for k in range(n - 1, -1, -1):
            s = A[k, n + c]
            for j in range(k + 1, n):
                s -= A[k, j] * X[j, c]
            X[k, c] = s / A[k, k]
    return det
