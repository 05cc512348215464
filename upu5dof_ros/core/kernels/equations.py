"""The per-pose equations of the paper, each written once in plain arithmetic (compiled by numba where available).

Every function works on one pose and writes into the arrays it is given, so the single-pose chains and the batch
loops (`core.kernels.batch`) share it. G is the packed geometry of `Geometry.packed`:
G[0] = E, G[1] = e, G[2] = L, G[3] = l, G[4:13] = A_1..A_3 (rows), G[13:22] = a_1^m..a_3^m (rows).
The callers validate (finite input, |alpha|, |beta| < pi/2, legs > MIN_LEG) before anything here divides.
"""
from __future__ import annotations

import math

import numpy as np

from ..constants import MIN_LEG
from .jit import A1, A2, FLOAT, kernel, warm_with
from .layout import G_A, G_BASE_RADIUS, G_M



@warm_with((A1, A2))
@kernel
def rotation_into(q, R):
    """R = Rz(alpha) Rx(beta) Ry(lambda) (Eq. 4a)."""
    ca, sa, cb, sb = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    cl, sl = math.cos(q[2]), math.sin(q[2])
    R[0, 0] = ca * cl - sa * sb * sl
    R[0, 1] = -sa * cb
    R[0, 2] = ca * sl + sa * sb * cl
    R[1, 0] = sa * cl + ca * sb * sl
    R[1, 1] = ca * cb
    R[1, 2] = sa * sl - ca * sb * cl
    R[2, 0] = -cb * sl
    R[2, 1] = sb
    R[2, 2] = cb * cl


@kernel
def pose_scratch():
    """The arrays pose_terms fills, for one pose: R (3, 3), o (3), e (3, 3), a (3, 3), legs (3), delta (3, 3) and
    line (9: c, Q, d). The one allocator of every kernel's pose scratch."""
    return (np.empty((3, 3)), np.empty(3), np.empty((3, 3)), np.empty((3, 3)), np.empty(3), np.empty((3, 3)),
            np.empty(9))


@warm_with((FLOAT, A1, A1))
@kernel
def origin_into(E, q, o):
    """o = ((E - Yo) tan(alpha), Yo, Zo) (Eq. 4c: the UPU leg's plane fixes Xo)."""
    o[0] = (E - q[3]) * math.sin(q[0]) / math.cos(q[0])
    o[1] = q[3]
    o[2] = q[4]


@kernel
def pose_terms(G, q, R, o, e, a, legs, delta, line):
    """Eqs. 2-6 (a_i = R a_i^m + o, r_i = |a_i - A_i|, delta_i, e_i), 4c (o) and 11b-11e (line = c, Q, d).

    Returns 0, or 1 when a leg is shorter than MIN_LEG (its delta_i is then left at zero).
    """
    rotation_into(q, R)
    ca, sa, cb = math.cos(q[0]), math.sin(q[0]), math.cos(q[1])
    K = G[G_BASE_RADIUS] - q[3]
    origin_into(G[G_BASE_RADIUS], q, o)
    code = 0
    for i in range(3):
        mx, my, mz = G[G_M + 3 * i], G[G_M + 3 * i + 1], G[G_M + 3 * i + 2]
        s = 0.0
        for k in range(3):
            e[i, k] = R[k, 0] * mx + R[k, 1] * my + R[k, 2] * mz
            a[i, k] = e[i, k] + o[k]
            s += (a[i, k] - G[G_A + 3 * i + k]) * (a[i, k] - G[G_A + 3 * i + k])
        r = math.sqrt(s)
        legs[i] = r
        for k in range(3):
            delta[i, k] = (a[i, k] - G[G_A + 3 * i + k]) / r if r > MIN_LEG else 0.0
        if not r > MIN_LEG:
            code = 1
    t = K / (ca * cb)                                        # Q = intersection of R1 and R4 (Eq. 11d, corrected)
    line[0], line[1], line[2] = ca, sa, 0.0                  # c (Eq. 11b)
    for k in range(3):
        line[6 + k] = t * R[k, 1]                            # d = Q - o (Eq. 11e)
        line[3 + k] = o[k] + line[6 + k]                     # Q
    return code


@kernel
def jacobian_rows(q, e, delta, line, J):
    """J (Eq. 12a): legs [delta_i; e_i x delta_i], Euler-rate rows (Eq. 10d), constraint [c; d x c]
    (not 11a's c x d)."""
    for i in range(3):
        ex, ey, ez = e[i, 0], e[i, 1], e[i, 2]
        dx, dy, dz = delta[i, 0], delta[i, 1], delta[i, 2]
        J[i, 0], J[i, 1], J[i, 2] = dx, dy, dz
        J[i, 3], J[i, 4], J[i, 5] = ey * dz - ez * dy, ez * dx - ex * dz, ex * dy - ey * dx
    ca, sa, cb, sb = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    tb = sb / cb
    for j in range(3):
        J[3, j] = 0.0
        J[4, j] = 0.0
    J[3, 3], J[3, 4], J[3, 5] = sa * tb, -ca * tb, 1.0       # alpha_dot = q_alpha . omega
    J[4, 3], J[4, 4], J[4, 5] = -sa / cb, ca / cb, 0.0       # lambda_dot = q_lambda . omega
    cx, cy, cz, dx, dy, dz = line[0], line[1], line[2], line[6], line[7], line[8]
    J[5, 0], J[5, 1], J[5, 2] = cx, cy, cz
    J[5, 3], J[5, 4], J[5, 5] = dy * cz - dz * cy, dz * cx - dx * cz, dx * cy - dy * cx


@kernel
def velocity_bias(G, q, e, delta, legs, line, V, out):
    """V^T H V (Eq. 17) from the vector forms, without H.

    Legs: delta.(w x (w x e)) + (|v_a|^2 - (delta.v_a)^2) / r with v_a = v + w x e (Eq. 14b's content); angles:
    Eqs. 15a, 15c; constraint: c_dot.v + (d_dot x c + d x c_dot).w (Eq. 16a) with the corrected J_d of Eq. 16d.
    """
    v0, v1, v2, w0, w1, w2 = V[0], V[1], V[2], V[3], V[4], V[5]
    for i in range(3):
        ex, ey, ez = e[i, 0], e[i, 1], e[i, 2]
        we0, we1, we2 = w1 * ez - w2 * ey, w2 * ex - w0 * ez, w0 * ey - w1 * ex
        wwe0, wwe1, wwe2 = w1 * we2 - w2 * we1, w2 * we0 - w0 * we2, w0 * we1 - w1 * we0
        va0, va1, va2 = v0 + we0, v1 + we1, v2 + we2
        dv = delta[i, 0] * va0 + delta[i, 1] * va1 + delta[i, 2] * va2
        out[i] = (delta[i, 0] * wwe0 + delta[i, 1] * wwe1 + delta[i, 2] * wwe2
                  + (va0 * va0 + va1 * va1 + va2 * va2 - dv * dv) / legs[i])
    ca, sa, cb, sb = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    tb = sb / cb
    K = G[G_BASE_RADIUS] - q[3]
    ad = sa * tb * w0 - ca * tb * w1 + w2                                   # alpha_dot, beta_dot (Eq. 10d)
    bd = ca * w0 + sa * w1
    s = sa * w0 - ca * w1
    out[3] = ad * (ca * tb * w0 + sa * tb * w1) + bd * s / (cb * cb)                       # Eq. 15a
    out[4] = ad * (-ca * w0 - sa * w1) / cb + bd * tb * (-sa * w0 + ca * w1) / cb          # Eq. 15c
    cd0, cd1 = -sa * ad, ca * ad                                            # c_dot (Eq. 16b)
    dd0 = -K / (ca * ca) * ad + sa / ca * v1                                # d_dot (Eq. 16d, corrected)
    dd1 = -v1
    dd2 = K * (sa / ca) * tb / ca * ad + K / (ca * cb * cb) * bd - tb / ca * v1
    cx, cy, cz, dx, dy, dz = line[0], line[1], line[2], line[6], line[7], line[8]
    m0, m1, m2 = dd1 * cz - dd2 * cy, dd2 * cx - dd0 * cz, dd0 * cy - dd1 * cx         # d_dot x c
    n0, n1, n2 = -dz * cd1, dz * cd0, dx * cd1 - dy * cd0                              # d x c_dot (c_dot_z = 0)
    out[5] = cd0 * v0 + cd1 * v1 + (m0 + n0) * w0 + (m1 + n1) * w1 + (m2 + n2) * w2   # Eq. 16a


@warm_with((A1,))
@kernel
def quaternion_from_q(q):
    """Unit quaternion (x, y, z, w), w >= 0, of R = Rz(alpha) Rx(beta) Ry(lambda): the product qz qx qy."""
    ca, sa = math.cos(0.5 * q[0]), math.sin(0.5 * q[0])
    cb, sb = math.cos(0.5 * q[1]), math.sin(0.5 * q[1])
    cl, sl = math.cos(0.5 * q[2]), math.sin(0.5 * q[2])
    x1, y1, z1, w1 = ca * sb, sa * sb, sa * cb, ca * cb                    # qz qx
    x, y, z, w = x1 * cl - z1 * sl, y1 * cl + w1 * sl, z1 * cl + x1 * sl, w1 * cl - y1 * sl
    if w < 0.0:
        return -x, -y, -z, -w
    return x, y, z, w


@kernel
def q_from_position_quaternion(E, px, py, pz, x, y, z, w):
    """(alpha, beta, lambda, Yo, Zo, Xo residual) of a position and a unit quaternion xyzw: the Z-X-Y decomposition
    of R (Eq. 4a, |beta| <= pi/2) and o_x - (E - Yo) tan(alpha) (Eq. 4c). The caller checks the domain first."""
    R01, R11, R21 = 2.0 * (x * y - z * w), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + x * w)
    R20, R22 = 2.0 * (x * z - y * w), 1.0 - 2.0 * (x * x + y * y)
    alpha = math.atan2(-R01, R11)
    beta = math.atan2(R21, math.hypot(R01, R11))
    lam = math.atan2(-R20, R22)
    return alpha, beta, lam, py, pz, px - (E - py) * math.tan(alpha)


@kernel
def pose_distance(e, qa, qb):
    """Unit-free distance between poses: angles in rad, Yo and Zo divided by the platform radius e."""
    d0, d1, d2, d3, d4 = qa[0] - qb[0], qa[1] - qb[1], qa[2] - qb[2], (qa[3] - qb[3]) / e, (qa[4] - qb[4]) / e
    return math.sqrt(d0 * d0 + d1 * d1 + d2 * d2 + d3 * d3 + d4 * d4)
