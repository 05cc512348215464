"""Platform twist and acceleration from pose-parameter rates (q_dot, q_ddot): Eqs. 4c and 10a differentiated.

v = d/dt (K tan alpha, Yo, Zo) with K = E - Yo; omega = Z alpha_dot + X1 beta_dot + y lambda_dot (Eq. 10a);
epsilon = Z alpha_ddot + X1 beta_ddot + y lambda_ddot + alpha_dot beta_dot (Z x X1) + lambda_dot (omega x y).
Useful to build admissible targets from a trajectory q(t).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .geometry import Geometry
from .linalg import cross, vector
from .pose import validate_q
from .validation import as_array


def _axes(q: NDArray[np.float64]):
    ca, sa = np.cos(q[..., 0]), np.sin(q[..., 0])
    Z = np.broadcast_to(np.array([0.0, 0.0, 1.0]), q.shape[:-1] + (3,))
    X1 = vector(ca, sa, 0.0)
    # y = R e_y with R = Rz(alpha) Rx(beta) Ry(lambda): Ry leaves e_y alone, so y = Rz(alpha) (0, cos beta, sin beta)
    # (numpy, no kernel: the demo calls this at 100 Hz for one pose, where a batch kernel's thread launch costs ms)
    cb, sb = np.cos(q[..., 1]), np.sin(q[..., 1])
    y = vector(-sa * cb, ca * cb, sb)
    return Z, X1, y


def twist_from_rates(geom: Geometry, q: ArrayLike, qd: ArrayLike) -> NDArray[np.float64]:
    """V = [v of o; omega] (..., 6) for pose parameters q and their rates qd."""
    q, qd = validate_q(q), as_array(qd, 5, "pose-parameter rates")
    ta, sec2 = np.tan(q[..., 0]), 1.0 / np.cos(q[..., 0]) ** 2
    K = geom.E - q[..., 3]
    Z, X1, y = _axes(q)
    v = vector(-qd[..., 3] * ta + K * qd[..., 0] * sec2, qd[..., 3], qd[..., 4])
    w = Z * qd[..., 0:1] + X1 * qd[..., 1:2] + y * qd[..., 2:3]
    return np.concatenate([v, w], axis=-1)


def accel_from_rates(geom: Geometry, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> NDArray[np.float64]:
    """A = [a of o; epsilon] (..., 6) for pose parameters q, rates qd and second rates qdd."""
    q, qd, qdd = validate_q(q), as_array(qd, 5, "pose-parameter rates"), as_array(qdd, 5, "pose-parameter accels")
    ta, sec2 = np.tan(q[..., 0]), 1.0 / np.cos(q[..., 0]) ** 2
    K = geom.E - q[..., 3]
    ad, add, yd, ydd = qd[..., 0], qdd[..., 0], qd[..., 3], qdd[..., 3]
    ax = -ydd * ta - 2 * yd * ad * sec2 + K * sec2 * (add + 2 * ad**2 * ta)
    a = vector(ax, ydd, qdd[..., 4])
    Z, X1, y = _axes(q)
    w = twist_from_rates(geom, q, qd)[..., 3:6]
    eps = (Z * qdd[..., 0:1] + X1 * qdd[..., 1:2] + y * qdd[..., 2:3]
           + (qd[..., 0] * qd[..., 1])[..., None] * cross(Z, X1) + qd[..., 2:3] * cross(w, y))
    return np.concatenate([a, eps], axis=-1)
