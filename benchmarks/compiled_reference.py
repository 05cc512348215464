"""A compiled (numba) reference of the inverse chain: IK + J + statics + V^T H V, one pose per loop iteration.

Same vector definitions as upu5dof_ros.core (Eqs. 2-12b, the vector form of V^T H V); it is the practical speed
limit for this math on one core. bench_core.py checks it against the core before timing it.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def _solve6(M, b, x):
    """Gaussian elimination with partial pivoting on a copy (6x6)."""
    A = np.empty((6, 7))
    for i in range(6):
        for j in range(6):
            A[i, j] = M[i, j]
        A[i, 6] = b[i]
    for k in range(6):
        p = k
        for i in range(k + 1, 6):
            if abs(A[i, k]) > abs(A[p, k]):
                p = i
        if p != k:
            for j in range(7):
                A[k, j], A[p, j] = A[p, j], A[k, j]
        for i in range(k + 1, 6):
            f = A[i, k] / A[k, k]
            for j in range(k, 7):
                A[i, j] -= f * A[k, j]
    for k in range(5, -1, -1):
        s = A[k, 6]
        for j in range(k + 1, 6):
            s -= A[k, j] * x[j]
        x[k] = s / A[k, k]


@njit(cache=True)
def inverse_chain(q, V, W, E, base, plat, out_legs, out_J, out_f, out_bias):
    """For every pose k: legs (N, 3), J (N, 6, 6), efforts (N, 6) = -(J^T)^-1 W, bias (N, 6) = V^T H V."""
    n = q.shape[0]
    e_i = np.empty(3)
    d = np.empty(3)
    tmp = np.empty(3)
    JT = np.empty((6, 6))
    rhs = np.empty(6)
    x = np.empty(6)
    for k in range(n):
        al, be, la, Yo, Zo = q[k, 0], q[k, 1], q[k, 2], q[k, 3], q[k, 4]
        ca, sa, cb, sb, cl, sl = math.cos(al), math.sin(al), math.cos(be), math.sin(be), math.cos(la), math.sin(la)
        tb = sb / cb
        xr0, xr1, xr2 = ca * cl - sa * sb * sl, sa * cl + ca * sb * sl, -cb * sl
        yr0, yr1, yr2 = -sa * cb, ca * cb, sb
        K = E - Yo
        o0, o1, o2 = K * sa / ca, Yo, Zo
        v0, v1, v2, w0, w1, w2 = V[k, 0], V[k, 1], V[k, 2], V[k, 3], V[k, 4], V[k, 5]
        for i in range(3):
            mx, my = plat[i, 0], plat[i, 1]
            e_i[0] = xr0 * mx + yr0 * my
            e_i[1] = xr1 * mx + yr1 * my
            e_i[2] = xr2 * mx + yr2 * my
            d[0] = e_i[0] + o0 - base[i, 0]
            d[1] = e_i[1] + o1 - base[i, 1]
            d[2] = e_i[2] + o2 - base[i, 2]
            r = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
            out_legs[k, i] = r
            d[0] /= r
            d[1] /= r
            d[2] /= r
            _cross(e_i, d, tmp)
            for j in range(3):
                out_J[k, i, j] = d[j]
                out_J[k, i, 3 + j] = tmp[j]
            # bias: delta.(w x (w x e)) + (|va|^2 - (delta.va)^2) / r, va = v + w x e
            we0, we1, we2 = w1 * e_i[2] - w2 * e_i[1], w2 * e_i[0] - w0 * e_i[2], w0 * e_i[1] - w1 * e_i[0]
            wwe0, wwe1, wwe2 = w1 * we2 - w2 * we1, w2 * we0 - w0 * we2, w0 * we1 - w1 * we0
            va0, va1, va2 = v0 + we0, v1 + we1, v2 + we2
            dv = d[0] * va0 + d[1] * va1 + d[2] * va2
            out_bias[k, i] = d[0] * wwe0 + d[1] * wwe1 + d[2] * wwe2 + (va0 * va0 + va1 * va1 + va2 * va2 - dv * dv) / r
        for j in range(6):
            out_J[k, 3, j] = 0.0
            out_J[k, 4, j] = 0.0
        out_J[k, 3, 3], out_J[k, 3, 4], out_J[k, 3, 5] = sa * tb, -ca * tb, 1.0
        out_J[k, 4, 3], out_J[k, 4, 4] = -sa / cb, ca / cb
        t = K / (ca * cb)
        dd0, dd1, dd2 = t * yr0, t * yr1, t * yr2
        out_J[k, 5, 0], out_J[k, 5, 1], out_J[k, 5, 2] = ca, sa, 0.0
        out_J[k, 5, 3], out_J[k, 5, 4], out_J[k, 5, 5] = dd1 * 0.0 - dd2 * sa, dd2 * ca - dd0 * 0.0, dd0 * sa - dd1 * ca
        ad = sa * tb * w0 - ca * tb * w1 + w2
        bd = ca * w0 + sa * w1
        s_ = sa * w0 - ca * w1
        out_bias[k, 3] = ad * (ca * tb * w0 + sa * tb * w1) + bd * s_ / (cb * cb)
        out_bias[k, 4] = ad * (-ca * w0 - sa * w1) / cb + bd * tb * (-sa * w0 + ca * w1) / cb
        cd0, cd1 = -sa * ad, ca * ad
        ddot0 = -K / (ca * ca) * ad + sa / ca * v1
        ddot1 = -v1
        ddot2 = K * (sa / ca) * tb / ca * ad + K / (ca * cb * cb) * bd - tb / ca * v1
        m0, m1, m2 = ddot1 * 0.0 - ddot2 * sa, ddot2 * ca - ddot0 * 0.0, ddot0 * sa - ddot1 * ca
        n0, n1, n2 = dd1 * 0.0 - dd2 * cd1, dd2 * cd0 - dd0 * 0.0, dd0 * cd1 - dd1 * cd0
        out_bias[k, 5] = cd0 * v0 + cd1 * v1 + (m0 + n0) * w0 + (m1 + n1) * w1 + (m2 + n2) * w2
        for i in range(6):
            rhs[i] = -W[k, i]
            for j in range(6):
                JT[i, j] = out_J[k, j, i]
        _solve6(JT, rhs, x)
        for i in range(6):
            out_f[k, i] = x[i]


def run(geom, q, V, W):
    n = len(q)
    legs, J, f, bias = np.empty((n, 3)), np.empty((n, 6, 6)), np.empty((n, 6)), np.empty((n, 6))
    inverse_chain(q, V, W, geom.E, geom.base_joints, geom.platform_joints, legs, J, f, bias)
    return legs, J, f, bias
