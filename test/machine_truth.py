"""An independent model of a built 2SPS+UPU machine, for the tests: never imports the package's kinematics.

The UPU leg is the serial chain it is (paper Sec. 2.1): R1 (motor 1, alpha) about Z at A2, R2 (passive) about X1,
the prismatic r2 along the leg, R3 (passive) parallel to R2 at a2, R4 (motor 2, lambda) about the platform's y.
Written as a product of exponentials of five joint screws in the base frame,

    T(alpha, theta2, r2, theta3, lambda) = exp(xi1 alpha) exp(xi2 theta2) exp(xi3 r2) exp(xi4 theta3) exp(xi5 lambda) M,

with M the platform frame at zero joint values. The SPS legs are two distances, |T a_i^m - A_i| = r_i (i = 1, 3).
Every screw (a revolute's unit axis and a point on it, the prismatic's unit direction), M, the four ball centres and
the five encoder zero offsets are fields, so a test can build a machine with errors and measure it; nominally
theta2 + theta3 = beta and T's rotation is Rz(alpha) Rx(beta) Ry(lambda) (the paper's Eq. 4a), which is what
test_machine_truth.py checks against the package. FK solves the two closures for (theta2, theta3) with scipy's
root finder from a coarse grid; IK solves the chain's five joints for a 6-D pose by least squares.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
from scipy.optimize import least_squares, root
from scipy.spatial.transform import Rotation


def _hat(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _revolute(axis, point, angle) -> np.ndarray:
    """4x4 rotation by `angle` about the line through `point` along unit `axis` (Rodrigues, written out)."""
    K = _hat(axis)
    R = np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, point - R @ point
    return T


def _prismatic(direction, length) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = length * np.asarray(direction)
    return T


def _vertex(radius: float, k: int) -> np.ndarray:
    """Vertex k (1, 2, 3) of the equilateral triangle of circumradius `radius`: 1 at -30 deg, 2 on +y, 3 at 210 deg."""
    angle = np.pi / 2 + (k - 2) * 2 * np.pi / 3
    return radius * np.array([np.cos(angle), np.sin(angle), 0.0])


@dataclass
class TrueMachine:
    axes: np.ndarray                  # (5, 3): R1, R2, P (direction), R3, R4, unit vectors, base frame at zero joints
    points: np.ndarray                # (5, 3): a point on each revolute axis (row 2, the prismatic's, is unused)
    home: np.ndarray                  # (4, 4): M, the measured platform frame at zero joint values
    base_balls: np.ndarray            # (2, 3): A1, A3 in the base frame
    platform_balls: np.ndarray        # (2, 3): a1^m, a3^m in the platform frame
    offsets: np.ndarray = field(default_factory=lambda: np.zeros(5))   # reading = true joint value - offset

    @classmethod
    def nominal(cls, base_side: float, platform_side: float) -> "TrueMachine":
        E, e = base_side / np.sqrt(3.0), platform_side / np.sqrt(3.0)
        A2 = _vertex(E, 2)
        X, Y, Z = np.eye(3)
        home = np.eye(4)
        home[:3, 3] = A2 - _vertex(e, 2)              # at zero joints the leg has length 0 and a2 = A2
        return cls(axes=np.array([Z, X, Z, X, Y]), points=np.array([A2, A2, A2, A2, A2]), home=home,
                   base_balls=np.array([_vertex(E, 1), _vertex(E, 3)]),
                   platform_balls=np.array([_vertex(e, 1), _vertex(e, 3)]))

    def perturbed(self, rng: np.random.Generator, position: float, angle: float) -> "TrueMachine":
        """A copy with every axis tilted by ~angle (rad), every point and ball moved by ~position (m), the frame
        M moved and turned, and encoder offsets of ~position (m) and ~angle (rad)."""
        axes = np.array([a + angle * rng.standard_normal(3) for a in self.axes])
        axes /= np.linalg.norm(axes, axis=1, keepdims=True)
        home = self.home.copy()
        home[:3, :3] = Rotation.from_rotvec(angle * rng.standard_normal(3)).as_matrix() @ home[:3, :3]
        home[:3, 3] += position * rng.standard_normal(3)
        return replace(self, axes=axes, points=self.points + position * rng.standard_normal((5, 3)), home=home,
                       base_balls=self.base_balls + position * rng.standard_normal((2, 3)),
                       platform_balls=self.platform_balls + position * rng.standard_normal((2, 3)),
                       offsets=np.concatenate([position * rng.standard_normal(3), angle * rng.standard_normal(2)]))

    # -- the chain --------------------------------------------------------------------------------------------
    def chain(self, joints) -> np.ndarray:
        """T (4, 4) of the platform frame for the UPU chain's joints (alpha, theta2, r2, theta3, lambda)."""
        T = np.eye(4)
        for k, value in enumerate(joints):
            T = T @ (_prismatic(self.axes[k], value) if k == 2 else _revolute(self.axes[k], self.points[k], value))
        return T @ self.home

    def legs(self, T: np.ndarray) -> np.ndarray:
        """|a_i - A_i| of the SPS legs (i = 1, 3) for the platform frame T."""
        a = (T[:3, :3] @ self.platform_balls.T).T + T[:3, 3]
        return np.linalg.norm(a - self.base_balls, axis=1)

    # -- what the machine does ----------------------------------------------------------------------------
    def forward(self, readings, guess=None) -> list:
        """Every platform frame T (4, 4) for encoder readings (r1, r2, r3, alpha, lambda): the (theta2, theta3)
        solutions of the two SPS closures, from a grid of starts (or from `guess`), duplicates merged."""
        x = np.asarray(readings, dtype=float) + self.offsets
        r13 = x[[0, 2]]

        def closure(t):
            return self.legs(self.chain([x[3], t[0], x[1], t[1], x[4]])) - r13

        starts = [guess] if guess is not None else [(a, b) for a in np.linspace(-1.2, 1.2, 7)
                                                    for b in np.linspace(-1.2, 1.2, 7)]
        found = []
        for start in starts:
            sol = root(closure, np.asarray(start, dtype=float), method="hybr", options={"xtol": 1e-14})
            # the residual decides: hybr reports no success when it reached rounding before xtol
            if np.abs(closure(sol.x)).max() < 1e-11 and np.abs(sol.x).max() < np.pi / 2:
                if not any(np.abs(sol.x - f).max() < 1e-7 for f in found):
                    found.append(sol.x)
        return [self.chain([x[3], t[0], x[1], t[1], x[4]]) for t in found]

    def inverse(self, T_target: np.ndarray, guess=(0.0, 0.0, 1.1, 0.0, 0.0)):
        """(readings (5,), pose residual) that put the platform frame nearest T_target: the chain's five joints by
        least squares on position and rotation vector (the residual is 0 on the machine's 5-D pose set)."""
        def error(j):
            T = self.chain(j)
            rot = Rotation.from_matrix(T[:3, :3] @ T_target[:3, :3].T).as_rotvec()
            return np.concatenate([T[:3, 3] - T_target[:3, 3], rot])

        sol = least_squares(error, np.asarray(guess, dtype=float), xtol=1e-15, ftol=1e-15, gtol=1e-15)
        j = sol.x
        r1, r3 = self.legs(self.chain(j))
        readings = np.array([r1, j[2], r3, j[0], j[4]]) - self.offsets
        return readings, float(np.linalg.norm(error(j)))
