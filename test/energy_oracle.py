"""An independent energy model of the seven bodies, for the inverse-dynamics tests.

Positions and orientations come from the geometry alone (elementary rotations, Eq. 3's joint layout, Eq. 4c);
velocities are finite differences of them. Nothing here calls core.dynamics or core.kernels. The conventions are
docs/dynamics.md's: leg bodies are axisymmetric; the SPS legs do not spin about their axis (omega = u x u_dot); the
UPU leg's orientation is Rz(alpha) Rx(theta), theta the tilt of the leg in the plane normal to c = Rz(alpha) x.
"""
from __future__ import annotations

import numpy as np

from helpers import Rx, Rz, derivative, pose_elementary

from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.mass import MassModel

_ANGLES = np.array([-30.0, 90.0, 210.0]) * np.pi / 180
_UNIT = np.stack([np.cos(_ANGLES), np.sin(_ANGLES), np.zeros(3)], -1)


def joints(geom: Geometry, q: np.ndarray):
    """(o, R, A (3, 3), a (3, 3)): base and platform joints, rows i = 1..3."""
    o, R = pose_elementary(geom, q)
    return o, R, geom.E * _UNIT, (geom.e * _UNIT) @ R.T + o


def upu_leg_rotation(q: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Rz(alpha) Rx(theta) with Rz(alpha) Rx(theta) z = u (u normal to c)."""
    local = Rz(q[0]).T @ u                                   # (0, -sin theta, cos theta)
    return Rz(q[0]) @ Rx(np.arctan2(-local[1], local[2]))


def body_state(geom: Geometry, mass: MassModel, q: np.ndarray):
    """Per body: (mass, CoM position, rotation-like array, kind). kind 'rigid' carries a rotation matrix with an
    inertia tensor in its axes; 'swing' carries the leg axis u (an SPS leg body, no spin)."""
    o, R, A, a = joints(geom, q)
    out = [(mass.platform_mass, o + R @ np.asarray(mass.platform_com), R, "rigid", mass.platform_tensor)]
    for i in range(3):
        u = (a[i] - A[i]) / np.linalg.norm(a[i] - A[i])
        lower = (mass.lower_mass, A[i] + mass.lower_com * u, mass.lower_inertia)
        upper = (mass.upper_mass, a[i] - mass.upper_com * u, mass.upper_inertia)
        for m, p, (It, Ia) in (lower, upper):
            if i == 1:
                out.append((m, p, upu_leg_rotation(q, u), "rigid", np.diag([It, It, Ia])))
            else:
                out.append((m, p, u, "swing", It))
    return out


def _vee(W: np.ndarray) -> np.ndarray:
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


def energies(geom: Geometry, mass: MassModel, q_of_t, t: float, h: float = 1e-4):
    """(kinetic, potential) at time t of the motion q_of_t, velocities by 8th-order central differences."""
    kinetic, potential = 0.0, 0.0
    g = np.asarray(mass.gravity)
    now = body_state(geom, mass, q_of_t(t))
    for b, (m, p, rot, kind, inertia) in enumerate(now):
        v = derivative(lambda s: body_state(geom, mass, q_of_t(s))[b][1], t, h)
        rate = derivative(lambda s: body_state(geom, mass, q_of_t(s))[b][2], t, h)
        if kind == "rigid":
            w = _vee(rate @ rot.T)
            kinetic += 0.5 * w @ (rot @ inertia @ rot.T) @ w
        else:
            kinetic += 0.5 * inertia * rate @ rate          # |omega| = |u_dot| for a swing without spin
        kinetic += 0.5 * m * v @ v
        potential -= m * g @ p
    return kinetic, potential


def energy(geom: Geometry, mass: MassModel, q_of_t, t: float) -> float:
    """Kinetic plus gravitational energy of all seven bodies."""
    return sum(energies(geom, mass, q_of_t, t))
