"""Pose parameters q = (alpha, beta, lambda, Yo, Zo) <-> (o, R) <-> (position, quaternion xyzw); Eqs. 4a, 4c.
Quaternion <-> matrix conversions are core.rotations' (re-exported here).

All functions broadcast over leading axes: q may be (5,) or (N, 5).
"""
from __future__ import annotations

from typing import Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .batching import flat, unflat
from .constants import (ANGLE_MARGIN, HALF_PI_DOMAIN, POLICIES, POLICY_PROJECT, POLICY_REJECT,  # noqa: F401
                        SERIAL_MAX)
from .errors import PoseDomainError
from .geometry import Geometry
from .kernels import batch, equations
from .rotations import matrix_from_quaternion, quaternion_from_matrix  # noqa: F401 (re-exported)
from .validation import as_array, first_bad


def validate_q(q: ArrayLike) -> NDArray[np.float64]:
    """Check q (..., 5) is finite and inside |alpha|, |beta| < pi/2 - ANGLE_MARGIN; return it as float64."""
    q = as_array(q, 5, "pose parameters q")
    for idx, name in ((0, "alpha"), (1, "beta")):
        bad = ~(np.abs(q[..., idx]) < HALF_PI_DOMAIN)
        if np.any(bad):
            raise PoseDomainError(f"|{name}| must be below 90 deg (pi/2 - {ANGLE_MARGIN:g} rad): the 5-DoF "
                                  f"parametrisation is singular there{first_bad(bad)}")
    return q


def rotation_matrix(alpha: ArrayLike, beta: ArrayLike, lam: ArrayLike) -> NDArray[np.float64]:
    """R = Rz(alpha) Rx(beta) Ry(lambda) (Eq. 4a), shape (..., 3, 3) (kernel: equations.rotation_into)."""
    angles = np.stack(np.broadcast_arrays(np.asarray(alpha, float), np.asarray(beta, float),
                                          np.asarray(lam, float)), -1)
    a, lead = flat(angles)
    R = np.empty((len(a), 3, 3))
    if len(a) <= SERIAL_MAX:                          # a few poses: no parallel launch (constants.SERIAL_MAX)
        for n in range(len(a)):
            equations.rotation_into(a[n], R[n])
    else:
        batch.rotations(a, R)
    return unflat(R, lead)


def position_from_q(geom: Geometry, q: ArrayLike) -> NDArray[np.float64]:
    """o = ((E - Yo) tan alpha, Yo, Zo) (Eq. 4c), shape (..., 3) (kernel: equations.origin_into)."""
    qf, lead = flat(validate_q(q))
    o = np.empty((len(qf), 3))
    if len(qf) <= SERIAL_MAX:
        for n in range(len(qf)):
            equations.origin_into(geom.E, qf[n], o[n])
    else:
        batch.origins(geom.E, qf, o)
    return unflat(o, lead)


def pose_from_q(geom: Geometry, q: ArrayLike) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(o, R) of the platform for pose parameters q (Eqs. 4a, 4c)."""
    q = validate_q(q)
    return position_from_q(geom, q), rotation_matrix(q[..., 0], q[..., 1], q[..., 2])


def euler_zxy_from_matrix(R: NDArray[np.float64]) -> NDArray[np.float64]:
    """(alpha, beta, lambda) with R = Rz(alpha) Rx(beta) Ry(lambda) and |beta| <= pi/2, shape (..., 3)."""
    R = np.asarray(R, dtype=np.float64)
    return _decompose(0.0, np.zeros(R.shape[:-2] + (3,)), quaternion_from_matrix(R))[0][..., 0:3]


def _decompose(E: float, position: NDArray[np.float64], quat: NDArray[np.float64]):
    """(q, Xo residual) by the kernel equations.q_from_position_quaternion (no domain check)."""
    lead = np.broadcast_shapes(position.shape[:-1], quat.shape[:-1])
    p, _ = flat(np.broadcast_to(position, lead + (3,)))
    u, _ = flat(np.broadcast_to(quat, lead + (4,)))
    q, residual = np.empty((len(p), 5)), np.empty(len(p))
    batch.decompose(float(E), p, u, q, residual)
    return unflat(q, lead), residual.reshape(lead)


def q_from_pose(geom: Geometry, o: ArrayLike, R: ArrayLike) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Decompose a general pose: q and the Xo residual o_x - (E - Yo) tan(alpha) in metres (0 on the 5-DoF set).

    q uses Yo, Zo of o as given; callers either reject a residual above their tolerance or accept q, which is the
    projection that recomputes Xo from the constraint (Eq. 4c).
    """
    o = as_array(o, 3, "position")
    R = np.asarray(R, dtype=np.float64)
    if R.shape[-2:] != (3, 3) or not np.all(np.isfinite(R)):
        raise PoseDomainError(f"rotation must be finite with shape (..., 3, 3), got {R.shape}")
    q, residual = _decompose(geom.E, o, quaternion_from_matrix(R))
    validate_q(q)
    return q, residual


def q_to_position_quaternion(geom: Geometry, q: ArrayLike) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(position (..., 3), quaternion xyzw (..., 4)) of pose parameters q (kernel: equations.quaternion_from_q)."""
    q = validate_q(q)
    qf, lead = flat(q)
    quat = np.empty((len(qf), 4))
    if len(qf) <= SERIAL_MAX:
        for n in range(len(qf)):
            quat[n] = equations.quaternion_from_q(qf[n])
    else:
        batch.quaternions(qf, quat)
    return position_from_q(geom, q), unflat(quat, lead)


def position_quaternion_to_q(geom: Geometry, position: ArrayLike, quat: ArrayLike
                             ) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(q, Xo residual) of a position and a unit quaternion xyzw; the quaternion must already be normalised."""
    q, residual = _decompose(geom.E, as_array(position, 3, "position"), as_array(quat, 4, "quaternion"))
    validate_q(q)
    return q, residual
