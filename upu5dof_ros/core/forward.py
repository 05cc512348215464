"""Forward displacement: every real assembly mode (beta, Yo, Zo) for actuators (r1, r2, r3, alpha, lambda).

Reduction (not in the paper, which leaves FK to SolidWorks): with alpha, lambda, r2 fixed, the UPU leg puts a2 on
the circle a2 = A2 + r2 (cos(theta) u + sin(theta) Z), u = Rz(alpha) Y, and o = a2 - e y(beta). The leg-1 and
leg-3 equations |a_i - A_i|^2 = r_i^2 are then  a_i(beta) + b_i(beta) cos(theta) + d_i(beta) sin(theta) = 0,
with a_i, b_i, d_i linear in (1, cos beta, sin beta). Eliminating (cos theta, sin theta) by Cramer's rule and
cos^2 + sin^2 = 1 leaves a trigonometric polynomial g(beta). Its degree is 3, not the 4 that a count of factors
suggests: the cos/sin(beta) parts of (b_i, d_i) are the same rotation of fixed vectors, so the e^{4i beta}
coefficient cancels identically (test_forward pins this). So there are at most 6 complex assembly modes.
Its coefficients come exactly from 16 samples by FFT; its roots from the companion matrix of z^3 g (z = e^{i beta});
each real root is polished by Newton on the original two equations and verified by an inverse-displacement round
trip. Solutions are reported inside the pose domain |beta| < pi/2; roots beyond (the UPU flipped through its serial
singularity R1 || R4) are counted in `n_outside_domain`. alpha = lambda = 0 with r1 = r3 is a continuum (self-motion).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import LegLengthError, PoseDomainError
from .geometry import Geometry
from .inverse import actuator_positions
from . import scalar
from .linalg import vector
from .pose import ANGLE_MARGIN
from .validation import as_array, first_bad

MAX_SOLUTIONS = 6
DEGREE = 3
_N_SAMPLES = 16
#: A root z of z^4 g(z) counts as real when ||z| - 1| is below this; Newton and the round trip then decide.
_CIRCLE_TOL = 1e-3
#: Round-trip tolerance on leg lengths (m) for a solution to be accepted.
ROUND_TRIP_TOL = 1e-9
#: |g| below this fraction of its scale everywhere means g == 0: a continuum of solutions.
_CONTINUUM_TOL = 1e-11
STATUS_OK, STATUS_NONE, STATUS_CONTINUUM = "ok", "no_solution", "continuum"


@dataclass(frozen=True)
class ForwardSolutions:
    """All real FK solutions for one or many actuator vectors (batch: leading axis N, padded to 6 per row)."""

    q: NDArray[np.float64]          # (..., 6, 5) solutions; rows beyond count are zeros
    valid: NDArray[np.bool_]        # (..., 6) which rows of q are solutions
    count: NDArray[np.int64]        # (..., ) number of solutions in the domain
    status: NDArray[np.str_]        # (..., ) 'ok' | 'no_solution' | 'continuum'
    n_outside_domain: NDArray[np.int64]  # (..., ) real solutions with |beta| >= pi/2 (not reported)

    def solutions(self, index: int | tuple = ()) -> NDArray[np.float64]:
        """The (k, 5) solutions of one row (no index for a scalar call)."""
        return self.q[index][self.valid[index]]


def _validate_actuators(act: ArrayLike) -> NDArray[np.float64]:
    act = as_array(act, 5, "actuators (r1, r2, r3, alpha, lambda)")
    bad = np.any(act[..., 0:3] <= 0.0, axis=-1)
    if np.any(bad):
        raise LegLengthError(f"leg lengths must be positive{first_bad(bad)}")
    bad = np.abs(act[..., 3]) >= np.pi / 2 - ANGLE_MARGIN
    if np.any(bad):
        raise PoseDomainError(f"|alpha| must be below 90 deg{first_bad(bad)}")
    return act


def _leg_coefficients(geom: Geometry, act: NDArray[np.float64]) -> NDArray[np.float64]:
    """K (..., 2, 3, 3): for legs 1 and 3, rows (a, b, d), columns (1, cos beta, sin beta)."""
    alpha, lam, r2 = act[..., 3], act[..., 4], act[..., 1]
    ca, sa, cl, sl = np.cos(alpha), np.sin(alpha), np.cos(lam), np.sin(lam)
    K = np.zeros(act.shape[:-1] + (2, 3, 3))
    for n, i in enumerate((0, 2)):
        B = geom.base_joints[1] - geom.base_joints[i]                  # A2 - A_i, then in the Rz(alpha) frame
        Bx, By = ca * B[0] + sa * B[1], -sa * B[0] + ca * B[1]
        m = geom.platform_joints[i] - geom.platform_joints[1]          # a_i^m - a_2^m, then Ry(lambda) of it
        px, py, pz = cl * m[0] + sl * m[2], m[1], -sl * m[0] + cl * m[2]
        K[..., n, 0, 0] = (geom.base_side**2 + r2**2 + geom.platform_side**2 - act[..., i]**2 + 2 * Bx * px)
        K[..., n, 0, 1], K[..., n, 0, 2] = 2 * By * py, -2 * By * pz
        K[..., n, 1, 0], K[..., n, 1, 1], K[..., n, 1, 2] = 2 * r2 * By, 2 * r2 * py, -2 * r2 * pz
        K[..., n, 2, 1], K[..., n, 2, 2] = 2 * r2 * pz, 2 * r2 * py
    return K


def _abd(K: NDArray[np.float64], beta: NDArray[np.float64], derivative: bool = False) -> NDArray[np.float64]:
    """(a, b, d) of both legs at beta: K (..., 2, 3, 3), beta (..., m) -> (..., m, 2, 3)."""
    cb, sb = np.cos(beta), np.sin(beta)
    basis = vector(0.0, -sb, cb) if derivative else vector(1.0, cb, sb)
    return np.matmul(K[..., None, :, :, :], basis[..., :, None, :, None])[..., 0]


def _cramer(abd: NDArray[np.float64]):
    """Numerators and determinant of b_i c + d_i s = -a_i (i = 1, 3): returns (num_c, num_s, det)."""
    a1, b1, d1 = abd[..., 0, 0], abd[..., 0, 1], abd[..., 0, 2]
    a3, b3, d3 = abd[..., 1, 0], abd[..., 1, 1], abd[..., 1, 2]
    return d1 * a3 - a1 * d3, b3 * a1 - b1 * a3, b1 * d3 - b3 * d1


def eliminant_coefficients(K: NDArray[np.float64]) -> tuple[NDArray[np.complex128], NDArray[np.float64]]:
    """Fourier coefficients c_k (..., 16) of g(beta) (FFT order) and the scale of g's terms (...,)."""
    beta = 2 * np.pi * np.arange(_N_SAMPLES) / _N_SAMPLES
    nc, ns, det = _cramer(_abd(K, np.broadcast_to(beta, K.shape[:-3] + beta.shape)))
    g = nc**2 + ns**2 - det**2
    return np.fft.fft(g, axis=-1) / _N_SAMPLES, np.max(nc**2 + ns**2 + det**2, axis=-1)


def _eliminant_roots(K: NDArray[np.float64]) -> tuple[NDArray[np.complex128], NDArray[np.bool_]]:
    """Roots z (..., 6) of z^3 g(z) and a flag (...,) for g == 0 identically (a continuum)."""
    F, scale = eliminant_coefficients(K)
    continuum = np.max(np.abs(F), axis=-1) <= _CONTINUUM_TOL * np.maximum(scale, np.finfo(float).tiny)
    # c_k for k = 3..-3 (highest power of z first): z^3 g(z) = sum_k c_k z^(k+3).
    coeffs = np.concatenate([F[..., DEGREE:0:-1], F[..., 0:1], F[..., -1:-DEGREE - 1:-1]], axis=-1)
    n = 2 * DEGREE
    flat = coeffs.reshape(-1, n + 1)
    roots = np.full((flat.shape[0], n), np.nan + 0j)
    regular = np.abs(flat[:, 0]) > 1e-12 * np.max(np.abs(flat), axis=-1)
    if np.any(regular):
        C = np.zeros((int(regular.sum()), n, n), dtype=complex)
        C[:, 0, :] = -flat[regular, 1:] / flat[regular, 0:1]
        C[:, np.arange(1, n), np.arange(n - 1)] = 1.0
        roots[regular] = np.linalg.eigvals(C)
    for k in np.flatnonzero(~regular):              # degenerate leading coefficient: rare, one row at a time
        if np.any(flat[k] != 0):
            r = np.roots(flat[k])
            roots[k, :len(r)] = r
    return roots.reshape(coeffs.shape[:-1] + (n,)), continuum


def _newton(K: NDArray[np.float64], beta: NDArray[np.float64], theta: NDArray[np.float64],
            active: NDArray[np.bool_], iterations: int = 8):
    """Polish (beta, theta) (..., m) on the two leg equations (until the `active` ones converge).

    Returns beta, theta and the residual max |f_i| (..., m).
    """
    for _ in range(iterations):
        abd, dabd = _abd(K, beta), _abd(K, beta, derivative=True)
        ct, st = np.cos(theta)[..., None], np.sin(theta)[..., None]
        f = abd[..., 0] + abd[..., 1] * ct + abd[..., 2] * st                      # (..., m, 2)
        fb = dabd[..., 0] + dabd[..., 1] * ct + dabd[..., 2] * st
        ft = -abd[..., 1] * st + abd[..., 2] * ct
        det = fb[..., 0] * ft[..., 1] - fb[..., 1] * ft[..., 0]
        det = np.where(np.abs(det) > 1e-300, det, 1e-300)
        step_b = (ft[..., 1] * f[..., 0] - ft[..., 0] * f[..., 1]) / det
        step_t = (-fb[..., 1] * f[..., 0] + fb[..., 0] * f[..., 1]) / det
        beta, theta = beta - step_b, theta - step_t
        if not np.any(active & ~(np.abs(step_b) + np.abs(step_t) <= 1e-13)):
            break
    abd = _abd(K, beta)
    f = abd[..., 0] + abd[..., 1] * np.cos(theta)[..., None] + abd[..., 2] * np.sin(theta)[..., None]
    return beta, theta, np.max(np.abs(f), axis=-1)


def _pose_parameters(geom: Geometry, act: NDArray[np.float64], beta: NDArray[np.float64],
                     theta: NDArray[np.float64]) -> NDArray[np.float64]:
    """q (..., m, 5) from (beta, theta): o = A2 + r2 (cos theta u + sin theta Z) - e y(beta)."""
    alpha, lam, r2 = (act[..., k, None] for k in (3, 4, 1))
    rho = r2 * np.cos(theta) - geom.e * np.cos(beta)       # o - A2 = rho u + h Z
    h = r2 * np.sin(theta) - geom.e * np.sin(beta)
    Yo = geom.E + np.cos(alpha) * rho
    return np.stack(np.broadcast_arrays(alpha, beta, lam, Yo, h), axis=-1)


def forward_displacement(geom: Geometry, actuators: ArrayLike) -> ForwardSolutions:
    """All real assembly modes for actuators (..., 5) = (r1, r2, r3, alpha, lambda) (m, m, m, rad, rad)."""
    if np.ndim(actuators) == 1:
        return _forward_one(geom, scalar.validate_actuators(actuators))
    act = _validate_actuators(actuators)
    K = _leg_coefficients(geom, act)
    z, continuum = _eliminant_roots(K)
    near = np.isfinite(z) & (np.abs(np.abs(z) - 1.0) < _CIRCLE_TOL)
    beta0 = np.where(near, np.angle(np.where(near, z, 1.0)), 0.0)
    nc, ns, det = _cramer(_abd(K, beta0))
    theta0 = np.arctan2(np.sign(det) * ns, np.sign(det) * nc)     # cos = nc/det, sin = ns/det
    beta, theta, res = _newton(K, beta0, theta0, near)
    beta = np.angle(np.exp(1j * beta))                      # wrap to (-pi, pi]
    theta = np.angle(np.exp(1j * theta))
    scale = np.max(np.abs(K), axis=(-1, -2, -3))[..., None]
    real = near & np.isfinite(res) & (res <= 1e-9 * scale)
    in_domain = real & (np.abs(beta) < np.pi / 2 - ANGLE_MARGIN)
    q = _pose_parameters(geom, act, beta, theta)
    # Round trip: the inverse displacement of each candidate must give the actuators back.
    safe_q = np.where(in_domain[..., None], q, np.array([0.0, 0.0, 0.0, 0.0, 1.0]))
    back = actuator_positions(geom, safe_q)
    in_domain &= np.max(np.abs(back - act[..., None, :]), axis=-1) <= ROUND_TRIP_TOL * np.maximum(
        1.0, np.max(act[..., None, 0:3], axis=-1))
    in_domain, q = _unique(in_domain, q)
    outside = _unique(real & ~(np.abs(beta) < np.pi / 2 - ANGLE_MARGIN), q)[0]
    count = in_domain.sum(axis=-1)
    status = np.where(continuum, STATUS_CONTINUUM, np.where(count > 0, STATUS_OK, STATUS_NONE))
    in_domain &= ~continuum[..., None]
    return ForwardSolutions(q=np.where(in_domain[..., None], q, 0.0), valid=in_domain,
                            count=np.where(continuum, 0, count), status=status,
                            n_outside_domain=np.where(continuum, 0, outside.sum(axis=-1)))


def _forward_one(geom: Geometry, act: list[float]) -> ForwardSolutions:
    """One actuator vector through the float fast path (core.scalar), packed like the batch result."""
    status, found, outside = scalar.forward_solutions(geom, act, ROUND_TRIP_TOL, _CIRCLE_TOL, _CONTINUUM_TOL)
    q = np.zeros((MAX_SOLUTIONS, 5))
    valid = np.zeros(MAX_SOLUTIONS, dtype=bool)
    if found:
        q[:len(found)] = found
        valid[:len(found)] = True
    return ForwardSolutions(q=q, valid=valid, count=np.int64(len(found)), status=np.str_(status),
                            n_outside_domain=np.int64(outside))


def _unique(mask: NDArray[np.bool_], q: NDArray[np.float64]) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
    """Drop candidates that polished to the same solution as an earlier one (|dq| < 1e-7); sort by beta."""
    key = np.where(mask, q[..., 1], np.inf)
    order = np.argsort(key, axis=-1)
    q = np.take_along_axis(q, order[..., None], axis=-2)
    mask = np.take_along_axis(mask, order, axis=-1)
    diff = np.max(np.abs(q[..., 1:, :] - q[..., :-1, :]), axis=-1)
    dup = np.concatenate([np.zeros(mask.shape[:-1] + (1,), bool), (diff < 1e-7) & mask[..., :-1]], axis=-1)
    return mask & ~dup, q


def pose_distance(geom: Geometry, qa: NDArray[np.float64], qb: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit-free distance between poses: angles in rad, Yo and Zo divided by the platform radius e."""
    dq = qa - qb
    return np.sqrt(np.sum(dq[..., 0:3]**2, axis=-1) + np.sum((dq[..., 3:5] / geom.e)**2, axis=-1))


@dataclass(frozen=True)
class TrackedSolution:
    """The assembly mode nearest a previous pose, with the jump size and the competing modes."""

    status: str
    q: NDArray[np.float64] | None     # (5,) chosen solution, None unless status == 'ok'
    jump: float                       # pose_distance(previous, chosen); inf without a solution
    all_solutions: NDArray[np.float64]  # (k, 5)


def track_forward(geom: Geometry, actuators: ArrayLike, previous_q: ArrayLike) -> TrackedSolution:
    """The FK solution continuous with previous_q: nearest in pose_distance among all real assembly modes."""
    act = scalar.validate_actuators(actuators)
    status, found, _ = scalar.forward_solutions(geom, act, ROUND_TRIP_TOL, _CIRCLE_TOL, _CONTINUUM_TOL)
    modes = np.array(found).reshape(-1, 5)
    if status != STATUS_OK:
        return TrackedSolution(status, None, float("inf"), modes)
    prev = [float(v) for v in previous_q]
    dist = [scalar.pose_distance(geom, q, prev) for q in found]
    k = min(range(len(found)), key=dist.__getitem__)
    return TrackedSolution(STATUS_OK, modes[k], dist[k], modes)
