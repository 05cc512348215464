"""The identification Jacobian (kinematic calibration): how the measured frame's predicted pose moves with each
calibration parameter, exactly (no finite differences), for many measurements at once.

Each joint's error is a rigid motion C_k of its nominal screw (parameters.joint_motion), so the calibrated joint is
g_k = C_k exp(xi_k j_k) C_k^-1; a change dC_k C_k^-1 = zeta (a twist: from a complex-step derivative of the small
function C_k(p), exact to rounding) changes g_k by dg_k g_k^-1 = zeta - Ad(g_k) zeta, so the chain G moves by the
spatial twist Ad(P_k) zeta - Ad(P_k+1) zeta (P_k = g_0 ... g_k-1, kernels.calibrated.prefixes). The measured frame
T = G H moves by Ad(G) zeta_H for a change of H; an encoder offset moves its joint (the joint's spatial screw). The
passive angles follow from the two SPS closures by the implicit function theorem: d theta = -F_theta^-1 dF.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..geometry import Geometry
from ..kernels import calibrated as kernel
from ..kernels.layout import (CAL_ALPHA, CAL_AXES, CAL_BASE_BALLS, CAL_HOME_BALLS, CAL_HOME_T, CAL_LAMBDA,
                              CAL_POINTS, CAL_R2, CAL_THETA2, CAL_THETA3)
from . import parameters as table

#: Complex-step size: the derivative is Im f(p + i h) / h, exact to rounding for any small h.
_STEP = 1e-30


def _twist_of(R, t, dR, dt):
    """(omega, v) of dC C^-1 for C = (R, t): omega = vee(dR R^T), v = dt - omega x t."""
    W = dR @ R.T
    w = np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) * 0.5
    return np.concatenate([w, dt - np.cross(w, t)])


def parameter_twists(geom: Geometry, p: NDArray[np.float64]) -> NDArray[np.float64]:
    """(SIZE, 6): for each parameter of a joint's motion C_k or of the measured frame H, the twist dC C^-1 per unit
    change (zero for the balls and the offsets, which enter otherwise)."""
    out = np.zeros((table.SIZE, 6))
    t0 = table.home_origin(geom)
    for c in range(table.SIZE):
        name = table.NAMES[c].rsplit(".", 1)[0]
        pc = p.astype(complex)
        pc[c] += 1j * _STEP
        if name == "frame.position" or name == "frame.rotation":
            R, t = table.frame_motion(pc)
            t = t + t0
        else:
            joint = next((k for k, (n, _, _) in enumerate(table.JOINTS) if name.startswith(n + ".")), None)
            if joint is None:
                continue
            R, t = table.joint_motion(geom, pc, joint)
        out[c] = _twist_of(R.real, np.real(t), R.imag / _STEP, np.imag(t) / _STEP)
    return out


def _adjoint(T, twist):
    """Ad(T) twist for T (..., 3, 4) and twist (..., 6) or (..., m, 6): (R w, t x R w + R v)."""
    R, t = T[..., :3, :3], T[..., :3, 3]
    w = np.einsum("...ij,...kj->...ki", R, twist[..., :3])
    v = np.einsum("...ij,...kj->...ki", R, twist[..., 3:])
    return np.concatenate([w, np.cross(t[..., None, :], w) + v], axis=-1)


def _point_velocity(twist, x):
    """Velocity of the point x (..., 3) under spatial twists (..., m, 6): v + w x x."""
    return twist[..., 3:] + np.cross(twist[..., :3], x[..., None, :])


def pose_jacobian(geom: Geometry, p: NDArray[np.float64], cal: NDArray[np.float64], joints: NDArray[np.float64]
                  ) -> NDArray[np.float64]:
    """(N, 6, SIZE): d(origin of the measured frame (3), its rotation as a base-frame turn (3)) / d p at the chain
    states `joints` (N, 5) (alpha, theta2, r2, theta3, lambda) that solve the closures of the model cal = pack(p)."""
    n = len(joints)
    pre = np.empty((n, 6, 3, 4))
    for i in range(n):
        kernel.prefixes(cal, joints[i], pre[i])
    axes0, points0 = cal[CAL_AXES:CAL_AXES + 15].reshape(5, 3), cal[CAL_POINTS:CAL_POINTS + 15].reshape(5, 3)
    W = np.einsum("nkij,kj->nki", pre[:, :5, :, :3], axes0)                        # (N, 5, 3) joint axes now
    P = np.einsum("nkij,kj->nki", pre[:, :5, :, :3], points0) + pre[:, :5, :, 3]    # points on them
    screws = np.concatenate([W, np.cross(P, W)], axis=-1)                         # spatial screws (w, p x w)
    screws[:, CAL_R2] = np.concatenate([np.zeros((n, 3)), W[:, CAL_R2]], axis=-1)
    G = pre[:, 5]
    RG, tG = G[:, :, :3], G[:, :, 3]
    origin = np.einsum("nij,j->ni", RG, cal[CAL_HOME_T:CAL_HOME_T + 3]) + tG
    balls0 = cal[CAL_HOME_BALLS:CAL_HOME_BALLS + 6].reshape(2, 3)
    x = np.einsum("nij,kj->nki", RG, balls0) + tG[:, None, :]                      # (N, 2, 3) platform balls
    u = x - cal[CAL_BASE_BALLS:CAL_BASE_BALLS + 6].reshape(2, 3)
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    zeta = parameter_twists(geom, p)                                              # (SIZE, 6)
    # the direct twist of the chain G, and of T beyond it, per parameter
    tau_G = np.zeros((n, table.SIZE, 6))
    for k, (name, _, _) in enumerate(table.JOINTS):
        cols = [c for c in range(table.SIZE) if table.NAMES[c].startswith(name + ".")]
        tau_G[:, cols] = _adjoint(pre[:, k], np.broadcast_to(zeta[cols], (n, len(cols), 6))) - \
            _adjoint(pre[:, k + 1], np.broadcast_to(zeta[cols], (n, len(cols), 6)))
    off = table.SLICES["offsets"].start
    for reading, joint in ((1, CAL_R2), (3, CAL_ALPHA), (4, CAL_LAMBDA)):
        tau_G[:, off + reading] = screws[:, joint]
    frame = [table.SLICES["frame.position"].start + i for i in range(3)] + \
        [table.SLICES["frame.rotation"].start + i for i in range(3)]
    tau_T = tau_G.copy()
    tau_T[:, frame] = _adjoint(G, np.broadcast_to(zeta[frame], (n, 6, 6)))
    # the closures F_k = |x_k - A_k| - (r_k + offset_k), k = leg 1, leg 3
    dF = np.einsum("nki,nkci->nkc", u, np.stack([_point_velocity(tau_G, x[:, 0]), _point_velocity(tau_G, x[:, 1])],
                                              axis=1))
    for k, name in ((0, "platform_ball_1"), (1, "platform_ball_3")):
        dF[:, k, table.SLICES[name]] += np.einsum("ni,nij->nj", u[:, k], RG)
    for k, name in ((0, "base_ball_1"), (1, "base_ball_3")):
        dF[:, k, table.SLICES[name]] -= u[:, k]
    dF[:, 0, off + 0] -= 1.0
    dF[:, 1, off + 2] -= 1.0
    passive = screws[:, [CAL_THETA2, CAL_THETA3]]                                # (N, 2, 6)
    F_theta = np.stack([np.einsum("nmi,nmi->nm", np.broadcast_to(u[:, k:k + 1], (n, 2, 3)),
                                  _point_velocity(passive, x[:, k])) for k in range(2)], axis=1)   # (N, 2, 2)
    dtheta = -np.linalg.solve(F_theta, dF)                                        # (N, 2, SIZE)
    tau = tau_T + np.einsum("nmc,nmi->nci", dtheta, passive)
    out = np.empty((n, 6, table.SIZE))
    out[:, :3] = np.swapaxes(_point_velocity(tau, origin), 1, 2)
    out[:, 3:] = np.swapaxes(tau[..., :3], 1, 2)
    return out


def joint_values(cal: NDArray[np.float64], readings: NDArray[np.float64], passive: NDArray[np.float64]
                 ) -> NDArray[np.float64]:
    """The chain's joint values (N, 5) from readings (N, 5) and passive angles (N, 2)."""
    j = np.empty((len(readings), 5))
    for i in range(len(readings)):
        kernel.joints_from(cal, readings[i], float(passive[i, 0]), float(passive[i, 1]), j[i])
    return j
