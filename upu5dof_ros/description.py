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
The actuated joints carry `joint_names`, so joint_state_broadcaster's states match them, and their limits are the
drives' (position: the stroke and the angle limits; velocity and effort: limits.actuator_velocity, _effort). Links
carry the clearance model's bodies (core.clearance, settings.bodies) as their visual and collision shapes: each
leg's cylinder from A_i along the leg and its rod from a_i back along it (the UPU leg with its upu_* values), the
plates as the discs through their joints (URDF has no triangle; the platform's above its joints, the base's below
z = 0), the tool and the spindle on the platform link along tool.axis from the tip, and the part's box as a fixed
link `workpiece` on the base when workpiece.size is set; a body of zero radius or length has no shape. With a mass
model they carry inertials (the platform's from dynamics.platform_*, each leg's cylinder and rod from
dynamics.leg.*). description.prefix prefixes the passive joints, the inner links, the robot's and the ros2_control
system's names, and puts the hardware's topics in the machine's namespace (hardware_namespace); `prefixed` gives
the settings of one of several machines (every name prefixed)."""
from __future__ import annotations

import math
from typing import Dict, List, Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike

from .config import Settings
from .core.rotations import matrix_from_rotvec, rpy_from_matrix
from .core.solve import solve_inverse

#: The passive joints of the URDF tree, after the five actuated ones (joint_names) in `joint_values`.
PASSIVE_JOINTS = ("upu_tilt", "upu_r3", "sps1_x", "sps1_y", "sps3_x", "sps3_y")
#: Limits given to the passive revolute joints (rad): URDF requires some.
PASSIVE_LIMIT = math.pi / 2
#: Velocity limit of the passive joints (rad/s) in the URDF: unactuated, so only a bound for tools that need one.
PASSIVE_VELOCITY = 10.0


def _sps_angles(d: np.ndarray) -> Tuple[float, float]:
    """(a, b) with Rx(a) Ry(b) z = d, a unit leg direction: b = asin(d_x), a = atan2(-d_y, d_z)."""
    return math.atan2(-d[1], d[2]), math.asin(max(-1.0, min(1.0, d[0])))


def joint_values(settings: Settings, q: ArrayLike) -> Dict[str, float]:
    """Every URDF joint at pose q = [alpha, beta, lambda, Yo, Zo]: the actuated ones (by joint_names), then
    PASSIVE_JOINTS, all from the vector definitions a_i = R a_i^m + o."""
    g = settings.geometry
    q = np.asarray(q, dtype=float)
    # one single-pose kernel call (a_i = R a_i^m + o and r_i = |a_i - A_i|, Eqs. 2-3): the forward node calls this
    # for every pose it publishes, and the batch kernels' thread launch per call starved a 2-core machine
    ik = solve_inverse(g, q).ik
    legs, delta = [float(r) for r in ik.legs], np.asarray(ik.delta)      # delta_i = (a_i - A_i) / r_i (Eq. 3)
    alpha, beta, lam = float(q[0]), float(q[1]), float(q[2])
    ca, sa = math.cos(alpha), math.sin(alpha)
    d2 = delta[1]
    local = np.array([ca * d2[0] + sa * d2[1], -sa * d2[0] + ca * d2[1], d2[2]])   # Rz(alpha)^T d2 = (0, -s, c)
    tilt = math.atan2(-local[1], local[2])
    names, p = settings.joint_names, settings.description_prefix
    values = {names[0]: legs[0], names[1]: legs[1], names[2]: legs[2], names[3]: alpha, names[4]: lam,
              f"{p}upu_tilt": tilt, f"{p}upu_r3": beta - tilt}
    for i, leg in ((0, 1), (2, 3)):
        values[f"{p}sps{leg}_x"], values[f"{p}sps{leg}_y"] = _sps_angles(delta[i])
    return values


def calibrated_joint_values(settings: Settings, readings: ArrayLike, passive: ArrayLike) -> Dict[str, float]:
    """Every URDF joint of the calibrated machine (settings.calibration; `urdf` describes it) at readings (5,) and
    the UPU's passive angles (2,): the actuated joints carry the readings (the offsets are in the joints' origins)."""
    model = settings.calibration
    names, p = settings.joint_names, settings.description_prefix
    G = model.prefixes(model.joints(readings, passive))[5]
    base_balls, home_balls = model.balls
    values = {names[k]: float(readings[k]) for k in range(5)}
    values[f"{p}upu_tilt"], values[f"{p}upu_r3"] = float(passive[0]), float(passive[1])
    for k, leg in ((0, 1), (1, 3)):
        d = G[:, :3] @ home_balls[k] + G[:, 3] - base_balls[k]
        values[f"{p}sps{leg}_x"], values[f"{p}sps{leg}_y"] = _sps_angles(d / np.linalg.norm(d))
    return values


def _along(n) -> Tuple[float, float, float]:
    """rpy of a frame whose z axis is the unit vector n: Rz(atan2(n_y, n_x)) Ry(acos(n_z)) (a cylinder's roll about
    its own axis does not matter)."""
    n = np.asarray(n, dtype=float)
    return (0.0, math.acos(max(-1.0, min(1.0, float(n[2])))), math.atan2(float(n[1]), float(n[0])))


def _frame(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


def calibrated_chain(settings: Settings) -> List[Tuple[np.ndarray, np.ndarray]]:
    """The UPU chain's URDF joints on the calibrated machine: (origin 4x4 in the parent joint's frame, axis in the
    joint's frame) for R1, R2, P, R3, R4, then the fixed joint to the measured frame (axis None). Each joint frame
    is its screw's frame at zero readings, turned (or moved) by its encoder offset, so that a URDF joint value is
    the reading."""
    model = settings.calibration
    axes, points = model.screws
    off = model.offsets
    j0 = model.joints(np.zeros(5), np.zeros(2))           # zero readings: the joint values are the offsets
    pre = model.prefixes(j0)
    frames, previous = [], np.eye(4)
    for i in range(5):
        F = _frame(pre[i][:, :3], pre[i][:, :3] @ points[i] + pre[i][:, 3])
        if i == 2:      # prismatic: its frame at the R2 joint's point, moved along its axis by the offset
            F = previous @ _frame(np.eye(3), off[1] * axes[2])
        elif i in (0, 4):
            F = F @ _frame(matrix_from_rotvec(j0[i] * axes[i]), np.zeros(3))
        frames.append((np.linalg.inv(previous) @ F, axes[i]))
        previous = F
    H = model.home
    frames.append((np.linalg.inv(previous) @ _frame(pre[5][:, :3] @ H[:, :3], pre[5][:, :3] @ H[:, 3] + pre[5][:, 3]),
                   None))
    return frames


def _origin(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> str:
    f = " ".join
    return f'<origin xyz="{f(repr(float(v)) for v in xyz)}" rpy="{f(repr(float(v)) for v in rpy)}"/>'


def _shape(geometry: str, origin: str, rgba: str) -> str:
    """One body as the visual and the collision shape."""
    shape = f"{origin}<geometry>{geometry}</geometry>"
    return (f'<visual>{shape}<material name="c{rgba.replace(" ", "_")}"><color rgba="{rgba}"/></material>'
            f'</visual><collision>{shape}</collision>')


def _cylinder(radius: float, length: float, z, rgba: str, rpy=(0.0, 0.0, 0.0)) -> str:
    """A cylinder along its frame's z from centre - length/2 to centre + length/2, the centre at z (a number: on
    the link's z axis) or at a point (3,) with the frame turned by rpy; nothing when radius or length is 0."""
    if not (radius > 0.0 and length > 0.0):
        return ""
    centre = (0.0, 0.0, z) if np.ndim(z) == 0 else z
    return _shape(f'<cylinder radius="{float(radius)!r}" length="{float(length)!r}"/>', _origin(centre, rpy), rgba)


def _tool_shapes(bodies) -> str:
    """The tool and the spindle on the platform link: cylinders from the tip tool.offset along tool.axis, the
    spindle on from the tool's end (core.clearance's capsules without their round ends)."""
    tool = bodies.tool
    tip, n = np.asarray(tool.offset), np.asarray(tool.axis)
    lt, ls = tool.length, bodies.spindle_length
    rpy = _along(n)
    return (_cylinder(tool.radius, lt, tip + 0.5 * lt * n, "0.8 0.8 0.85 1", rpy)
            + _cylinder(bodies.spindle_radius, ls, tip + (lt + 0.5 * ls) * n, "0.3 0.3 0.35 1", rpy))


def _workpiece(bodies, base: str, p: str) -> List[str]:
    """The part's box as the fixed link `workpiece` on the base (its frame the part frame; the box's top face at
    its z = 0, centred on its origin); nothing while workpiece.size is zero."""
    part = bodies.workpiece
    if not part.has_box:
        return []
    size = " ".join(repr(float(x)) for x in part.size)
    box = _shape(f'<box size="{size}"/>', _origin((0.0, 0.0, -0.5 * part.size[2])), "0.6 0.45 0.25 0.8")
    return [_joint(f"{p}workpiece_fixed", "fixed", base, f"{p}workpiece",
                   _origin(part.position, rpy_from_matrix(np.asarray(part.rotation)))), _link(f"{p}workpiece", box)]


def _inertial(mass: float, com, inertia) -> str:
    """<inertial>: mass (kg), CoM in the link frame (m), inertia about the CoM (Ixx Iyy Izz Ixy Ixz Iyz, kg m^2);
    nothing for a massless body."""
    if mass <= 0.0:
        return ""
    xx, yy, zz, xy, xz, yz = (float(v) for v in inertia)
    return (f'<inertial>{_origin(com)}<mass value="{float(mass)!r}"/><inertia ixx="{xx!r}" ixy="{xy!r}" '
            f'ixz="{xz!r}" iyy="{yy!r}" iyz="{yz!r}" izz="{zz!r}"/></inertial>')


def _link(name: str, *parts: str) -> str:
    return f'  <link name="{name}">{"".join(parts)}</link>'


def _joint(name: str, kind: str, parent: str, child: str, origin: str, axis=None, limits=None) -> str:
    """limits: (lower, upper, velocity, effort) in SI."""
    body = [f'  <joint name="{name}" type="{kind}">', f"    {origin}", f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>']
    if axis is not None:
        body.append(f'    <axis xyz="{" ".join(str(float(v)) for v in axis)}"/>')
    if limits is not None:
        lo, hi, vel, eff = (float(x) for x in limits)
        body.append(f'    <limit lower="{lo!r}" upper="{hi!r}" effort="{eff!r}" velocity="{vel!r}"/>')
    return "\n".join(body + ["  </joint>"])


#: ros2_control hardware of `urdf(..., ros2_control=...)`: the plugin and its parameters ({ns}: the machine's
#: namespace, hardware_namespace). 'topic' is ros-controls/topic_based_hardware_interfaces' plugin as Jazzy ships it
#: (the PickNik name topic_based_ros2_control/TopicBasedSystem survives there only as a deprecated alias); its
#: write() skips a command whose summed |command - state| is <= trigger_joint_command_threshold (default 1e-5),
#: and -1 sends every one (the plugin's documentation: set to -1 to always send), so a small step is never dropped.
ROS2_CONTROL_SYSTEMS = {
    "mock": ("mock_components/GenericSystem", {"calculate_dynamics": "true"}),
    "topic": ("joint_state_topic_hardware_interface/JointStateTopicSystem",
              {"joint_commands_topic": "{ns}/sim/joint_commands", "joint_states_topic": "{ns}/sim/joint_states",
               "trigger_joint_command_threshold": "-1", "sum_wrapped_joint_states": "false"}),
}
#: The robot's and the ros2_control system's name (description.prefix goes in front).
ROBOT_NAME = "upu5dof"


def hardware_namespace(prefix: str) -> str:
    """The ROS namespace of the machine with description.prefix `prefix`: '' without one, else '/' + the prefix
    without its trailing '_' and '/' ('m1_' -> '/m1', 'cell/m2_' -> '/cell/m2'). Its hardware topics are
    <namespace>/sim/joint_commands and <namespace>/sim/joint_states: the simulator (or a driver) run with
    `-r __ns:=<namespace>` meets them with its relative sim/ names. ValueError when that is no ROS namespace."""
    if not prefix:
        return ""
    name = prefix.strip("/").rstrip("_/")
    tokens = name.split("/")
    if any(not t or t[0].isdigit() or not all(c.isalnum() or c == "_" for c in t) or not t.isascii()
           for t in tokens):
        raise ValueError(f"description prefix {prefix!r} gives no valid ROS namespace ('/{name}': tokens of "
                         "letters, digits and '_', not starting with a digit)")
    return "/" + name


def ros2_control_block(settings: Settings, system: str) -> str:
    """The <ros2_control> block: the five actuated joints with position and velocity command interfaces and
    position, velocity and effort states; `system` is a key of ROS2_CONTROL_SYSTEMS ('topic': the simulator
    behind joint_state_topic_hardware_interface, docs/nodes.md). Its name is description.prefix + ROBOT_NAME and a
    prefixed machine's hardware topics are in its namespace (hardware_namespace)."""
    if system not in ROS2_CONTROL_SYSTEMS:
        raise ValueError(f"ros2_control system must be one of {sorted(ROS2_CONTROL_SYSTEMS)}, got {system!r}")
    plugin, params = ROS2_CONTROL_SYSTEMS[system]
    ns = hardware_namespace(settings.description_prefix)
    lines = [f'  <ros2_control name="{settings.description_prefix}{ROBOT_NAME}" type="system">', "    <hardware>",
             f"      <plugin>{plugin}</plugin>"]
    lines += [f'      <param name="{k}">{v.format(ns=ns)}</param>' for k, v in params.items()]
    lines.append("    </hardware>")
    lower, upper = _position_limits(settings)
    home = _home_values(settings)
    for k, name in enumerate(settings.joint_names):
        lines += [f'    <joint name="{name}">',
                  f'      <command_interface name="position"><param name="min">{lower[k]!r}</param>'
                  f'<param name="max">{upper[k]!r}</param></command_interface>',
                  '      <command_interface name="velocity"/>',
                  f'      <state_interface name="position"><param name="initial_value">{home[k]!r}'
                  '</param></state_interface>',
                  '      <state_interface name="velocity"/>', '      <state_interface name="effort"/>',
                  "    </joint>"]
    return "\n".join(lines + ["  </ros2_control>"])


def _position_limits(settings: Settings) -> Tuple[List[float], List[float]]:
    """Lower and upper positions of the five actuated joints: the stroke, then the alpha and lambda limits."""
    lim = settings.limits
    return ([float(lim.leg_min)] * 3 + [float(lim.alpha[0]), float(lim.lambda_[0])],
            [float(lim.leg_max)] * 3 + [float(lim.alpha[1]), float(lim.lambda_[1])])


def _home_values(settings: Settings) -> List[float]:
    values = joint_values(settings, settings.home)
    return [float(values[n]) for n in settings.joint_names]


def urdf(settings: Settings, ros2_control: Optional[str] = None) -> str:
    """The URDF text of the mechanism for these settings (geometry, limits, frames, joint names, the bodies' shapes,
    the mass model's inertials, description.prefix), with a <ros2_control> block when `ros2_control` names a system
    (ROS2_CONTROL_SYSTEMS)."""
    g, names, p = settings.geometry, settings.joint_names, settings.description_prefix
    mass, act = settings.mass, settings.actuator_limits
    base, platform = settings.base_frame, settings.platform_frame
    grey, blue, orange = "0.5 0.5 0.5 1", "0.1 0.4 0.9 1", "0.9 0.6 0.1 1"
    bodies = settings.bodies
    # each leg's cylinder (from A_i, along its link's z) and rod (from a_i, back along -z), legs 1, 2, 3
    cyl_r, cyl_l = bodies.leg_values("cylinder_radius"), bodies.leg_values("cylinder_length")
    rod_r, rod_l = bodies.leg_values("rod_radius"), bodies.leg_values("rod_length")
    tp, tb = bodies.platform_thickness, bodies.base_thickness
    lower, upper = _position_limits(settings)
    limit = {k: (lower[k], upper[k], act.velocity[k], act.effort[k]) for k in range(5)}
    # passive joints: unactuated (effort 0), as fast as anything the drives can make them move
    passive = (-PASSIVE_LIMIT, PASSIVE_LIMIT, PASSIVE_VELOCITY, 0.0)
    # the legs' two bodies: the cylinder from A_i (CoM lower_com along the leg), the rod from a_i (CoM upper_com
    # back towards A_i); inertias about the CoM, transverse then axial (about the leg)
    lt, la = mass.lower_inertia
    ut, ua = mass.upper_inertia
    lower_body = _inertial(mass.lower_mass, (0, 0, mass.lower_com), (lt, lt, la, 0, 0, 0))
    upper_body = _inertial(mass.upper_mass, (0, 0, -mass.upper_com), (ut, ut, ua, 0, 0, 0))
    parts: List[str] = ['<?xml version="1.0"?>', f'<robot name="{p}{ROBOT_NAME}">',
                        _link(base, _cylinder(g.E, tb, -0.5 * tb, grey))]
    A, am = g.base_joints, g.platform_joints
    # the UPU leg (leg 2): nominal, or the calibrated machine's identified joints (calibrated_chain)
    origins = [_origin(A[1]), _origin(), _origin(), _origin(), _origin(), _origin(-am[1])]
    axes = [(0, 0, 1), (1, 0, 0), (0, 0, 1), (1, 0, 0), (0, 1, 0)]
    sps_base, sps_offset = [A[0], A[2]], [0.0, 0.0]
    if settings.calibration is not None:
        chain = calibrated_chain(settings)
        origins = [_origin(T[:3, 3], rpy_from_matrix(T[:3, :3])) for T, _ in chain]
        axes = [tuple(float(x) for x in w) for _, w in chain[:5]]
        sps_base = list(settings.calibration.balls[0])
        sps_offset = [float(settings.calibration.offsets[0]), float(settings.calibration.offsets[2])]
    parts += [_joint(names[3], "revolute", base, f"{p}upu_r1_link", origins[0], axes[0], limit[3]),
              _link(f"{p}upu_r1_link"),
              _joint(f"{p}upu_tilt", "revolute", f"{p}upu_r1_link", f"{p}upu_cylinder", origins[1], axes[1],
                     passive),
              _link(f"{p}upu_cylinder", _cylinder(cyl_r[1], cyl_l[1], 0.5 * cyl_l[1], orange), lower_body),
              _joint(names[1], "prismatic", f"{p}upu_cylinder", f"{p}upu_rod", origins[2], axes[2], limit[1]),
              _link(f"{p}upu_rod", _cylinder(rod_r[1], rod_l[1], -0.5 * rod_l[1], orange), upper_body),
              _joint(f"{p}upu_r3", "revolute", f"{p}upu_rod", f"{p}upu_r3_link", origins[3], axes[3], passive),
              _link(f"{p}upu_r3_link"),
              _joint(names[4], "revolute", f"{p}upu_r3_link", f"{p}upu_r4_link", origins[4], axes[4], limit[4]),
              _link(f"{p}upu_r4_link"),
              _joint(f"{p}platform_fixed", "fixed", f"{p}upu_r4_link", platform, origins[5]),
              _link(platform, _cylinder(g.e, tp, 0.5 * tp, blue), _tool_shapes(bodies),
                    _inertial(mass.platform_mass, mass.platform_com, mass.platform_inertia))]
    # the SPS legs (1 and 3)
    for k, (i, leg) in enumerate(((0, 1), (2, 3))):
        s = f"{p}sps{leg}"
        parts += [_joint(f"{s}_x", "revolute", base, f"{s}_ux", _origin(sps_base[k]), (1, 0, 0), passive),
                  _link(f"{s}_ux"),
                  _joint(f"{s}_y", "revolute", f"{s}_ux", f"{s}_cylinder", _origin(), (0, 1, 0), passive),
                  _link(f"{s}_cylinder", _cylinder(cyl_r[i], cyl_l[i], 0.5 * cyl_l[i], orange), lower_body),
                  _joint(names[i], "prismatic", f"{s}_cylinder", f"{s}_rod", _origin((0, 0, sps_offset[k])),
                         (0, 0, 1), limit[i]),
                  _link(f"{s}_rod", _cylinder(rod_r[i], rod_l[i], -0.5 * rod_l[i], orange), upper_body)]
    parts += _workpiece(bodies, base, p)
    if ros2_control is not None:
        parts.append(ros2_control_block(settings, ros2_control))
    return "\n".join(parts + ["</robot>", ""])


def prefixed(settings: Settings, prefix: str) -> Settings:
    """The settings of machine `prefix` in a shared TF tree: description.prefix, joint_names, base_frame and
    platform_frame all prefixed (what `upu5dof urdf --prefix` describes; give the nodes the same parameters)."""
    from dataclasses import replace
    return replace(settings, description_prefix=prefix + settings.description_prefix,
                   joint_names=tuple(prefix + n for n in settings.joint_names),
                   base_frame=prefix + settings.base_frame, platform_frame=prefix + settings.platform_frame)


def platform_joint_names(settings: Settings) -> Tuple[str, ...]:
    """The names of platform/joint_states, in order: joint_names, then PASSIVE_JOINTS (with description.prefix)."""
    return tuple(settings.joint_names) + tuple(settings.description_prefix + n for n in PASSIVE_JOINTS)
