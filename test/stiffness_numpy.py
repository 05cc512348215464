"""The previous numpy implementation of core.stiffness (before the kernel, commit ad458ad), kept as the independent
reference of test/test_stiffness_kernel.py and as the "numpy path" of benchmarks/bench_stiffness.py: the same
formulas written on (..., 6, 6) arrays with numpy (einsum, inv, solve, eigh) and the closed-form 3x3 eigen-solution
of the single-pose path. Only the chain (solve_inverse, J, the pose) comes from the package.

numpy_stiffness_at / numpy_stiffness return core.stiffness.Stiffness (its under_force_* properties are the
kernel's: reference_under_force is the numpy figure); numpy_stiffness_batch returns core.stiffness.StiffnessBatch.
"""
from __future__ import annotations

import math
from typing import Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from upu5dof_ros.core.errors import InputShapeError, SingularPoseError
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.kernels import layout
from upu5dof_ros.core.linalg import cross, hat
from upu5dof_ros.core.mass import MassModel
from upu5dof_ros.core.pose import pose_from_q, validate_q
from upu5dof_ros.core.solution import InverseSolution
from upu5dof_ros.core.solve import PoseSolver, solve_inverse, solve_inverse_batch, with_mass
from upu5dof_ros.core.stiffness import Stiffness, StiffnessBatch, StiffnessModel, singular_reason
from upu5dof_ros.core.tool import Tool
from upu5dof_ros.core.validation import as_array, one_vector


def _wrench(wrench: ArrayLike) -> NDArray[np.float64]:
    return as_array(one_vector(wrench, 6, "wrench"), 6, "wrench")


# --- the formulas, on (..., 6, 6) arrays: one pose or a batch --------------------------------------------------

def _outer(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    return a[..., :, None] * b[..., None, :]


def _t(X: NDArray[np.float64]) -> NDArray[np.float64]:
    return X.swapaxes(-1, -2)


def tip_map(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """A^-1 (..., 6, 6) = [[I, [r]x], [0, I]]: a twist at the tip p = o + r -> the same twist at o."""
    Ainv = np.zeros(r.shape[:-1] + (6, 6))
    Ainv[..., range(6), range(6)] = 1.0
    Ainv[..., 0:3, 3:6] = hat(r)
    return Ainv


def load_term(geom: Geometry, q, J, s, legs, f) -> NDArray[np.float64]:
    """G = -sum_i f_i H_i (..., 6, 6): q (..., 5), J (..., 6, 6), s (..., 3, 3) rows e_i = R a_i^m, legs (..., 3),
    efforts f (..., 6). H_i[a, b] = d/d(x_b) of row i's entry a (the row taken at the displaced pose)."""
    ca, sa, cb, tb = np.cos(q[..., 0]), np.sin(q[..., 0]), np.cos(q[..., 1]), np.tan(q[..., 1])
    zero, one = np.zeros_like(ca), np.ones_like(ca)
    d = J[..., 0:3, 0:3]                                           # delta_i (rows)
    P = np.eye(3) - d[..., :, :, None] * d[..., :, None, :]        # (..., 3, 3, 3) per leg
    S = hat(s)
    PS = P @ S
    w = (f[..., 0:3] / legs)[..., :, None, None]
    H = np.empty(d.shape[:-2] + (3, 6, 6))                          # the legs' length Hessians times f_i / 1
    H[..., 0:3, 0:3], H[..., 0:3, 3:6] = w * P, -w * PS
    H[..., 3:6, 0:3] = -_t(w * PS)
    ds = np.einsum("...j,...j->...", d, s)[..., None, None]
    H[..., 3:6, 3:6] = -w * (S @ PS) + f[..., 0:3, None, None] * (_outer(s, d) - ds * np.eye(3))
    G = H.sum(axis=-3)
    G -= (f[..., 1] / legs[..., 1])[..., None, None] * _outer(J[..., 5, :], J[..., 5, :])  # r2 = sqrt(l^2 - u^2)
    qa, qb = np.stack([sa * tb, -ca * tb, one], -1), np.stack([ca, sa, zero], -1)
    da_qa, db_qa = np.stack([ca * tb, sa * tb, zero], -1), np.stack([sa, -ca, zero], -1) / (cb * cb)[..., None]
    da_ql = np.stack([-ca, -sa, zero], -1) / cb[..., None]
    db_ql = np.stack([-sa, ca, zero], -1) * (tb / cb)[..., None]
    Ha = _outer(da_qa, qa) + _outer(db_qa, qb)                      # alpha's Hessian (rotation block)
    Hl = _outer(da_ql, qa) + _outer(db_ql, qb)
    kappa = -(geom.E - q[..., 3]) / ca                              # c_perp . (o - A2)
    G[..., 3:6, 3:6] += (f[..., 3] + f[..., 5] * kappa)[..., None, None] * Ha + f[..., 4, None, None] * Hl
    Cv = np.stack([-sa, ca, zero], -1)                              # u's Hessian: c_perp (x) q_alpha, both ways
    cross_term = f[..., 5, None, None] * _outer(Cv, qa)
    G[..., 0:3, 3:6] += cross_term
    G[..., 3:6, 0:3] += _t(cross_term)
    return -G


def lever_term(force: NDArray[np.float64], r: NDArray[np.float64]) -> NDArray[np.float64]:
    """M (..., 6, 6) = [[0, 0], [0, [F]x [r]x]]: the change of r x F about o as r = R d turns with the platform."""
    M = np.zeros(r.shape[:-1] + (6, 6))
    M[..., 3:6, 3:6] = _outer(r, force) - np.einsum("...j,...j->...", force, r)[..., None, None] * np.eye(3)
    return M


def _weakest(C_tool, K_tool):
    """(min stiffness, direction) of the tip under a pure force and with the rotation held, over a batch (numpy's
    eigh on the symmetric parts; `_weakest_one` is the closed form of one pose)."""
    lam, vec = np.linalg.eigh(_sym(C_tool[..., 0:3, 0:3]))          # ascending
    i = np.where(lam[..., 0] > 0.0, 2, 0)[..., None]  # the largest compliance; a negative one (unstable) first
    force_k = 1.0 / np.take_along_axis(lam, i, -1)[..., 0]
    force_u = np.take_along_axis(vec, i[..., None, :], -1)[..., 0]
    kl, kv = np.linalg.eigh(_sym(K_tool[..., 0:3, 0:3]))
    return force_k, _signed(force_u), kl[..., 0], _signed(kv[..., :, 0])


def _sym(X):
    return 0.5 * (X + _t(X))


def _signed(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """A unit direction with its largest component positive (eigenvectors have no sign of their own)."""
    big = np.take_along_axis(u, np.argmax(np.abs(u), axis=-1)[..., None], -1)
    return u * np.where(big < 0.0, -1.0, 1.0)


def _eig3(M, want_low: bool = True) -> Tuple[float, float, list]:
    """(smallest, largest eigenvalue, the unit eigenvector of the smallest (want_low) or of the largest) of the
    symmetric part of a 3x3 (nested lists), in closed form (trigonometric roots; the eigenvector from the largest
    cross product of two rows of M - lambda I, its largest component positive); numpy's eigh where the wanted one
    is (nearly) double. The other extreme eigenvalue is only as exact as the closed form (~1e-8 relative next to a
    double root): the callers use it for a sign."""
    a, d, f = M[0][0], M[1][1], M[2][2]
    b, c, e = 0.5 * (M[0][1] + M[1][0]), 0.5 * (M[0][2] + M[2][0]), 0.5 * (M[1][2] + M[2][1])
    q = (a + d + f) / 3.0
    p = math.sqrt(((a - q) ** 2 + (d - q) ** 2 + (f - q) ** 2 + 2.0 * (b * b + c * c + e * e)) / 6.0)
    if p > 1e-6 * max(abs(a), abs(d), abs(f), 1e-300):
        A, D, F, B, C, E = (a - q) / p, (d - q) / p, (f - q) / p, b / p, c / p, e / p
        half_det = 0.5 * (A * (D * F - E * E) - B * (B * F - E * C) + C * (B * E - D * C))
        phi = math.acos(min(1.0, max(-1.0, half_det))) / 3.0
        low, high = q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0), q + 2.0 * p * math.cos(phi)
        lam = low if want_low else high
        r0, r1, r2 = (a - lam, b, c), (b, d - lam, e), (c, e, f - lam)
        best, size = None, 0.0
        for u, v in ((r0, r1), (r0, r2), (r1, r2)):
            w = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
            n = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
            if n > size:
                best, size = w, n
        if size > (1e-4 * p * p) ** 2:               # else a (near) double root: the rows give no line
            s = 1.0 / math.sqrt(size) if max(best, key=abs) > 0.0 else -1.0 / math.sqrt(size)
            return low, high, [best[0] * s, best[1] * s, best[2] * s]
    lam, vec = np.linalg.eigh(np.array([[a, b, c], [b, d, e], [c, e, f]]))
    return float(lam[0]), float(lam[2]), _signed(vec[:, 0 if want_low else 2]).tolist()


def _weakest_one(C_tool):
    """The force figure of _weakest for one pose, in closed form (the single-pose path)."""
    Ct = C_tool[0:3, 0:3].tolist()
    c_min, c_max, u = _eig3(Ct, want_low=False)
    if c_min > 0.0:                                   # positive definite: the largest compliance is the weakest
        return 1.0 / c_max, np.array(u)
    return 1.0 / c_min, np.array(_eig3(Ct)[2])        # a load-made negative compliance: unstable


def figures(geom, model: StiffnessModel, tool: Tool, q, J, R, s, legs, wrench=None, preload=None):
    """(K_o, K_tool, C_tool, deflection, load term, efforts, tip offset r) of poses (one or a batch) from their
    chain terms: q, J, R, s (rows e_i = R a_i^m), legs; `wrench` [F; T about the tip] (..., 6) or None, `preload`
    extra efforts (the weights) or None."""
    k = model.k[:, None]
    r = R @ np.asarray(tool.offset)
    Jt = J.copy()                                                 # J A^-1: the coordinates' rates per tip twist
    Jt[..., 3:6] += J[..., 0:3] @ hat(r)
    K_o = _t(J) @ (k * J)
    if wrench is None and preload is None:
        Jt_inv = np.linalg.inv(Jt)                                # C_tool = Jt^-1 diag(1/k) Jt^-T
        return K_o, _t(Jt) @ (k * Jt), (Jt_inv / model.k) @ _t(Jt_inv), None, None, None, r
    W = np.zeros(r.shape[:-1] + (6,)) if wrench is None else np.broadcast_to(wrench, r.shape[:-1] + (6,))
    W_o = W.copy()
    W_o[..., 3:6] += cross(r, W[..., 0:3])                        # the same load about o
    f = -np.linalg.solve(_t(J), W_o[..., None])[..., 0]            # J^T f + W_o = 0 (Eq. 12b)
    if preload is not None:
        f = f + preload
    L = load_term(geom, q, J, s, legs, f) - lever_term(W[..., 0:3], r)
    K_o = K_o + L
    Ainv = tip_map(r)
    K_tool = _t(Ainv) @ K_o @ Ainv
    C_tool = np.linalg.inv(K_tool)
    defl = None if wrench is None else (C_tool @ W[..., :, None])[..., 0]
    return K_o, K_tool, C_tool, defl, L, f, r


def numpy_stiffness_at(solution: InverseSolution, model: StiffnessModel, tool: Tool, wrench: ArrayLike | None = None,
                 preload: ArrayLike | None = None) -> Stiffness:
    """The stiffness figures of a solved pose (solve_inverse without a wrench): the lean path of `stiffness`.
    wrench: [F; T] (6,) at the tool tip, base frame; preload: efforts of other loads (the weights) or None."""
    if not solution.regular:
        raise SingularPoseError(singular_reason(solution.ik.q))
    W = None if wrench is None else _wrench(wrench)
    buf = solution.buffer
    R, o = buf[layout.CX_R:layout.CX_R + 9].reshape(3, 3), buf[layout.CX_O:layout.CX_O + 3]
    if W is None and preload is None:                # the chain's terms for the load term are not needed
        q = s = legs = None
    else:
        ik = solution.ik
        q, s, legs = ik.q, ik.e, ik.legs
    K_o, K_tool, C_tool, defl, L, f, r = figures(solution.geometry, model, tool, q, solution.J, R, s, legs, W,
                                                  preload)
    bk, _, bu = _eig3(K_tool[0:3, 0:3].tolist())
    return Stiffness(K_o, K_tool, C_tool, bk, np.array(bu), o + r, defl, L, f)


def numpy_stiffness(geom: Geometry, model: StiffnessModel, tool: Tool, q: ArrayLike, wrench: ArrayLike | None = None,
              mass: MassModel | None = None) -> Stiffness:
    """K at o and at the tool tip, C_tool, the weakest direction and the tip's deflection at pose q (5,).

    wrench: [F; T] (6,) applied at the tool tip (force at p = o + R d, torque about p; base frame), or None. With a
    wrench or a mass model (the weights preload the springs) K has the load term. SingularPoseError at a singular
    pose; NonFiniteInputError / InputShapeError for bad q or wrench."""
    W = None if wrench is None else _wrench(wrench)
    weighed = mass is not None and not mass.is_static
    sol = solve_inverse(geom, q, mass=mass if weighed else None)
    return numpy_stiffness_at(sol, model, tool, W, sol.efforts if weighed and sol.regular else None)


def _chain_batch(geom: Geometry, Q: NDArray[np.float64], mass: Optional[MassModel]):
    """(J, o, R, s, legs, gravity efforts or None, regular) of N poses in one parallel pass."""
    if mass is None:
        b = solve_inverse_batch(geom, Q)
        J, legs, regular, pre = b.J, b.actuators[:, 0:3], b.regular, None
    else:
        inp = np.zeros((len(Q), layout.CI_SIZE))
        inp[:, layout.CI_Q:layout.CI_Q + 5] = Q
        b = PoseSolver(geom, mass=mass).solve_rows(with_mass(inp, mass))
        J = b.buffer[:, layout.CX_J:layout.CX_J + 36].reshape(-1, 6, 6)
        legs, regular, pre = b.buffer[:, layout.CX_LEGS:layout.CX_LEGS + 3], b.regular, b.efforts
    o, R = pose_from_q(geom, Q)
    return J, o, R, R @ geom.platform_joints.T, legs, pre, regular


def numpy_stiffness_batch(geom: Geometry, model: StiffnessModel, tool: Tool, q: ArrayLike,
                          wrench: ArrayLike | None = None, mass: MassModel | None = None) -> StiffnessBatch:
    """stiffness() for poses q (N, 5) in vectorised numpy over one parallel chain pass (one wrench (6,) at the tip
    for all, or (N, 6)); singular poses are not refused but flagged (`regular` False, their figures NaN)."""
    Q = validate_q(q)
    if Q.ndim != 2:
        raise InputShapeError(f"stiffness_batch takes poses (N, 5), got shape {Q.shape}")
    W = None if wrench is None else np.broadcast_to(as_array(wrench, 6, "wrench"), (len(Q), 6))
    weighed = mass is not None and not mass.is_static
    J, o, R, s, legs, pre, regular = _chain_batch(geom, Q, mass if weighed else None)
    J = np.where(regular[:, None, None], J, np.eye(6))             # a stand-in where singular (masked below)
    s = np.swapaxes(s, -1, -2)
    K_o, K_tool, C_tool, defl, L, _, r = figures(geom, model, tool, Q, J, R, s, legs, W, pre)
    fk, fu, bk, bu = _weakest(C_tool, K_tool)
    bad = ~regular
    for x in (K_o, K_tool, C_tool, fk, fu, bk, bu, defl, L):
        if x is not None:
            x[bad] = np.nan
    return StiffnessBatch(K_o=K_o, K_tool=K_tool, C_tool=C_tool, min_translational_stiffness=bk,
                          weakest_direction=bu, under_force_stiffness=fk, under_force_direction=fu, tip=o + r,
                          regular=regular, deflection=defl, load_term=L)


def reference_under_force(C_tool) -> Tuple[float, NDArray[np.float64]]:
    """(stiffness, direction) of the tip under a pure force: the old Stiffness.under_force_* (closed form)."""
    return _weakest_one(C_tool)
