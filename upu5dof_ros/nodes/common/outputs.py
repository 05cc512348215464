"""Output messages built from core results: actuator commands, RViz markers, diagnostics. No kinematics here."""
from __future__ import annotations

from typing import Mapping, Optional, Sequence, Tuple

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Point
from numpy.typing import NDArray
from std_msgs.msg import ColorRGBA, Float64MultiArray, Header
from trajectory_msgs.msg import JointTrajectoryPoint
from visualization_msgs.msg import Marker, MarkerArray

from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ...config import CONTROLLER_FIELDS, Settings
from ...core.clearance import Clearance
from ...core.inverse import InverseDisplacement
from ...core.jog import clearance_scale
from ...core.solution import InverseSolution
from .cdr import CommandWriter
from .messages import duration, fill_vector3, fill_wrench, floats

LEVELS = {"OK": DiagnosticStatus.OK, "WARN": DiagnosticStatus.WARN, "ERROR": DiagnosticStatus.ERROR}


def fill_command_point(point: JointTrajectoryPoint, sol: InverseSolution,
                       fields: Sequence[str] = CONTROLLER_FIELDS) -> JointTrajectoryPoint:
    """The point's `fields` (all four by default: actuator/command's complete record) from sol (callers have
    checked sol with targets.check_solution, so the efforts exist)."""
    for name, values in zip(fields, sol.command_arrays(fields)):
        setattr(point, name, values)
    return point


class StreamOutputs:
    """The streamed outputs of the inverse node, preallocated: per message only the stamp and the numbers change
    (a message is serialised when published, so reusing the object is safe)."""

    def __init__(self, settings: Settings) -> None:
        self.setpoint = JointState()
        self.constraint = WrenchStamped()
        self.controller = JointTrajectory()
        self.commands = Float64MultiArray()
        self.configure(settings)

    def configure(self, settings: Settings) -> None:
        for msg in (self.setpoint, self.controller):
            msg.header.frame_id = settings.base_frame
        # the constraint wrench where it acts, for RViz (which draws a WrenchStamped at its frame's origin): in
        # platform_frame, about o, platform axes
        self.constraint.header.frame_id = settings.platform_frame
        self.controller.joint_names = list(settings.joint_names)
        self.command_writer = CommandWriter(settings.base_frame, settings.joint_names)
        self.setpoint.name = list(settings.joint_names)
        # controller/joint_trajectory: stamp 0 (start now), one point at controller.time_from_start with only the
        # chosen fields (JTC refuses effort without an effort interface, and a moving last point by default).
        self.controller.points = [JointTrajectoryPoint(time_from_start=duration(settings.controller_time_from_start))]
        self.fields, self.commands_field = settings.controller_fields, settings.controller_commands

    def command_bytes(self, stamp: Tuple[int, int], sol: InverseSolution) -> bytes:
        """actuator/command (all four fields) serialised: see cdr.CommandWriter."""
        return self.command_writer.write(stamp, sol.command_values())

    def fill_setpoint(self, stamp: Time, sol: InverseSolution) -> JointState:
        msg = self.setpoint
        msg.header.stamp = stamp
        msg.position, msg.velocity, msg.effort = floats(sol.actuators), floats(sol.velocity), floats(sol.efforts[:5])
        return msg

    def fill_constraint(self, stamp: Time, sol: InverseSolution) -> WrenchStamped:
        """constraint/wrench: the UPU's constraint force Fc c and its moment about o, in platform_frame axes."""
        self.constraint.header.stamp = stamp
        force, torque = sol.constraint_wrench
        Rt = sol.ik.R.T
        fill_wrench(self.constraint.wrench, Rt @ force, Rt @ torque)
        return self.constraint

    def fill_controller(self, sol: InverseSolution) -> JointTrajectory:
        """controller/joint_trajectory for one streamed set-point."""
        fill_command_point(self.controller.points[0], sol, self.fields)
        return self.controller

    def fill_commands(self, sol: InverseSolution) -> Float64MultiArray:
        """controller/commands (forward_command_controller): controller.commands of sol, in joint_names order."""
        self.commands.data = sol.command_arrays((self.commands_field,))[0]
        return self.commands


def _point(p: NDArray[np.float64]) -> Point:
    pt = Point()
    fill_vector3(pt, p)
    return pt


def _marker(header: Header, ns: str, mid: int, mtype: int, points: Sequence[NDArray[np.float64]],
            rgba: Sequence[float], width: float) -> Marker:
    m = Marker(header=header, ns=ns, id=mid, type=mtype, action=Marker.ADD)
    m.pose.orientation.w = 1.0
    m.scale.x = width
    if mtype == Marker.ARROW:
        m.scale.y, m.scale.z = 2 * width, 3 * width
    m.color = ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])
    m.points = [_point(p) for p in points]
    return m


def clearance_colour(distance: float, min_clearance: float, slowdown: float) -> Tuple[float, float, float, float]:
    """Red at or below limits.min_clearance, through yellow to green from servo.clearance_slowdown on (the jog's
    band, core.jog.clearance_scale)."""
    t = clearance_scale(distance, min_clearance, slowdown)
    return (min(1.0, 2.0 * (1.0 - t)), min(1.0, 2.0 * t), 0.0, 1.0)


def clearance_marker(header: Header, c: Clearance, min_clearance: float, slowdown: float) -> Marker:
    """The closest pair: a line (ns "clearance") between its two closest points, coloured by the distance; the
    pair and the distance in `text` (shown by RViz's tooltips and echo)."""
    mk = _marker(header, "clearance", 0, Marker.LINE_LIST, [c.points[0], c.points[1]],
                 clearance_colour(c.distance, min_clearance, slowdown), 0.005)
    mk.text = c.describe()
    return mk


def machine_markers(header: Header, base_joints: NDArray[np.float64], ik: InverseDisplacement,
                    constraint: Optional[tuple] = None, force_scale: float = 1e-5,
                    clearance: Optional[Marker] = None) -> MarkerArray:
    """Base and platform triangles, the three legs, (Q, Fc c) as an arrow scaled by force_scale m/N and the
    clearance marker of the closest pair."""
    a = ik.a
    ms = [_marker(header, "base", 0, Marker.LINE_STRIP, [*base_joints, base_joints[0]], (0.5, 0.5, 0.5, 1.0), 0.01),
          _marker(header, "platform", 0, Marker.LINE_STRIP, [*a, a[0]], (0.1, 0.4, 0.9, 1.0), 0.01),
          _marker(header, "legs", 0, Marker.LINE_LIST, [p for i in range(3) for p in (base_joints[i], a[i])],
                  (0.9, 0.6, 0.1, 1.0), 0.02)]
    if constraint is not None:
        Q, force = constraint
        ms.append(_marker(header, "constraint_force", 0, Marker.ARROW, [Q, Q + force_scale * force],
                          (0.9, 0.1, 0.1, 1.0), 0.01))
    if clearance is not None:
        ms.append(clearance)
    return MarkerArray(markers=ms)


def diagnostics(header: Header, name: str, level: str, message: str, values: Mapping[str, object]) -> DiagnosticArray:
    status = DiagnosticStatus(level=LEVELS[level], name=name, message=message, hardware_id="2SPS+UPU",
                              values=[KeyValue(key=k, value=_text(v)) for k, v in values.items()])
    return DiagnosticArray(header=header, status=[status])


def _text(v: object) -> str:
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)
