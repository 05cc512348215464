"""Reachable workspace W of point o, decided per position (Section 6 of the paper, computed instead of drawn).

For a position p = (Xo, Yo, Zo) the constraint fixes alpha = atan(Xo / (E - Yo)) (Eq. 4c; E - Yo may be negative). At fixed beta every
r_i^2 is A_i + B_i cos(lambda) + C_i sin(lambda) (a_i^m lies in the platform's x-y plane), so the set of lambda
that keeps leg i inside [r_min, r_max] is found exactly: at most two intervals. Intersected with the lambda limits,
the platform-tilt limit (also an exact interval) and each other, it decides feasibility at that beta without
sampling lambda. beta is searched on a grid; on the boundary, `certify` bisects the beta intervals that a Lipschitz
bound cannot exclude, so "outside" is proved there too (or reported as undecided). A position is inside when some
(beta, lambda) is feasible, and such a witness is returned, so every "inside" is constructive.
The optional joint-cone limit (angle between a leg and the base normal) and the optional minimum distance between
the leg axes (a simple interference model) are not intervals in lambda; they are checked on lambda samples inside
the exact feasible set (documented approximation).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import NDArray

from ..core.geometry import Geometry, Limits

TWO_PI = 2 * np.pi


def alpha_of_position(geom: Geometry, p: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """alpha fixed by a position through Eq. 4c, Xo = (E - Yo) tan(alpha), |alpha| < pi/2: arctan(Xo / (E - Yo)).
    E - Yo may be negative (o beyond the R1 axis, leg 2 leaning outward). Returns (alpha, defined)."""
    K = geom.E - p[..., 1]
    defined = np.abs(K) > 1e-12
    return np.arctan(p[..., 0] / np.where(defined, K, 1.0)), defined


@dataclass(frozen=True)
class WorkspaceOptions:
    """Extra limits beyond Limits: joint-cone limit (rad, angle of each leg from the base normal) and the largest
    platform tilt (rad, angle between the platform normal and Z). None = not applied."""

    cone_limit: Optional[float] = None
    max_tilt: Optional[float] = None
    n_beta: int = 61
    cone_samples: int = 24
    min_leg_distance: Optional[float] = None   # m, between the leg axes (segments A_i a_i): a simple interference model

    @property
    def sampled(self) -> bool:
        """True when a constraint is checked on lambda samples (not exact in lambda)."""
        return self.cone_limit is not None or self.min_leg_distance is not None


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


def _pieces(lo, hi, L, U):
    """Intersections of the circular interval [lo, hi] (any reals, hi - lo <= 2 pi) with [L, U] (|L|, |U| < pi):
    arrays (..., 3) of piece starts and ends (empty pieces have start > end)."""
    k = np.array([-1.0, 0.0, 1.0]) * TWO_PI
    return np.maximum(lo[..., None] + k, L[..., None]), np.minimum(hi[..., None] + k, U[..., None])


def _feasible_lambda(A, B, C, r_min, r_max, L, U):
    """Pieces (start, end) (..., 6) of lambda in [L, U] with r_min^2 <= A + B cos + C sin <= r_max^2."""
    rho = np.hypot(B, C)
    phi = np.arctan2(C, B)
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = (r_min**2 - A) / rho
        hi = (r_max**2 - A) / rho
    a_lo = np.arccos(np.clip(lo, -1, 1))       # cos(psi) >= lo  <=>  |psi| <= a_lo
    a_hi = np.arccos(np.clip(hi, -1, 1))       # cos(psi) <= hi  <=>  |psi| >= a_hi
    ok = (lo <= 1) & (hi >= -1) & (a_hi <= a_lo)
    flat = rho < 1e-15                          # no dependence on lambda
    ok_flat = (A >= r_min**2) & (A <= r_max**2)
    s1, e1 = _pieces(phi + a_hi, phi + a_lo, L, U)
    s2, e2 = _pieces(phi - a_lo, phi - a_hi, L, U)
    s, e = np.concatenate([s1, s2], -1), np.concatenate([e1, e2], -1)
    e = np.where(ok[..., None] & ~flat[..., None], e, -np.inf)
    s = np.where(flat[..., None], np.where(ok_flat[..., None], L[..., None], np.inf), s)
    e = np.where(flat[..., None], np.where(ok_flat[..., None], U[..., None], -np.inf), e)
    return s, e


def _lambda_range(limits: Limits, beta, options: WorkspaceOptions):
    """[L, U] (...) of lambda from its limits and the tilt limit: c_b c_l >= cos(max_tilt)."""
    L = np.full(np.shape(beta), limits.lambda_[0])
    U = np.full(np.shape(beta), limits.lambda_[1])
    if options.max_tilt is not None:
        with np.errstate(invalid="ignore", divide="ignore"):
            c = np.cos(options.max_tilt) / np.cos(beta)
        half = np.where(c <= 1, np.arccos(np.clip(c, -1, 1)), -1.0)     # -1: tilt limit excludes this beta
        L, U = np.maximum(L, -half), np.minimum(U, half)
    return L, U


def _platform_joints(geom: Geometry, alpha, beta, lam, o):
    ca, sa, cb, sb, cl, sl = (np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta), np.cos(lam), np.sin(lam))
    x = np.stack([ca * cl - sa * sb * sl, sa * cl + ca * sb * sl, -cb * sl], -1)
    y = np.stack([-sa * cb, ca * cb, sb], -1)
    return [o + mx * x + my * y for (mx, my, _) in geom.platform_joints]


def segment_distance(p0, p1, q0, q1):
    """Smallest distance between segments [p0, p1] and [q0, q1] (..., 3) (clamped closest points)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e, f = (d1 * d1).sum(-1), (d2 * d2).sum(-1), (d2 * r).sum(-1)
    b, c = (d1 * d2).sum(-1), (d1 * r).sum(-1)
    den = a * e - b * b
    s = np.clip(np.where(den > 1e-15, (b * f - c * e) / np.where(den > 1e-15, den, 1.0), 0.0), 0.0, 1.0)
    t = (b * s + f) / e
    t_c = np.clip(t, 0.0, 1.0)
    s = np.where(t != t_c, np.clip((b * t_c - c) / a, 0.0, 1.0), s)
    return np.linalg.norm(p0 + d1 * s[..., None] - (q0 + d2 * t_c[..., None]), axis=-1)


def _legs_apart(geom: Geometry, alpha, beta, lam, o, dmin: float):
    a = _platform_joints(geom, alpha, beta, lam, o)
    A = geom.base_joints
    ok = np.ones(np.shape(lam), bool)
    for i, j in ((0, 1), (0, 2), (1, 2)):
        ok &= segment_distance(np.broadcast_to(A[i], a[i].shape), a[i], np.broadcast_to(A[j], a[j].shape), a[j]) >= dmin
    return ok


def _cone_ok(geom: Geometry, alpha, beta, lam, o, limit: float):
    """Every leg within `limit` of the base normal at (alpha, beta, lambda, o): (leg_z / r_i) >= cos(limit)."""
    ca, sa, cb, sb, cl, sl = (np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta), np.cos(lam), np.sin(lam))
    x = np.stack([ca * cl - sa * sb * sl, sa * cl + ca * sb * sl, -cb * sl], -1)
    y = np.stack([-sa * cb, ca * cb, sb], -1)
    ok = np.ones(np.shape(lam), bool)
    for (mx, my, _), A in zip(geom.platform_joints, geom.base_joints):
        leg = o + mx * x + my * y - A
        ok &= leg[..., 2] >= np.cos(limit) * np.linalg.norm(leg, axis=-1)
    return ok


def classify(geom: Geometry, limits: Limits, points: NDArray[np.float64], options: WorkspaceOptions = WorkspaceOptions(),
             betas: Optional[NDArray[np.float64]] = None, chunk: int = 4000, pairs: Optional[list] = None):
    """(inside (N,), witness q (N, 5)) for positions (N, 3); witnesses are valid where inside.

    With `pairs` (a list), every feasible (point index, q) found is appended as arrays (one q per feasible beta).
    """
    pts = np.asarray(points, dtype=float)
    betas = np.linspace(*limits.beta, options.n_beta) if betas is None else np.asarray(betas)
    inside = np.zeros(len(pts), bool)
    witness = np.zeros((len(pts), 5))
    rmin2, rmax2 = limits.leg_min**2, limits.leg_max**2
    for s in range(0, len(pts), chunk):
        p = pts[s:s + chunk]
        alpha, defined = alpha_of_position(geom, p)
        ok_point = defined & (alpha >= limits.alpha[0]) & (alpha <= limits.alpha[1])
        al = np.repeat(alpha[:, None], len(betas), 1)              # (P, M)
        be = np.broadcast_to(betas, al.shape)
        A, B, C = _leg_sinusoids(geom, al, be, np.broadcast_to(p[:, None, :], al.shape + (3,)))
        L, U = _lambda_range(limits, be, options)
        rho = np.hypot(B, C)
        # Necessary conditions first (cheap): leg 2 in range (it does not depend on lambda), legs 1 and 3 able to
        # reach the range for some lambda; only the surviving (point, beta) pairs get the interval logic.
        cand = (ok_point[:, None] & (L <= U) & (A[..., 1] >= rmin2) & (A[..., 1] <= rmax2)
                & (A[..., 0] - rho[..., 0] <= rmax2) & (A[..., 0] + rho[..., 0] >= rmin2)
                & (A[..., 2] - rho[..., 2] <= rmax2) & (A[..., 2] + rho[..., 2] >= rmin2))
        ip, ib = np.nonzero(cand)
        if len(ip) == 0:
            continue
        a_, b_, c_ = A[ip, ib], B[ip, ib], C[ip, ib]
        Lc, Uc = L[ip, ib], U[ip, ib]
        s1, e1 = _feasible_lambda(a_[:, 0], b_[:, 0], c_[:, 0], limits.leg_min, limits.leg_max, Lc, Uc)
        s3, e3 = _feasible_lambda(a_[:, 2], b_[:, 2], c_[:, 2], limits.leg_min, limits.leg_max, Lc, Uc)
        lo = np.maximum(s1[:, :, None], s3[:, None, :]).reshape(len(ip), -1)     # pairwise overlaps (n, 36)
        hi = np.minimum(e1[:, :, None], e3[:, None, :]).reshape(len(ip), -1)
        overlap = hi >= lo
        mid = 0.5 * (lo + hi)
        if options.sampled:
            t = (np.arange(options.cone_samples) + 0.5) / options.cone_samples
            lam = lo[..., None] + (hi - lo)[..., None] * t
            args = (al[ip, ib][:, None, None], be[ip, ib][:, None, None], lam, p[ip][:, None, None, :])
            cone = overlap[..., None] & np.ones(lam.shape, bool)
            if options.cone_limit is not None:
                cone &= _cone_ok(geom, *args, options.cone_limit)
            if options.min_leg_distance is not None:
                cone &= _legs_apart(geom, *args, options.min_leg_distance)
            overlap = cone.any(-1)
            first = np.argmax(cone, axis=-1)
            mid = np.take_along_axis(lam, first[..., None], -1)[..., 0]
        width = np.where(overlap, hi - lo, -np.inf)
        k = np.argmax(width, axis=1)
        pair_ok = overlap[np.arange(len(ip)), k]
        lam_pair = mid[np.arange(len(ip)), k]
        # Per point: the feasible beta with the widest lambda overlap is the witness.
        score = np.where(pair_ok, width[np.arange(len(ip)), k], -np.inf)
        best = np.full(len(p), -np.inf)
        np.maximum.at(best, ip, score)
        if pairs is not None:
            f = np.flatnonzero(pair_ok)
            pairs.append((s + ip[f], np.column_stack([alpha[ip[f]], betas[ib[f]], lam_pair[f], p[ip[f], 1],
                                                       p[ip[f], 2]])))
        pick = pair_ok & (score == best[ip])
        sel_p, sel_b, sel_l = ip[pick], ib[pick], lam_pair[pick]
        inside[s + sel_p] = True
        witness[s + sel_p] = np.column_stack([alpha[sel_p], betas[sel_b], sel_l, p[sel_p, 1], p[sel_p, 2]])
    return inside, witness


@dataclass
class Grid:
    """A cell-centred grid and its membership; x is symmetric about 0 so the O-YZ mirror is an index flip."""

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    z: NDArray[np.float64]
    inside: NDArray[np.bool_]       # (nx, ny, nz)
    witness: NDArray[np.float64]    # (nx, ny, nz, 5)

    @property
    def h(self) -> float:
        return float(self.x[1] - self.x[0])

    @property
    def volume(self) -> float:
        return float(self.inside.sum()) * self.h**3

    def points(self) -> NDArray[np.float64]:
        X, Y, Z = np.meshgrid(self.x, self.y, self.z, indexing="ij")
        return np.stack([X, Y, Z], -1)

    def extents(self) -> dict:
        idx = np.argwhere(self.inside)
        if len(idx) == 0:
            return {}
        lo, hi = idx.min(0), idx.max(0)
        h = self.h / 2
        return {"x": [float(self.x[lo[0]] - h), float(self.x[hi[0]] + h)],
                "y": [float(self.y[lo[1]] - h), float(self.y[hi[1]] + h)],
                "z": [float(self.z[lo[2]] - h), float(self.z[hi[2]] + h)]}

    def symmetry_mismatch(self) -> float:
        """|W xor mirror(W)| / |W| for the mirror x -> -x (the paper claims W is symmetric about O-YZ)."""
        n = self.inside.sum()
        return float(np.logical_xor(self.inside, self.inside[::-1]).sum() / n) if n else 0.0


def dilate(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """mask grown by one cell along each axis (6-neighbourhood), without wrapping at the grid's edges."""
    out = mask.copy()
    for ax in range(mask.ndim):
        lo = [slice(None)] * mask.ndim
        hi = [slice(None)] * mask.ndim
        lo[ax], hi[ax] = slice(1, None), slice(None, -1)
        out[tuple(lo)] |= mask[tuple(hi)]
        out[tuple(hi)] |= mask[tuple(lo)]
    return out


def grid_axes(box, h):
    """Cell centres covering box = ((x0, x1), (y0, y1), (z0, z1)); x symmetric about 0."""
    xm = max(abs(box[0][0]), abs(box[0][1]))
    nx = int(np.ceil(xm / h))
    x = (np.arange(-nx, nx) + 0.5) * h
    y = np.arange(box[1][0] + h / 2, box[1][1], h)
    z = np.arange(box[2][0] + h / 2, box[2][1], h)
    return x, y, z


def compute_grid(geom: Geometry, limits: Limits, box, h, options: WorkspaceOptions = WorkspaceOptions(),
                 progress=None, workers: int = 1) -> Grid:
    """Membership of every cell centre (z-slices in parallel over `workers` processes)."""
    x, y, z = grid_axes(box, h)
    X, Y = np.meshgrid(x, y, indexing="ij")
    jobs = [(geom, limits, np.stack([X.ravel(), Y.ravel(), np.full(X.size, zk)], -1), options) for zk in z]
    if workers > 1:
        from concurrent.futures import ProcessPoolExecutor
        with ProcessPoolExecutor(workers) as pool:
            results = []
            for k, r in enumerate(pool.map(_classify_job, jobs)):
                results.append(r)
                if progress:
                    progress(k + 1, len(z))
    else:
        results = []
        for k, job in enumerate(jobs):
            results.append(_classify_job(job))
            if progress:
                progress(k + 1, len(z))
    inside = np.stack([r[0].reshape(X.shape) for r in results], -1)
    witness = np.stack([r[1].reshape(X.shape + (5,)) for r in results], -2)
    return Grid(x, y, z, inside, witness)


def _classify_job(job):
    geom, limits, pts, options = job
    return classify(geom, limits, pts, options)


def bounding_box(geom: Geometry, limits: Limits):
    """A box surely containing W above the base: o is within r_max + e of every base joint."""
    r = limits.leg_max + geom.e
    return ((-geom.E - r, geom.E + r), (-geom.E / 2 - r, geom.E + r), (0.0, r))


def _margin_sampled(geom: Geometry, limits: Limits, alpha, beta, p, n_lambda: int = 33):
    """m_s = max over n_lambda samples of lambda in [lambda_min, lambda_max] of min_i s_i, with
    s_i = min(r_i^2 - r_min^2, r_max^2 - r_i^2) (m^2); shapes (...,)."""
    lam = np.linspace(*limits.lambda_, n_lambda)
    A, B, C = _leg_sinusoids(geom, alpha, beta, p)                       # (..., 3)
    r2 = A[..., None, :] + B[..., None, :] * np.cos(lam)[:, None] + C[..., None, :] * np.sin(lam)[:, None]
    s = np.minimum(r2 - limits.leg_min**2, limits.leg_max**2 - r2).min(-1)
    return s.max(-1)


def certify(geom: Geometry, limits: Limits, points: NDArray[np.float64], n_beta: int = 61, max_depth: int = 8,
            n_lambda: int = 129, chunk: int = 500, workers: int = 1):
    """Rigorous membership in beta, in chunks of points (see _certify_chunk); returns (status, witness)."""
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    jobs = [(geom, limits, pts[s:s + chunk], n_beta, max_depth, n_lambda) for s in range(0, len(pts), chunk)]
    if workers > 1 and len(jobs) > 1:
        from concurrent.futures import ProcessPoolExecutor
        with ProcessPoolExecutor(workers) as pool:
            results = list(pool.map(_certify_job, jobs))
    else:
        results = [_certify_job(j) for j in jobs]
    if not results:
        return np.zeros(0, int), np.zeros((0, 5))
    return np.concatenate([r[0] for r in results]), np.concatenate([r[1] for r in results])


def _certify_job(job):
    return _certify_chunk(*job)


def _certify_chunk(geom: Geometry, limits: Limits, points: NDArray[np.float64], n_beta: int, max_depth: int,
                   n_lambda: int):
    """Rigorous membership in beta (default options: no cone or tilt limit).

    Returns (status (N,), witness (N, 5)) with status 1 inside (witness found by the exact lambda test), 0 outside
    (proved), -1 undecided after max_depth bisections. The proof: every r_i^2 is Lipschitz in beta and lambda with
    constant Lc = 2 e (|o - A_i| + e), so the margin m(beta) = max_lambda min_i s_i (s_i = min(r_i^2 - r_min^2,
    r_max^2 - r_i^2)) is too. Two upper bounds of m at a beta: the exact min_i max_lambda s_i (each leg on its own,
    from A +- rho), and the lambda-sampled margin m_s + Lc dlambda / 2. On a beta interval of width h,
    sup m <= max(bound at its ends) + Lc h / 2; an interval whose bound is negative holds no feasible beta, the
    others are bisected and their midpoints tested exactly.
    """
    pts = points
    N = len(pts)
    status = np.zeros(N, int)
    witness = np.zeros((N, 5))
    inside, wit = classify(geom, limits, pts, WorkspaceOptions(n_beta=n_beta))
    status[inside] = 1
    witness[inside] = wit[inside]
    alpha, defined = alpha_of_position(geom, pts)
    todo = np.flatnonzero(~inside & defined & (alpha >= limits.alpha[0]) & (alpha <= limits.alpha[1]))
    if len(todo) == 0:
        return status, witness
    Lc = 2 * geom.e * (np.linalg.norm(pts[:, None, :] - geom.base_joints, axis=-1).max(-1) + geom.e)
    dlam = (limits.lambda_[1] - limits.lambda_[0]) / (n_lambda - 1)
    b = np.linspace(*limits.beta, n_beta)

    def leg_bound(idx, beta):
        """Exact upper bound of the margin: min over legs of max over lambda of s_i."""
        A, B, C = _leg_sinusoids(geom, alpha[idx], beta, pts[idx])
        rho = np.hypot(B, C)
        best = np.minimum(A + rho - limits.leg_min**2, limits.leg_max**2 - (A - rho))
        return best.min(-1)

    P = len(todo)
    ub = leg_bound(np.repeat(todo, n_beta), np.tile(b, P)).reshape(P, n_beta)
    h = b[1] - b[0]
    keep = np.maximum(ub[:, :-1], ub[:, 1:]) + Lc[todo][:, None] * h / 2 >= 0
    kp, kb = np.nonzero(keep)
    idx, ba, bb = todo[kp], b[kb], b[kb + 1]
    ua, ubb = ub[kp, kb], ub[kp, kb + 1]
    ma = _margin_sampled(geom, limits, alpha[idx], ba, pts[idx], n_lambda) + Lc[idx] * dlam / 2
    mb = _margin_sampled(geom, limits, alpha[idx], bb, pts[idx], n_lambda) + Lc[idx] * dlam / 2
    for depth in range(max_depth + 1):
        half = Lc[idx] * (bb - ba) / 2
        open_ = ((np.maximum(ua, ubb) + half >= 0) & (np.maximum(ma, mb) + half >= 0) & (status[idx] == 0))
        idx, ba, bb, ua, ubb, ma, mb = (x[open_] for x in (idx, ba, bb, ua, ubb, ma, mb))
        if len(idx) == 0 or depth == max_depth:
            break
        mid = 0.5 * (ba + bb)
        ok, w = _classify_pointwise(geom, limits, pts[idx], mid)
        hit = np.flatnonzero(ok)
        status[idx[hit]] = 1
        witness[idx[hit]] = w[hit]
        um = leg_bound(idx, mid)
        mm = _margin_sampled(geom, limits, alpha[idx], mid, pts[idx], n_lambda) + Lc[idx] * dlam / 2
        idx = np.concatenate([idx, idx])
        ba, bb = np.concatenate([ba, mid]), np.concatenate([mid, bb])
        ua, ubb = np.concatenate([ua, um]), np.concatenate([um, ubb])
        ma, mb = np.concatenate([ma, mm]), np.concatenate([mm, mb])
    status[np.unique(idx[status[idx] == 0])] = -1
    return status, witness


def _classify_pointwise(geom: Geometry, limits: Limits, p, beta):
    """classify() with one beta per point (vectorised over points)."""
    alpha, _ = alpha_of_position(geom, p)
    A, B, C = _leg_sinusoids(geom, alpha, beta, p)
    L = np.full(len(p), limits.lambda_[0])
    U = np.full(len(p), limits.lambda_[1])
    r2_ok = (A[:, 1] >= limits.leg_min**2) & (A[:, 1] <= limits.leg_max**2)
    s1, e1 = _feasible_lambda(A[:, 0], B[:, 0], C[:, 0], limits.leg_min, limits.leg_max, L, U)
    s3, e3 = _feasible_lambda(A[:, 2], B[:, 2], C[:, 2], limits.leg_min, limits.leg_max, L, U)
    lo = np.maximum(s1[:, :, None], s3[:, None, :]).reshape(len(p), -1)
    hi = np.minimum(e1[:, :, None], e3[:, None, :]).reshape(len(p), -1)
    ok = (hi >= lo) & r2_ok[:, None]
    k = np.argmax(np.where(ok, hi - lo, -np.inf), axis=1)
    feas = ok[np.arange(len(p)), k]
    lam = 0.5 * (lo + hi)[np.arange(len(p)), k]
    return feas, np.column_stack([alpha, beta, np.where(feas, lam, 0.0), p[:, 1], p[:, 2]])
