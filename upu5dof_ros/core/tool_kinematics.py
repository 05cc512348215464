"""The tool-centre point (TCP): where the tip is and where its axis points for a pose, the pose for a tip and an
axis (closed form on the nominal machine), the tool FK over every assembly mode, and the tool point's Jacobian.

With the tip d = tool.offset and the unit axis a = tool.axis in the platform frame, a pose q puts the tip at
p = o + R d and the axis at n = R a (base frame). The machine's x is not free (Xo = (E - Yo) tan alpha, Eq. 4c):
the tip reaches x by turning alpha while beta and lambda keep the axis. Given p and n:
- for each alpha, beta and lambda follow in closed form from m = Rz(-alpha) n = Rx(beta) Ry(lambda) a;
- when d lies on the tool axis through o (d = h a: the usual mount, and the default), R d = h n whatever alpha is,
  so o = p - h n, alpha = atan(Xo / (E - Yo)) and the pose is closed form;
- otherwise alpha solves Xo(alpha) cos(alpha) = (E - Yo(alpha)) sin(alpha), a scalar equation started from the
  closed form of the axial part of d (Newton, to 1e-15 rad).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .constants import HALF_PI_DOMAIN
from .errors import InputShapeError, PoseDomainError
from .forward import forward_displacement
from .geometry import Geometry
from .jacobian import forward_velocity
from .pose import pose_from_q, rotation_matrix
from .solve import solve_inverse
from .rotations import unit_vector
from .tool import Tool, Workpiece
from .validation import as_array

#: Newton on alpha (an offset off the tool axis): iterations and the step (rad) at which it has converged.
ALPHA_ITERATIONS, ALPHA_TOLERANCE = 60, 1e-15


class ToolPoseError(PoseDomainError):
    """A tip and axis the machine cannot take: the axis cannot be held within the pose domain (|beta|, |lambda|
    below 90 deg), or the tip puts o on the UPU leg's axis (E - Yo = 0, where alpha is not determined)."""


def tool_pose(geom: Geometry, tool: Tool, q: ArrayLike) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(tip (..., 3), unit axis (..., 3)) in the base frame for poses q (..., 5): p = o + R d, n = R a."""
    o, R = pose_from_q(geom, q)
    d, a = np.asarray(tool.offset), np.asarray(tool.axis)
    return o + R @ d, R @ a


def unit_axis(axis: ArrayLike, what: str = "tool axis") -> NDArray[np.float64]:
    """One tool axis (3,), finite and unit by THE unit rule (core.rotations), normalised; InputShapeError else
    (a command is never silently renormalised)."""
    n = as_array(axis, 3, what)
    if n.shape != (3,):
        raise InputShapeError(f"{what}: one vector of 3 values expected, got shape {n.shape}")
    return unit_vector(n, what)


def _angles_for(alpha: float, n: NDArray[np.float64], a: NDArray[np.float64]) -> Tuple[float, float]:
    """(beta, lambda) with Rz(alpha) Rx(beta) Ry(lambda) a = n, |lambda| < pi/2 (ToolPoseError when none)."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    m = np.array([ca * n[0] + sa * n[1], -sa * n[0] + ca * n[1], n[2]])         # Rz(-alpha) n
    # Ry(lambda) a has x = a_x cos(lambda) + a_z sin(lambda) = rho cos(lambda - phi): m_x fixes lambda
    rho, phi = math.hypot(a[0], a[2]), math.atan2(a[2], a[0])
    if rho <= 0.0 or abs(m[0]) > rho * (1.0 + 1e-12):
        raise ToolPoseError(f"the tool axis {np.round(n, 9).tolist()} cannot be held at alpha = {alpha:.6g} rad: "
                            "lambda would need |sin| > 1")
    c = min(1.0, max(-1.0, m[0] / rho))
    best = None
    for lam in (phi + math.acos(c), phi - math.acos(c)):
        lam = math.atan2(math.sin(lam), math.cos(lam))
        if abs(lam) >= HALF_PI_DOMAIN:
            continue
        cl, sl = math.cos(lam), math.sin(lam)
        uy, uz = a[1], -a[0] * sl + a[2] * cl                                       # (Ry(lambda) a)_y, _z
        beta = math.atan2(m[2], m[1]) - math.atan2(uz, uy)
        beta = math.atan2(math.sin(beta), math.cos(beta))
        if abs(beta) < HALF_PI_DOMAIN and (best is None or abs(beta) + abs(lam) < abs(best[0]) + abs(best[1])):
            best = (beta, lam)
    if best is None:
        raise ToolPoseError(f"the tool axis {np.round(n, 9).tolist()} cannot be held within |beta|, |lambda| < 90 "
                            f"deg at alpha = {alpha:.6g} rad")
    return best


def _pose_for_alpha(geom: Geometry, alpha: float, p, n, d, a) -> Tuple[NDArray[np.float64], float]:
    """(q with this alpha, the Eq. 4c residual Xo cos(alpha) - (E - Yo) sin(alpha)) for tip p and axis n."""
    beta, lam = _angles_for(alpha, n, a)
    o = p - rotation_matrix(alpha, beta, lam) @ d
    return (np.array([alpha, beta, lam, o[1], o[2]]),
            o[0] * math.cos(alpha) - (geom.E - o[1]) * math.sin(alpha))


def _alpha_of(geom: Geometry, o: NDArray[np.float64]) -> float:
    """alpha = atan(Xo / (E - Yo)) (Eq. 4c), ToolPoseError where E - Yo = 0."""
    if not abs(geom.E - o[1]) > 1e-12 * geom.E:
        raise ToolPoseError(f"o = {np.round(o, 9).tolist()} lies on the UPU leg's R1 axis (Yo = E): alpha is not "
                            "determined there")
    return math.atan(o[0] / (geom.E - o[1]))


def tool_inverse(geom: Geometry, tool: Tool, tip: ArrayLike, axis: ArrayLike,
                 part: Workpiece | None = None) -> NDArray[np.float64]:
    """The pose q (5,) that puts the tool tip at `tip` with its axis along `axis` (unit, from the tip toward the
    spindle), both in the base frame, or in the part frame of `part` when it is given. Closed form when the tip
    lies on the tool axis through o; else a scalar Newton solve in alpha (module docstring). ToolPoseError when the
    machine cannot take it (the axis cannot be held, or alpha is not determined)."""
    p = as_array(tip, 3, "tool tip")
    if p.shape != (3,):
        raise InputShapeError(f"tool tip: one point of 3 values expected, got shape {p.shape}")
    n = unit_axis(axis)
    if part is not None:
        p, n = part.rotation @ p + np.asarray(part.position), part.rotation @ n
    d, a = np.asarray(tool.offset), np.asarray(tool.axis)
    h = float(d @ a)
    perpendicular = d - h * a
    alpha = _alpha_of(geom, p - h * n)                    # exact when d = h a: R d = h n for every alpha
    if np.linalg.norm(perpendicular) <= 1e-15:
        q, _ = _pose_for_alpha(geom, alpha, p, n, d, a)
        return q
    for _ in range(ALPHA_ITERATIONS):
        q, g = _pose_for_alpha(geom, alpha, p, n, d, a)
        step = 1e-7
        _, g2 = _pose_for_alpha(geom, alpha + step, p, n, d, a)
        slope = (g2 - g) / step
        if not abs(slope) > 0.0:
            break
        delta = g / slope
        alpha -= delta
        if not abs(alpha) < HALF_PI_DOMAIN:
            break
        if abs(delta) <= ALPHA_TOLERANCE:
            q, g = _pose_for_alpha(geom, alpha, p, n, d, a)
            return q
    raise ToolPoseError(f"no alpha puts the tip at {np.round(p, 9).tolist()} with the axis "
                        f"{np.round(n, 9).tolist()} (the tip's offset off the tool axis: the Newton solve in alpha "
                        "did not converge within the pose domain)")


@dataclass(frozen=True)
class ToolMode:
    """One assembly mode of the tool FK: the pose q (5,), the tip and unit axis (3,) in the base frame."""

    q: NDArray[np.float64]
    tip: NDArray[np.float64]
    axis: NDArray[np.float64]


def tool_forward(geom: Geometry, tool: Tool, actuators: ArrayLike, upright_only: bool = True) -> List[ToolMode]:
    """The tip and axis of every assembly mode of actuators (5,) = (r1, r2, r3, alpha, lambda) (core.forward)."""
    modes = forward_displacement(geom, actuators).solutions(upright_only=upright_only)
    d, a = np.asarray(tool.offset), np.asarray(tool.axis)
    out = []
    for q in modes:                    # a flipped mode (|beta| >= 90 deg) is outside validate_q's domain: direct
        R = rotation_matrix(q[0], q[1], q[2])
        o = np.array([(geom.E - q[3]) * math.tan(q[0]), q[3], q[4]])
        out.append(ToolMode(q=q, tip=o + R @ d, axis=R @ a))
    return out


def tool_jacobian(geom: Geometry, tool: Tool, q: ArrayLike) -> NDArray[np.float64]:
    """The tool point's Jacobian (6, 5) at pose q: [tip velocity; axis rate] (base frame) = T @ actuator rates
    (r1, r2, r3 in m/s, alpha, lambda in rad/s). From the platform twist V = J^-1 [rates; 0] (Eq. 12a):
    p_dot = v + omega x (R d), n_dot = omega x n. SingularPoseError at a singular J."""
    sol = solve_inverse(geom, q)
    _, R = pose_from_q(geom, q)
    rd, n = R @ np.asarray(tool.offset), R @ np.asarray(tool.axis)
    V = forward_velocity(np.broadcast_to(sol.J, (5, 6, 6)), np.eye(5))            # (5, 6): one rate at a time
    v, w = V[:, 0:3], V[:, 3:6]
    return np.vstack([(v + np.cross(w, rd)).T, np.cross(w, n).T])


__all__ = ["ToolPoseError", "ToolMode", "tool_pose", "tool_inverse", "tool_forward", "tool_jacobian", "unit_axis"]
