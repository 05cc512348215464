"""Single-pose fast path: the same equations as the batch modules, in plain Python floats.

Why: on small (3-vector, 6x6) problems numpy costs about 1 us per call, and the batch chain makes hundreds of
calls per pose (about 600 us for IK + J + statics + accelerations here), too slow for a 1 kHz node. This module
evaluates the identical vector definitions with `math` (about 10x faster per pose). It is not a second source of
truth: test_scalar checks it against the batch core, which is itself checked against finite differences, the
joint screws and the errata, over thousands of random poses.
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import numpy as np

from .errors import LegLengthError, NonFiniteInputError, PoseDomainError, SingularPoseError
from .geometry import Geometry
from .linalg import SINGULAR_RATIO
from .pose import ANGLE_MARGIN

Vec = Tuple[float, float, float]
_HALF_PI = math.pi / 2 - ANGLE_MARGIN


def cross(a: Sequence[float], b: Sequence[float]) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dot(a: Sequence[float], b: Sequence[float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _finite(values: Sequence[float], what: str) -> List[float]:
    out = [float(x) for x in values]
    if not all(math.isfinite(x) for x in out):
        raise NonFiniteInputError(f"{what} contains NaN or Inf")
    return out


@dataclass
class PoseTerms:
    """Everything Eqs. 2-12a need at one pose: trig values, R's columns, o, a_i, e_i, r_i, delta_i, c, d, Q."""

    q: List[float]
    ca: float
    sa: float
    cb: float
    sb: float
    tb: float
    K: float
    x: Vec
    y: Vec
    o: Vec
    e: List[Vec]
    a: List[Vec]
    legs: List[float]
    delta: List[Vec]
    c: Vec
    d: Vec
    Q: Vec


def pose_terms(geom: Geometry, q: Sequence[float]) -> PoseTerms:
    """Eqs. 2-6 and 11b-11e at one pose q (validated like core.pose.validate_q)."""
    q = _finite(q, "pose parameters q")
    if len(q) != 5:
        raise PoseDomainError(f"pose parameters q must have 5 values, got {len(q)}")
    al, be, la, Yo, Zo = q
    if abs(al) >= _HALF_PI or abs(be) >= _HALF_PI:
        name = "alpha" if abs(al) >= _HALF_PI else "beta"
        raise PoseDomainError(f"|{name}| must be below 90 deg (pi/2 - {ANGLE_MARGIN:g} rad): the 5-DoF "
                              f"parametrisation is singular there")
    ca, sa, cb, sb, cl, sl = math.cos(al), math.sin(al), math.cos(be), math.sin(be), math.cos(la), math.sin(la)
    x = (ca * cl - sa * sb * sl, sa * cl + ca * sb * sl, -cb * sl)          # R[:, 0] (Eq. 4a)
    y = (-sa * cb, ca * cb, sb)                                              # R[:, 1]
    K = geom.E - Yo
    o = (K * sa / ca, Yo, Zo)                                                # Eq. 4c
    e, a, legs, delta = [], [], [], []
    for (mx, my, _), A in zip(geom.platform_joints, geom.base_joints):      # a_i^m has z = 0
        ei = (x[0] * mx + y[0] * my, x[1] * mx + y[1] * my, x[2] * mx + y[2] * my)
        ai = (ei[0] + o[0], ei[1] + o[1], ei[2] + o[2])
        leg = (ai[0] - A[0], ai[1] - A[1], ai[2] - A[2])
        r = math.sqrt(_dot(leg, leg))
        if r <= 1e-9:
            raise LegLengthError("a platform joint coincides with its base joint (leg length <= 1e-09 m)")
        e.append(ei)
        a.append(ai)
        legs.append(r)
        delta.append((leg[0] / r, leg[1] / r, leg[2] / r))
    t = K / (ca * cb)
    d = (t * y[0], t * y[1], t * y[2])
    return PoseTerms(q=q, ca=ca, sa=sa, cb=cb, sb=sb, tb=sb / cb, K=K, x=x, y=y, o=o, e=e, a=a, legs=legs,
                     delta=delta, c=(ca, sa, 0.0), d=d, Q=(o[0] + d[0], o[1] + d[1], o[2] + d[2]))


def jacobian_rows(p: PoseTerms) -> List[List[float]]:
    """J (Eq. 12a) as 6 rows of 6 floats."""
    rows = [[*p.delta[i], *cross(p.e[i], p.delta[i])] for i in range(3)]
    rows.append([0.0, 0.0, 0.0, p.sa * p.tb, -p.ca * p.tb, 1.0])
    rows.append([0.0, 0.0, 0.0, -p.sa / p.cb, p.ca / p.cb, 0.0])
    rows.append([*p.c, *cross(p.d, p.c)])
    return rows


def velocity_bias(p: PoseTerms, V: Sequence[float]) -> List[float]:
    """V^T H V (Eq. 17) from the vector forms, as acceleration.velocity_bias_direct does."""
    v, w = V[0:3], V[3:6]
    out = []
    for i in range(3):
        e, dl = p.e[i], p.delta[i]
        we = cross(w, e)
        va = (v[0] + we[0], v[1] + we[1], v[2] + we[2])
        dv = _dot(dl, va)
        out.append(_dot(dl, cross(w, we)) + (_dot(va, va) - dv * dv) / p.legs[i])
    ca, sa, cb, tb = p.ca, p.sa, p.cb, p.tb
    ad = sa * tb * w[0] - ca * tb * w[1] + w[2]                              # alpha_dot, beta_dot (Eq. 10d)
    bd = ca * w[0] + sa * w[1]
    s = sa * w[0] - ca * w[1]
    out.append(ad * (ca * tb * w[0] + sa * tb * w[1]) + bd * s / cb**2)                       # Eq. 15a
    out.append(ad * (-ca * w[0] - sa * w[1]) / cb + bd * tb * (-sa * w[0] + ca * w[1]) / cb)   # Eq. 15c
    c_dot = (-sa * ad, ca * ad, 0.0)                                          # Eq. 16b
    d_dot = (-p.K / ca**2 * ad + sa / ca * v[1], -v[1],                        # Eq. 16d, corrected
             p.K * (sa / ca) * tb / ca * ad + p.K / (ca * cb**2) * bd - tb / ca * v[1])
    m = cross(d_dot, p.c)
    n = cross(p.d, c_dot)
    out.append(_dot(c_dot, v) + _dot((m[0] + n[0], m[1] + n[1], m[2] + n[2]), w))  # Eq. 16a
    return out


def solve6(M, b: Sequence[float]) -> Tuple[Optional[List[float]], float]:
    """(x with M x = b, det M) for one square system (numpy LU: a few large calls beat Python loops here);
    x is None when M is singular (Hadamard ratio below linalg.SINGULAR_RATIO, the batch code's test)."""
    A = np.asarray(M, dtype=float)
    det = float(np.linalg.det(A))
    norms = float(np.prod(np.sqrt(np.einsum("ij,ij->i", A, A))))
    if norms == 0.0 or abs(det) / norms < SINGULAR_RATIO:
        return None, det
    return np.linalg.solve(A, np.asarray(b, dtype=float)).tolist(), det


def require_regular(x: Optional[List[float]], what: str) -> List[float]:
    if x is None:
        raise SingularPoseError(f"{what} needs J^-1 but J is singular at this pose (|det J| / prod(row norms) < "
                                f"{SINGULAR_RATIO:g})")
    return x


# ---------------------------------------------------------------------------------------------------------------
# Forward displacement for one actuator vector (the method of core.forward, in floats).

_N = 8                               # samples of g: its degree is 3, so 8 samples give its 7 coefficients exactly
_SAMPLES = [(math.cos(2 * math.pi * k / _N), math.sin(2 * math.pi * k / _N)) for k in range(_N)]


def _leg_coefficients(geom: Geometry, act: Sequence[float]):
    r2, alpha, lam = act[1], act[3], act[4]
    ca, sa, cl, sl = math.cos(alpha), math.sin(alpha), math.cos(lam), math.sin(lam)
    out = []
    for i in (0, 2):
        B = [geom.base_joints[1][k] - geom.base_joints[i][k] for k in range(3)]
        Bx, By = ca * B[0] + sa * B[1], -sa * B[0] + ca * B[1]
        mvec = [geom.platform_joints[i][k] - geom.platform_joints[1][k] for k in range(3)]
        px, py, pz = cl * mvec[0] + sl * mvec[2], mvec[1], -sl * mvec[0] + cl * mvec[2]
        k0 = geom.base_side**2 + r2**2 + geom.platform_side**2 - act[i]**2 + 2 * Bx * px
        out.append((k0, 2 * By * py, -2 * By * pz, 2 * r2 * By, 2 * r2 * py, -2 * r2 * pz, 2 * r2 * pz,
                    2 * r2 * py))
    return out


def _abd(L, cb: float, sb: float):
    k0, a1, a2, b0, b1, b2, d1, d2 = L
    return k0 + a1 * cb + a2 * sb, b0 + b1 * cb + b2 * sb, d1 * cb + d2 * sb


def _dabd(L, cb: float, sb: float):
    _, a1, a2, _, b1, b2, d1, d2 = L
    return -a1 * sb + a2 * cb, -b1 * sb + b2 * cb, -d1 * sb + d2 * cb


def forward_solutions(geom: Geometry, act: Sequence[float], round_trip_tol: float, circle_tol: float,
                      continuum_tol: float) -> Tuple[str, List[List[float]], int]:
    """(status, solutions q sorted by beta, number of real solutions with |beta| >= pi/2) for one actuator vector."""
    L1, L3 = _leg_coefficients(geom, act)
    g, scale = [], 0.0
    for cb, sb in _SAMPLES:
        a1, b1, d1 = _abd(L1, cb, sb)
        a3, b3, d3 = _abd(L3, cb, sb)
        nc, ns, det = d1 * a3 - a1 * d3, b3 * a1 - b1 * a3, b1 * d3 - b3 * d1
        g.append(nc * nc + ns * ns - det * det)
        scale = max(scale, nc * nc + ns * ns + det * det)
    if max(abs(v) for v in g) <= continuum_tol * max(scale, 1e-300):
        return "continuum", [], 0
    coef = (np.fft.rfft(g) / _N).tolist()                  # c_0 .. c_4 of g(beta) = sum_m c_m e^{i m beta}
    poly = [coef[3], coef[2], coef[1], coef[0], coef[1].conjugate(), coef[2].conjugate(), coef[3].conjugate()]
    biggest = max(abs(c) for c in poly)
    while poly and abs(poly[0]) <= 1e-12 * biggest:
        poly = poly[1:-1]                                                   # symmetric: drop both ends
    if len(poly) > 1:                                                        # companion-matrix eigenvalues
        n = len(poly) - 1
        C = np.zeros((n, n), dtype=complex)
        C[0, :] = [-c / poly[0] for c in poly[1:]]
        C[range(1, n), range(n - 1)] = 1.0
        roots = np.linalg.eigvals(C)
    else:
        roots = []
    kscale = max(abs(v) for v in (*L1, *L3))
    found: List[List[float]] = []
    outside = []
    for z in roots:
        if abs(abs(z) - 1.0) >= circle_tol:
            continue
        beta = cmath.phase(z)
        a1, b1, d1 = _abd(L1, math.cos(beta), math.sin(beta))
        a3, b3, d3 = _abd(L3, math.cos(beta), math.sin(beta))
        det = b1 * d3 - b3 * d1
        sign = 1.0 if det >= 0 else -1.0
        theta = math.atan2(sign * (b3 * a1 - b1 * a3), sign * (d1 * a3 - a1 * d3))
        beta, theta, res = _newton(L1, L3, beta, theta, 1e-14 * kscale)
        if not res <= 1e-9 * kscale:
            continue
        beta = math.atan2(math.sin(beta), math.cos(beta))
        theta = math.atan2(math.sin(theta), math.cos(theta))
        if abs(beta) >= _HALF_PI:
            if not any(abs(beta - b) < 1e-7 for b in outside):
                outside.append(beta)
            continue
        q = _pose_parameters(geom, act, beta, theta)
        if _round_trip_error(geom, q, act) > round_trip_tol * max(1.0, *act[0:3]):
            continue
        if not any(max(abs(u - v) for u, v in zip(q, s)) < 1e-7 for s in found):
            found.append(q)
    found.sort(key=lambda s: s[1])
    return ("ok" if found else "no_solution"), found, len(outside)


def _newton(L1, L3, beta: float, theta: float, tol: float, iterations: int = 8):
    """Newton on the two leg equations from (beta, theta); stops once max |f_i| <= tol. Returns beta, theta, res."""
    for _ in range(iterations + 1):
        cb, sb, ct, st = math.cos(beta), math.sin(beta), math.cos(theta), math.sin(theta)
        abd1, abd3 = _abd(L1, cb, sb), _abd(L3, cb, sb)
        f = [a + b * ct + d * st for a, b, d in (abd1, abd3)]
        res = max(abs(f[0]), abs(f[1]))
        if res <= tol or _ == iterations:
            break
        fb, ft = [], []
        for L, (a, b, d) in ((L1, abd1), (L3, abd3)):
            da, db, dd = _dabd(L, cb, sb)
            fb.append(da + db * ct + dd * st)
            ft.append(-b * st + d * ct)
        det = fb[0] * ft[1] - fb[1] * ft[0]
        if det == 0.0:
            break
        beta -= (ft[1] * f[0] - ft[0] * f[1]) / det
        theta -= (-fb[1] * f[0] + fb[0] * f[1]) / det
    return beta, theta, res


def _pose_parameters(geom: Geometry, act: Sequence[float], beta: float, theta: float) -> List[float]:
    """q from (beta, theta): o = A2 + r2 (cos theta u + sin theta Z) - e y(beta)."""
    rho = act[1] * math.cos(theta) - geom.e * math.cos(beta)
    h = act[1] * math.sin(theta) - geom.e * math.sin(beta)
    return [float(act[3]), beta, float(act[4]), geom.E + math.cos(act[3]) * rho, h]


def _round_trip_error(geom: Geometry, q: List[float], act: Sequence[float]) -> float:
    """max |r_i(q) - r_i| with r_i = |R a_i^m + o - A_i| evaluated afresh (Eqs. 2, 5a)."""
    al, be, la, Yo, Zo = q
    ca, sa, cb, sb, cl, sl = math.cos(al), math.sin(al), math.cos(be), math.sin(be), math.cos(la), math.sin(la)
    x = (ca * cl - sa * sb * sl, sa * cl + ca * sb * sl, -cb * sl)
    y = (-sa * cb, ca * cb, sb)
    o = ((geom.E - Yo) * sa / ca, Yo, Zo)
    err = 0.0
    for i, ((mx, my, _), A) in enumerate(zip(geom.platform_joints, geom.base_joints)):
        leg = [x[k] * mx + y[k] * my + o[k] - A[k] for k in range(3)]
        err = max(err, abs(math.sqrt(_dot(leg, leg)) - act[i]))
    return err


# ---------------------------------------------------------------------------------------------------------------
# Pose decomposition and conditioning for one pose (as core.pose.position_quaternion_to_q, core.singularity).

def q_from_position_quaternion(geom: Geometry, position: Sequence[float], quat: Sequence[float]
                               ) -> Tuple[List[float], float]:
    """(q, Xo residual in m) of a position and a unit quaternion xyzw (Z-X-Y decomposition of R, Eq. 4a)."""
    x, y, z, w = _finite(quat, "quaternion")
    px, py, pz = _finite(position, "position")
    R01, R11, R21 = 2 * (x * y - z * w), 1 - 2 * (x * x + z * z), 2 * (y * z + x * w)
    R20, R22 = 2 * (x * z - y * w), 1 - 2 * (x * x + y * y)
    alpha, beta = math.atan2(-R01, R11), math.atan2(R21, math.hypot(R01, R11))
    q = [alpha, beta, math.atan2(-R20, R22), py, pz]
    if abs(alpha) >= _HALF_PI or abs(beta) >= _HALF_PI:
        pose_terms(geom, q)                                  # raises the domain error with its message
    return q, px - (geom.E - py) * math.tan(alpha)


def condition_number(geom: Geometry, J) -> float:
    """Unit-free condition number of J (see core.singularity): nondimensionalise with Lc = e, unit rows, SVD."""
    Lc = geom.e
    Jn = np.asarray(J, dtype=float) * np.array([[1.0, 1.0, 1.0, 1 / Lc, 1 / Lc, 1 / Lc]] * 3 +
                                               [[Lc, Lc, Lc, 1.0, 1.0, 1.0]] * 2 + [[1.0, 1.0, 1.0, 1 / Lc, 1 / Lc, 1 / Lc]])
    Jn /= np.sqrt(np.einsum("ij,ij->i", Jn, Jn))[:, None]
    s = np.linalg.svd(Jn, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else math.inf


def quaternion_from_q(q: Sequence[float]) -> Tuple[float, float, float, float]:
    """Unit quaternion (x, y, z, w), w >= 0, of R = Rz(alpha) Rx(beta) Ry(lambda): qz * qx * qy."""
    ha, hb, hl = 0.5 * q[0], 0.5 * q[1], 0.5 * q[2]
    ca, sa, cb, sb, cl, sl = math.cos(ha), math.sin(ha), math.cos(hb), math.sin(hb), math.cos(hl), math.sin(hl)
    # qz * qx = (ca sb, sa sb, sa cb, ca cb) [x y z w]; then times qy = (0, sl, 0, cl)
    x1, y1, z1, w1 = ca * sb, sa * sb, sa * cb, ca * cb
    out = (x1 * cl - z1 * sl, y1 * cl + w1 * sl, z1 * cl + x1 * sl, w1 * cl - y1 * sl)
    return out if out[3] >= 0 else tuple(-v for v in out)


def position_from_q(geom: Geometry, q: Sequence[float]) -> Vec:
    """o = ((E - Yo) tan alpha, Yo, Zo) (Eq. 4c)."""
    return ((geom.E - q[3]) * math.tan(q[0]), float(q[3]), float(q[4]))


def pose_distance(geom: Geometry, qa: Sequence[float], qb: Sequence[float]) -> float:
    """Unit-free pose distance (as core.forward.pose_distance): rad, and m divided by the platform radius e."""
    e = geom.e
    return math.sqrt((qa[0] - qb[0])**2 + (qa[1] - qb[1])**2 + (qa[2] - qb[2])**2
                     + ((qa[3] - qb[3]) / e)**2 + ((qa[4] - qb[4]) / e)**2)


def validate_actuators(act) -> List[float]:
    """(r1, r2, r3, alpha, lambda) as floats; the errors of core.forward._validate_actuators."""
    if len(act) != 5:
        from .errors import InputShapeError
        raise InputShapeError(f"actuators (r1, r2, r3, alpha, lambda) must have 5 values, got {len(act)}")
    out = _finite(act, "actuators (r1, r2, r3, alpha, lambda)")
    if min(out[0:3]) <= 0.0:
        raise LegLengthError("leg lengths must be positive")
    if abs(out[3]) >= _HALF_PI:
        raise PoseDomainError("|alpha| must be below 90 deg")
    return out
