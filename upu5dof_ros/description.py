"""A URDF of the 2SPS+UPU for ROS tools (robot_state_publisher, RViz), and its joint values at a pose. No rclpy.

URDF cannot close loops, so the mechanism is a tree:
- the UPU leg: base_frame -> `alpha` (R1, about the base z axis through A2) -> `upu_tilt` (R2, about
  c = Rz(alpha) x) -> `r2` (prismatic along the leg) -> `upu_r3` (R3, parallel to R2) -> `lambda` (R4, about the
  platform's y axis) -> fixed -> platform_frame (origin o). R = Rz(alpha) Rx(tilt + r3) Ry(lambda), so
  tilt + r3 = beta (Eq. 1), and the leg runs along the z axis of Rz(alpha) Rx(tilt), which is normal to c: the
  5-DoF constraint;
- each SPS leg i = 1, 3: base_frame -> `sps<i>_x` (about x at A_i) -> `sps<i>_y` (about the new y) -> `r<i>`
  (prismatic along the new z), whose link `sps<i>_rod` ends at the platform ball joint a_i (the loop closure
  that a URDF cannot state; test_description checks it with yourdfpy).
The actuated joints carry `joint_names`, so joint_state_broadcaster's states match them.
"""
from __future__ import annotations

import math
from typing import Dict, List, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .config import Settings
from .core.pose import pose_from_q

#: The passive joints of the URDF tree, after the five actuated ones (joint_names) in `joint_values`.
PASSIVE_JOINTS = ("upu_tilt", "upu_r3", "sps1_x", "sps1_y", "sps3_x", "sps3_y")
#: Limits given to the passive revolute joints (rad): URDF requires some.
PASSIVE_LIMIT = math.pi / 2


def _sps_angles(d: np.ndarray) -> Tuple[float, float]:
    """(a, b) with Rx(a) Ry(b) z = d, a unit leg direction: b = asin(d_x), a = atan2(-d_y, d_z)."""
    return math.atan2(-d[1], d[2]), math.asin(max(-1.0, min(1.0, d[0])))


def joint_values(settings: Settings, q: ArrayLike) -> Dict[str, float]:
    """Every URDF joint at pose q = [alpha, beta, lambda, Yo, Zo]: the actuated ones (by joint_names), then
    PASSIVE_JOINTS, all from the vector definitions a_i = R a_i^m + o."""
    g = settings.geometry
    q = np.asarray(q, dtype=float)
    o, R = pose_from_q(g, q)
    a = g.platform_joints @ np.asarray(R).T + np.asarray(o)       # rows a_i = R a_i^m + o
    legs = [float(np.linalg.norm(a[i] - g.base_joints[i])) for i in range(3)]
    alpha, beta, lam = float(q[0]), float(q[1]), float(q[2])
    ca, sa = math.cos(alpha), math.sin(alpha)
    d2 = (a[1] - g.base_joints[1]) / legs[1]
    local = np.array([ca * d2[0] + sa * d2[1], -sa * d2[0] + ca * d2[1], d2[2]])   # Rz(alpha)^T d2 = (0, -s, c)
    tilt = math.atan2(-local[1], local[2])
    names = settings.joint_names
    values = {names[0]: legs[0], names[1]: legs[1], names[2]: legs[2], names[3]: alpha, names[4]: lam,
              "upu_tilt": tilt, "upu_r3": beta - tilt}
    for i, leg in ((0, 1), (2, 3)):
        values[f"sps{leg}_x"], values[f"sps{leg}_y"] = _sps_angles((a[i] - g.base_joints[i]) / legs[i])
    return values


def _origin(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> str:
    f = " ".join
    return f'<origin xyz="{f(repr(float(v)) for v in xyz)}" rpy="{f(repr(float(v)) for v in rpy)}"/>'


def _link(name: str, visual: str = "") -> str:
    return f'  <link name="{name}">{visual}</link>'


def _cylinder(radius: float, length: float, z: float, rgba: str) -> str:
    return (f'<visual>{_origin((0, 0, z))}<geometry><cylinder radius="{radius!r}" length="{length!r}"/></geometry>'
            f'<material name="c{rgba.replace(" ", "_")}"><color rgba="{rgba}"/></material></visual>')


def _joint(name: str, kind: str, parent: str, child: str, origin: str, axis=None, limits=None) -> str:
    body = [f'  <joint name="{name}" type="{kind}">', f"    {origin}", f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>']
    if axis is not None:
        body.append(f'    <axis xyz="{" ".join(str(float(v)) for v in axis)}"/>')
    if limits is not None:
        body.append(f'    <limit lower="{limits[0]!r}" upper="{limits[1]!r}" effort="0.0" velocity="0.0"/>')
    return "\n".join(body + ["  </joint>"])


def urdf(settings: Settings) -> str:
    """The URDF text of the mechanism for these settings (geometry, limits, frames, joint names)."""
    g, lim, names = settings.geometry, settings.limits, settings.joint_names
    base, platform = settings.base_frame, settings.platform_frame
    grey, blue, orange = "0.5 0.5 0.5 1", "0.1 0.4 0.9 1", "0.9 0.6 0.1 1"
    cyl, rod = lim.leg_min, lim.leg_max - lim.leg_min          # cylinder and rod lengths of a leg (visuals)
    passive = (-PASSIVE_LIMIT, PASSIVE_LIMIT)
    legs = (float(lim.leg_min), float(lim.leg_max))
    parts: List[str] = ['<?xml version="1.0"?>', '<robot name="upu5dof">',
                        _link(base, _cylinder(g.E, 0.01, -0.005, grey))]
    A, am = g.base_joints, g.platform_joints
    # the UPU leg (leg 2)
    parts += [_joint(names[3], "revolute", base, "upu_r1_link", _origin(A[1]), (0, 0, 1), tuple(lim.alpha)),
              _link("upu_r1_link"),
              _joint("upu_tilt", "revolute", "upu_r1_link", "upu_cylinder", _origin(), (1, 0, 0), passive),
              _link("upu_cylinder", _cylinder(0.03, cyl, cyl / 2, orange)),
              _joint(names[1], "prismatic", "upu_cylinder", "upu_rod", _origin(), (0, 0, 1), legs),
              _link("upu_rod", _cylinder(0.02, rod, -rod / 2, orange)),
              _joint("upu_r3", "revolute", "upu_rod", "upu_r3_link", _origin(), (1, 0, 0), passive),
              _link("upu_r3_link"),
              _joint(names[4], "revolute", "upu_r3_link", "upu_r4_link", _origin(), (0, 1, 0), tuple(lim.lambda_)),
              _link("upu_r4_link"),
              _joint("platform_fixed", "fixed", "upu_r4_link", platform, _origin(-am[1])),
              _link(platform, _cylinder(g.e, 0.01, 0.005, blue))]
    # the SPS legs (1 and 3)
    for i, leg in ((0, 1), (2, 3)):
        p = f"sps{leg}"
        parts += [_joint(f"{p}_x", "revolute", base, f"{p}_ux", _origin(A[i]), (1, 0, 0), passive),
                  _link(f"{p}_ux"),
                  _joint(f"{p}_y", "revolute", f"{p}_ux", f"{p}_cylinder", _origin(), (0, 1, 0), passive),
                  _link(f"{p}_cylinder", _cylinder(0.03, cyl, cyl / 2, orange)),
                  _joint(names[i], "prismatic", f"{p}_cylinder", f"{p}_rod", _origin(), (0, 0, 1), legs),
                  _link(f"{p}_rod", _cylinder(0.02, rod, -rod / 2, orange))]
    return "\n".join(parts + ["</robot>", ""])


def platform_joint_names(settings: Settings) -> Tuple[str, ...]:
    """The names of platform/joint_states, in order: joint_names, then PASSIVE_JOINTS."""
    return tuple(settings.joint_names) + PASSIVE_JOINTS
