"""SO(3) in one place: rotation matrices, unit quaternions, rotation vectors (the exp and log maps), the unit rule,
and unit vectors on great circles. Numpy, broadcasting over leading axes; the compiled twins that the kernels call
are in core.kernels.rotations (the same formulas and conventions; test/test_rotations.py holds the two equal).

Conventions (docs/architecture.md, "Rotations"):
- A quaternion is (x, y, z, w), the Hamilton product, an active rotation: R(q) v = q v q*, R(a b) = R(a) R(b).
  quaternion_from_matrix returns the representative with w >= 0 (as quaternion_from_q, the pose's quaternion);
  a product or an exp map keeps the sign its formula gives.
- A rotation matrix turns column vectors in place (base frame). A rotation vector is angle x unit axis:
  exp (matrix_from_rotvec) is Rodrigues' formula, log (rotvec_from_matrix) gives the angle in [0, pi].
- THE unit rule: a quaternion or a direction is unit when ||v| - 1| <= QUATERNION_NORM_TOLERANCE (is_unit); it is
  then divided by its norm, otherwise refused (never renormalised from further off, never NaN or zero). The
  refusal is NotUnitError (an InputShapeError) reading "<what> must be a unit <kind> (within 1e-06), got norm X";
  a layer with its own error type passes `error` (config: ConfigError); the nodes keep their reason text
  (nodes.common.messages) and take the decision from is_unit.
- The pose parametrisation's own rotations, R = Rz(alpha) Rx(beta) Ry(lambda), its quaternion and its Z-X-Y
  decomposition, are the paper's equations (core.kernels.equations, core.pose), built on these conventions.
"""
from __future__ import annotations

import math
from typing import Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .constants import QUATERNION_NORM_TOLERANCE
from .errors import InputShapeError


class NotUnitError(InputShapeError):
    """A quaternion or a direction that is not of unit norm within the tolerance (or is not finite)."""


def is_unit(norm, tolerance: float = QUATERNION_NORM_TOLERANCE):
    """THE unit rule, elementwise: |norm - 1| <= tolerance (False for NaN and Inf). Kernel twin: is_unit."""
    return abs(norm - 1.0) <= tolerance


def not_unit_reason(what: str, kind: str, norm: float, tolerance: float = QUATERNION_NORM_TOLERANCE) -> str:
    """The one refusal text of the unit rule."""
    return f"{what} must be a unit {kind} (within {tolerance:g}), got norm {norm:.9g}"


def _norms(v: NDArray) -> NDArray[np.float64]:
    """|v| over the last axis (one vector: np.linalg.norm of it, a float array of shape ())."""
    return np.linalg.norm(v) if v.ndim == 1 else np.linalg.norm(v, axis=-1)


def unit_norm(values: ArrayLike, what: str, kind: str = "quaternion", tolerance: float = QUATERNION_NORM_TOLERANCE,
              error: type[Exception] = NotUnitError) -> NDArray[np.float64]:
    """The norms (...,) of `values` over its last axis, each unit by is_unit; else `error`(not_unit_reason) for the
    first one that is not (its index named for a batch)."""
    v = np.asarray(values, dtype=np.float64)
    n = _norms(v)
    ok = is_unit(n, tolerance)
    if not np.all(ok):
        idx = tuple(int(i) for i in np.argwhere(~ok)[0]) if v.ndim > 1 else ()
        at = "" if not idx else f" (first at index {idx if len(idx) > 1 else idx[0]})"
        raise error(not_unit_reason(what, kind, float(n[~ok][0] if v.ndim > 1 else n), tolerance) + at)
    return n


def unit_quaternion(quaternion: ArrayLike, what: str = "quaternion (x, y, z, w)",
                    error: type[Exception] = NotUnitError) -> NDArray[np.float64]:
    """Quaternions xyzw (..., 4) divided by their norms, or `error` unless each is unit (is_unit)."""
    q = np.asarray(quaternion, dtype=np.float64)
    if q.ndim == 0 or q.shape[-1] != 4:
        raise InputShapeError(f"{what} must have 4 values (x, y, z, w) in its last axis, got shape {q.shape}")
    n = unit_norm(q, what, "quaternion", error=error)
    return q / (n if q.ndim == 1 else n[..., None])


def unit_vector(vector: ArrayLike, what: str = "vector", error: type[Exception] = NotUnitError
                ) -> NDArray[np.float64]:
    """Directions (..., 3) divided by their norms, or `error` unless each is unit (is_unit)."""
    v = np.asarray(vector, dtype=np.float64)
    if v.ndim == 0 or v.shape[-1] != 3:
        raise InputShapeError(f"{what} must have 3 values in its last axis, got shape {v.shape}")
    n = unit_norm(v, what, "vector", error=error)
    return v / (n if v.ndim == 1 else n[..., None])


def matrix_from_quaternion(quat: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrices (..., 3, 3) of unit quaternions (x, y, z, w) (..., 4)."""
    x, y, z, w = (quat[..., k] for k in range(4))
    R = np.empty(quat.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def quaternion_from_matrix(R: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternion (x, y, z, w), w >= 0, of rotation matrices (..., 3, 3) (Shepperd's method: of the four
    forms, the one with the largest of trace, R00, R11, R22; kernel twin: quaternion_from_matrix)."""
    R = np.asarray(R, dtype=np.float64)
    tr = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    # Four candidate forms; pick per element the numerically largest denominator.
    cand = np.stack([
        np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1], 1 + tr], -1),
        np.stack([1 + 2 * R[..., 0, 0] - tr, R[..., 0, 1] + R[..., 1, 0], R[..., 0, 2] + R[..., 2, 0],
                  R[..., 2, 1] - R[..., 1, 2]], -1),
        np.stack([R[..., 0, 1] + R[..., 1, 0], 1 + 2 * R[..., 1, 1] - tr, R[..., 1, 2] + R[..., 2, 1],
                  R[..., 0, 2] - R[..., 2, 0]], -1),
        np.stack([R[..., 0, 2] + R[..., 2, 0], R[..., 1, 2] + R[..., 2, 1], 1 + 2 * R[..., 2, 2] - tr,
                  R[..., 1, 0] - R[..., 0, 1]], -1),
    ], axis=-2)
    pick = np.argmax(np.stack([tr, R[..., 0, 0], R[..., 1, 1], R[..., 2, 2]], -1), axis=-1)
    quat = np.take_along_axis(cand, pick[..., None, None], axis=-2)[..., 0, :]
    quat = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    return np.where(quat[..., 3:4] < 0, -quat, quat)


def quaternion_product(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """The Hamilton product a b of quaternions xyzw (..., 4): the rotation b, then a (R(a b) = R(a) R(b))."""
    x1, y1, z1, w1 = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    x2, y2, z2, w2 = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2], -1)


def quaternion_from_rotvec(rotvec: ArrayLike) -> NDArray[np.float64]:
    """exp as a quaternion: (sin(angle/2) axis, cos(angle/2)) of rotation vectors (..., 3) (w < 0 above a half
    turn: the formula's sign)."""
    v = np.asarray(rotvec, dtype=np.float64)
    angle = _norms(v)[..., None]
    axis = np.where(angle > 0, v / np.where(angle > 0, angle, 1.0), [1.0, 0.0, 0.0])
    return np.concatenate([axis * np.sin(angle / 2), np.cos(angle / 2)], -1)


def quaternion_angle(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """The angle (...,) in [0, pi] of the turn between unit quaternions a and b (..., 4), accurate for small angles:
    4 atan2(|a - b|, |a + b|) with b's sign taken nearest a (|a -+ b| = 2 sin, 2 cos of a quarter of the angle)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    s = np.where(np.sum(a * b, axis=-1) < 0.0, -1.0, 1.0)[..., None]
    return 4.0 * np.arctan2(np.linalg.norm(a - s * b, axis=-1), np.linalg.norm(a + s * b, axis=-1))


def matrix_from_rotvec(v, xp=np):
    """exp: Rodrigues' rotation matrix (3, 3) of one rotation vector v (3,); written with +, *, sin, cos and sqrt
    only, so that it takes complex numbers too (the identification's complex-step derivatives)."""
    theta2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
    K = xp.array([[0.0 * v[0], -v[2], v[1]], [v[2], 0.0 * v[0], -v[0]], [-v[1], v[0], 0.0 * v[0]]])
    if abs(theta2) < 1e-24:
        return xp.eye(3) + K + 0.5 * K @ K
    theta = xp.sqrt(theta2)
    return xp.eye(3) + (xp.sin(theta) / theta) * K + ((1.0 - xp.cos(theta)) / theta2) * K @ K


def rotvec_from_matrix(R: ArrayLike) -> NDArray[np.float64]:
    """log: rotation vectors (..., 3), angle in [0, pi], of rotation matrices (..., 3, 3); at a half turn (sine
    at most 1e-9, cosine negative) the axis comes from the symmetric part R = 2 u u^T - I, the largest component
    of u taken positive (kernel twin: rotvec_from_matrix)."""
    R = np.asarray(R, dtype=np.float64)
    v = 0.5 * np.stack([R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1)
    s = np.linalg.norm(v, axis=-1)
    c = 0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0)
    angle = np.arctan2(s, c)
    f = np.where(s > 1e-300, angle / np.where(s > 1e-300, s, 1.0), 1.0)
    out = v * f[..., None]
    half = ~((s > 1e-9) | (c > 0.0))
    if np.any(half):
        M, a = R[half], angle[half]
        k = np.argmax(np.diagonal(M, axis1=-2, axis2=-1), axis=-1)
        r = np.arange(len(M))
        uk = np.sqrt(np.maximum(0.5 * (M[r, k, k] + 1.0), 0.0))
        rest = a[:, None] * 0.5 * (M[r, :, k] + M[r, k, :]) / np.where(uk > 0.0, 2.0 * uk, 1.0)[:, None]
        half_turn = np.where(uk[:, None] > 0.0, rest, 0.0)
        half_turn[r, k] = a * uk
        out[half] = half_turn
    return out


def inverse_left_jacobian(phi: NDArray[np.float64]) -> NDArray[np.float64]:
    """J_l^-1(phi) (..., 3, 3): d log(R) per base-frame turn of R, at R = exp(phi) (phi (..., 3))."""
    theta = np.linalg.norm(phi, axis=-1)[..., None, None]
    K = np.zeros(phi.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -phi[..., 2], phi[..., 1], -phi[..., 0]
    K[..., 1, 0], K[..., 2, 0], K[..., 2, 1] = phi[..., 2], -phi[..., 1], phi[..., 0]
    small = theta < 1e-6
    t = np.where(small, 1.0, theta)
    c = np.where(small, 1.0 / 12.0, (1.0 / t ** 2) - (1.0 + np.cos(t)) / (2.0 * t * np.sin(t)))
    return np.eye(3) - 0.5 * K + c * K @ K


def rpy_from_matrix(R: NDArray[np.float64]) -> Tuple[float, float, float]:
    """URDF roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll)) of one rotation matrix; at pitch +-90 deg (where
    only roll -+ yaw is defined) yaw is 0."""
    sp = -R[2, 0]
    if abs(sp) < 1.0 - 1e-12:
        return (math.atan2(R[2, 1], R[2, 2]), math.asin(sp), math.atan2(R[1, 0], R[0, 0]))
    return (math.atan2(math.copysign(1.0, sp) * R[0, 1], R[1, 1]), math.copysign(math.pi / 2, sp), 0.0)


def rotate_about(v: NDArray[np.float64], w: NDArray[np.float64], angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rodrigues: v (..., 3) turned about the unit axes w (..., 3) by angle (...)."""
    c, s = np.cos(angle)[..., None], np.sin(angle)[..., None]
    return v * c + np.cross(w, v) * s + w * np.sum(w * v, axis=-1, keepdims=True) * (1 - c)


def great_circle(a: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(unit rotation axes (n, 3), angles (n,)) turning unit a into unit b (n, 3) on their great circle (any axis
    perpendicular to a when they are opposite, none needed when equal): the slerp of unit vectors is
    rotate_about(a, axis, t angle), t in [0, 1]."""
    cr = np.cross(a, b)
    sn, cs = np.linalg.norm(cr, axis=1), np.sum(a * b, axis=1)
    angle = np.arctan2(sn, cs)
    w = np.zeros_like(a)
    ok = sn > 1e-15
    w[ok] = cr[ok] / sn[ok, None]
    fallback = np.cross(a[~ok], np.array([1.0, 0.0, 0.0]))
    small = np.linalg.norm(fallback, axis=1) < 1e-6
    fallback[small] = np.cross(a[~ok][small], np.array([0.0, 1.0, 0.0]))
    w[~ok] = fallback / np.linalg.norm(fallback, axis=1)[:, None]
    return w, angle


def angle_between(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """The angle (...,) between vectors a and b (..., 3): atan2(|a x b|, a . b), accurate at 0 and pi."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))
