"""Independent test oracles: random poses, finite differences, elementary rotations, joint screws.

Nothing here calls the code under test: even the leg lengths (`independent_actuators`) are recomputed from
elementary rotations and the Eq. 3 joint layout, so the oracles hold on the compiled and the interpreted path alike.
"""
from __future__ import annotations

import numpy as np

from upu5dof_ros.core.geometry import Geometry

GEOM = Geometry(1.0, 0.6)
#: The errata's reference pose, rates and accelerations (pose parameters).
Q_STAR = np.array([0.31, -0.22, 0.27, 0.08, 1.12])
QD_STAR = np.array([0.4, -0.3, 0.5, 0.12, -0.07])
QDD_STAR = np.array([-0.6, 0.8, 0.3, -0.2, 0.15])
#: The paper's example load converted to SI: F = (-20, 30, 60) kN, T = (-30, -30, 100) kN cm.
PAPER_WRENCH = np.array([-20e3, 30e3, 60e3, -300.0, -300.0, 1000.0])


def random_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    """Generic poses like the errata's: |angles| <= 0.5 rad, |Yo| <= 0.25 m, Zo in [0.9, 1.35] m."""
    return np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n),
                            rng.uniform(-0.25, 0.25, n), rng.uniform(0.9, 1.35, n)])


def Rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def Rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def Ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def pose_elementary(geom: Geometry, q: np.ndarray):
    """(o, R) from elementary rotations and Eq. 4c, independent of core.pose."""
    R = Rz(q[0]) @ Rx(q[1]) @ Ry(q[2])
    return np.array([(geom.E - q[3]) * np.tan(q[0]), q[3], q[4]]), R


def independent_actuators(geom: Geometry, q: np.ndarray) -> np.ndarray:
    """(r1, r2, r3, alpha, lambda) of poses q (..., 5): R = Rz Rx Ry as matrix products, o from Eq. 4c, joints from
    the Eq. 3 layout (A_i at radius E, a_i^m at radius e, at -30, 90, 210 deg)."""
    q = np.asarray(q, dtype=float)
    ang = np.array([-30.0, 90.0, 210.0]) * np.pi / 180            # vertices 1, 2, 3 (Eq. 3)
    unit = np.stack([np.cos(ang), np.sin(ang), np.zeros(3)], -1)
    a, b, c = q[..., 0], q[..., 1], q[..., 2]
    one, zero = np.ones_like(a), np.zeros_like(a)
    Rz_ = np.stack([np.stack([np.cos(a), -np.sin(a), zero], -1), np.stack([np.sin(a), np.cos(a), zero], -1),
                    np.stack([zero, zero, one], -1)], -2)
    Rx_ = np.stack([np.stack([one, zero, zero], -1), np.stack([zero, np.cos(b), -np.sin(b)], -1),
                    np.stack([zero, np.sin(b), np.cos(b)], -1)], -2)
    Ry_ = np.stack([np.stack([np.cos(c), zero, np.sin(c)], -1), np.stack([zero, one, zero], -1),
                    np.stack([-np.sin(c), zero, np.cos(c)], -1)], -2)
    R = Rz_ @ Rx_ @ Ry_
    o = np.stack([(geom.E - q[..., 3]) * np.tan(a), q[..., 3], q[..., 4]], -1)
    joints = np.einsum("...jk,ik->...ij", R, geom.e * unit) + o[..., None, :]
    legs = np.linalg.norm(joints - geom.E * unit, axis=-1)
    return np.concatenate([legs, q[..., 0:1], q[..., 2:3]], -1)


# 8th-order central-difference weights for the first and second derivative (step h).
_D1 = np.array([1 / 280, -4 / 105, 1 / 5, -4 / 5, 0, 4 / 5, -1 / 5, 4 / 105, -1 / 280])
_D2 = np.array([-1 / 560, 8 / 315, -1 / 5, 8 / 5, -205 / 72, 8 / 5, -1 / 5, 8 / 315, -1 / 560])
_OFFSETS = np.arange(-4, 5)


def derivative(f, t0: float, h: float = 1e-3, order: int = 1):
    """d/dt or d2/dt2 of f (array-valued) at t0 by an 8th-order central difference."""
    w = _D1 / h if order == 1 else _D2 / h**2
    return sum(wk * np.asarray(f(t0 + k * h)) for wk, k in zip(w, _OFFSETS) if wk != 0)


class Trajectory:
    """q(t) = q0 + qd t + qdd t^2 / 2 and its platform motion from the geometry alone."""

    def __init__(self, geom: Geometry, q0, qd, qdd):
        self.geom, self.q0, self.qd, self.qdd = geom, np.asarray(q0), np.asarray(qd), np.asarray(qdd)

    def q(self, t):
        return self.q0 + self.qd * t + 0.5 * self.qdd * t * t

    def o(self, t):
        return pose_elementary(self.geom, self.q(t))[0]

    def R(self, t):
        return pose_elementary(self.geom, self.q(t))[1]

    def omega(self, t, h=1e-4):
        """omega from (dR/dt) R^T by finite differences (no Euler-rate formula)."""
        W = derivative(self.R, t, h) @ self.R(t).T
        return np.array([W[2, 1], W[0, 2], W[1, 0]])

    def twist(self, t=0.0):
        return np.concatenate([derivative(self.o, t), self.omega(t)])

    def accel(self, t=0.0):
        return np.concatenate([derivative(self.o, t, order=2), derivative(self.omega, t, h=1e-3)])

    def actuators(self, t):
        return independent_actuators(self.geom, self.q(t))

    def actuator_rates(self, t=0.0):
        return derivative(self.actuators, t)

    def actuator_accels(self, t=0.0):
        return derivative(self.actuators, t, order=2)


def twist_about(axis: np.ndarray, point: np.ndarray, o: np.ndarray) -> np.ndarray:
    """Unit revolute twist [v of o; omega] about the line (point, axis)."""
    return np.concatenate([np.cross(axis, o - point), axis])


def upu_joint_twists(geom: Geometry, q: np.ndarray) -> np.ndarray:
    """Rows: twists of R1, R2, P, R3, R4 of the UPU leg (about o), from the joint axes' geometry (Sec. 2.1)."""
    o, R = pose_elementary(geom, q)
    A2 = np.array([0.0, geom.E, 0.0])
    a2 = o + R @ np.array([0.0, geom.e, 0.0])
    z = np.array([0.0, 0.0, 1.0])
    x1 = Rz(q[0]) @ np.array([1.0, 0, 0])          # R2 = R3 = X1
    y = R[:, 1]                                      # R4 = platform y axis
    d2 = (a2 - A2) / np.linalg.norm(a2 - A2)
    return np.array([twist_about(z, A2, o), twist_about(x1, A2, o), np.concatenate([d2, np.zeros(3)]),
                     twist_about(x1, a2, o), twist_about(y, a2, o)])


def power(wrench: np.ndarray, twist: np.ndarray) -> float:
    """Power of wrench [F; M about o] on twist [v of o; omega]."""
    return float(wrench[:3] @ twist[:3] + wrench[3:] @ twist[3:])
