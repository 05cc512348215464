"""The paper's workspace construction (Section 6, Steps 1-13), computed instead of drawn in SolidWorks.

For theta (the angle between r2 and the platform's y axis), r2 = r_max (upper surfaces) or r_min (lower), r1 = r_min
or r_max, r3 = r_min + j dr (j = 0 .. n1 - 1) and alpha swept over its limits, the pose is solved from
  * the UPU leg: delta2 = cos(theta2) u + sin(theta2) Z with u = Rz(alpha) Y and theta2 = beta + theta (r2 meets y
    at theta; y = cos(beta) u + sin(beta) Z), so a2 = A2 + r2 delta2 and o = a2 - e y are functions of beta;
  * legs 1 and 3: at fixed beta, r_i^2 = A + B cos(lambda) + C sin(lambda) (`_leg_sinusoids`), so leg 1 gives
    lambda in closed form (two branches) and leg 3 leaves one equation in beta, solved by bracketing + bisection.
Each solution is a point o of a curve c_j; the curves over j form the surfaces S_ul1, S_ul2, S_ll1, S_ll2 of the
paper for each theta (the mirror about O-YZ comes from sweeping alpha over negative values too).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.geometry import Geometry, Limits
from ..core.pose import position_from_q


def _leg_sinusoids(geom: Geometry, alpha, beta, o):
    """A, B, C (..., 3) with r_i^2 = A + B cos(lambda) + C sin(lambda) at fixed alpha, beta, o (..., 3)."""
    ca, sa, cb, sb = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta)
    d = o[..., None, :] - geom.base_joints                        # o - A_i, (..., 3, 3)
    # w = Rx(beta)^T Rz(alpha)^T (o - A_i)
    wx = ca[..., None] * d[..., 0] + sa[..., None] * d[..., 1]
    wy0 = -sa[..., None] * d[..., 0] + ca[..., None] * d[..., 1]
    wy = cb[..., None] * wy0 + sb[..., None] * d[..., 2]
    wz = -sb[..., None] * wy0 + cb[..., None] * d[..., 2]
    mx, my = geom.platform_joints[:, 0], geom.platform_joints[:, 1]
    A = np.einsum("...ij,...ij->...i", d, d) + geom.e**2 + 2 * wy * my
    return A, 2 * wx * mx, -2 * wz * mx


THETAS_DEG = (60.0, 75.0, 90.0, 135.0, 160.0)


@dataclass
class Surface:
    theta_deg: float
    r1: float
    r2: float
    q: np.ndarray        # (k, 5) poses on the surface
    points: np.ndarray   # (k, 3) positions of o


def _o_of_beta(geom: Geometry, alpha, beta, r2, theta):
    ca, sa = np.cos(alpha), np.sin(alpha)
    th2 = beta + theta
    u = np.stack([-sa, ca, np.zeros_like(ca)], -1)
    Z = np.array([0.0, 0.0, 1.0])
    y = np.cos(beta)[..., None] * u + np.sin(beta)[..., None] * Z
    a2 = geom.base_joints[1] + r2 * (np.cos(th2)[..., None] * u + np.sin(th2)[..., None] * Z)
    return a2 - geom.e * y


def _leg3_residual(geom, alpha, beta, r1, r2, r3, theta, branch):
    """r3(q)^2 - r3^2 with lambda from leg 1 (branch +-1); NaN where leg 1 has no lambda."""
    o = _o_of_beta(geom, alpha, beta, r2, theta)
    A, B, C = _leg_sinusoids(geom, alpha, beta, o)
    rho, phi = np.hypot(B[..., 0], C[..., 0]), np.arctan2(C[..., 0], B[..., 0])
    with np.errstate(invalid="ignore", divide="ignore"):
        lam = phi + branch * np.arccos((r1**2 - A[..., 0]) / rho)
    lam = np.angle(np.exp(1j * lam))
    return A[..., 2] + B[..., 2] * np.cos(lam) + C[..., 2] * np.sin(lam) - r3**2, lam, o


def solve_points(geom: Geometry, limits: Limits, alpha: float, r1: float, r2: float, r3: float, theta: float,
                 n_beta: int = 241, iterations: int = 45):
    """Every pose q with legs (r1, r2, r3), motor angle alpha and angle theta between r2 and y, within the limits."""
    out = []
    beta = np.linspace(*limits.beta, n_beta)
    al = np.full_like(beta, alpha)
    for branch in (1.0, -1.0):
        f, _, _ = _leg3_residual(geom, al, beta, r1, r2, r3, theta, branch)
        s = np.flatnonzero(np.isfinite(f[:-1]) & np.isfinite(f[1:]) & (np.sign(f[:-1]) != np.sign(f[1:])))
        lo, hi = beta[s], beta[s + 1]
        flo = f[s]
        for _ in range(iterations):                         # bisection, vectorised over brackets
            mid = 0.5 * (lo + hi)
            fm, _, _ = _leg3_residual(geom, np.full_like(mid, alpha), mid, r1, r2, r3, theta, branch)
            left = np.sign(fm) == np.sign(flo)
            lo, flo = np.where(left, mid, lo), np.where(left, fm, flo)
            hi = np.where(left, hi, mid)
        b = 0.5 * (lo + hi)
        res, lam, o = _leg3_residual(geom, np.full_like(b, alpha), b, r1, r2, r3, theta, branch)
        ok = np.isfinite(res) & (np.abs(res) < 1e-9) & (lam >= limits.lambda_[0]) & (lam <= limits.lambda_[1])
        for k in np.flatnonzero(ok):
            out.append([alpha, b[k], lam[k], o[k, 1], o[k, 2]])
    return np.array(out).reshape(-1, 5)


def paper_surfaces(geom: Geometry, limits: Limits, thetas_deg=THETAS_DEG, dr: float = 0.05, n_alpha: int = 25):
    """Surfaces for each theta and (r1, r2) in {r_min, r_max} x {r_max (upper), r_min (lower)}, r3 stepped by dr."""
    r3s = np.arange(limits.leg_min, limits.leg_max - 1e-12, dr)
    alphas = np.linspace(*limits.alpha, n_alpha)
    surfaces = []
    for th in thetas_deg:
        for r2 in (limits.leg_max, limits.leg_min):
            for r1 in (limits.leg_min, limits.leg_max):
                qs = [solve_points(geom, limits, a, r1, r2, r3, np.radians(th)) for a in alphas for r3 in r3s]
                q = np.vstack(qs) if qs else np.zeros((0, 5))
                pts = position_from_q(geom, q)                     # Eq. 4c
                surfaces.append(Surface(th, r1, r2, q, pts))
    return surfaces
