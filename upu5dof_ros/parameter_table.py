"""The project's parameters, one table: name, default, one-line description and range of each (config reads it into
Settings; the nodes declare it with ParameterDescriptors; parameters_doc writes docs/parameters.md from it)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple

from .core.calibration import parameters as calibration_table
from .core.constants import COMMAND_FIELDS
from .core.errors import ConfigError
from .core.pose import POLICIES

#: JointTrajectoryPoint fields that controller/joint_trajectory may carry, and what controller/commands may carry.
CONTROLLER_FIELDS = COMMAND_FIELDS
CONTROLLER_COMMANDS = ("positions", "velocities", "effort")
#: What the simulator's drives take (sim.command_interface).
SIM_INTERFACES = ("position", "velocity", "effort")
#: How streamed set-points reach the drives (motion.online_filter; nodes.inverse.online).
ONLINE_FILTERS = ("none", "ruckig")



@dataclass(frozen=True)
class ParameterSpec:
    """One parameter: default value, one-line description, an inclusive numeric range (None if none) and, for
    strings or string lists, the allowed values."""

    name: str
    default: Any
    description: str
    low: Optional[float] = None
    high: Optional[float] = None
    choices: Tuple[str, ...] = ()
    read_only: bool = False             # fixed at start-up: a change at run time is refused (setting the same value
                                        # passes, so that a whole parameter file loads through the services)

    def checked(self, value: Any) -> Any:
        """The value in the type of the default (a float for an int given to a float, a tuple for a list), or
        ConfigError naming the parameter: the default's type (a bool is no number, a number no bool), a list's
        length (the default's; a list of choices: distinct and not empty), each number finite and in [low, high]
        and each string one of the choices. The one rule every parameter follows; the typed groups check their
        meaning on top."""
        d = self.default
        if isinstance(d, list):
            return self._checked_list(value)
        if isinstance(d, bool):
            if not isinstance(value, bool):
                raise ConfigError(f"{self.name} must be true or false, got {value!r}")
            return value
        if isinstance(d, str):
            if not isinstance(value, str):
                raise ConfigError(f"{self.name} must be a string, got {value!r}")
            if self.choices and value not in self.choices:
                raise ConfigError(f"{self.name} must be one of {self.choices}, got {value!r}")
            return value
        if isinstance(d, int) and not (isinstance(value, int) and not isinstance(value, bool)):
            raise ConfigError(f"{self.name} must be an integer, got {value!r}")
        if not _is_number(value):
            raise ConfigError(f"{self.name} must be a number, got {value!r}")
        x = type(d)(value)
        if not math.isfinite(x) or (self.low is not None and not self.low <= x <= self.high):
            raise ConfigError(f"{self.name} = {value} outside its range [{self.low}, {self.high}]")
        return x

    def _checked_list(self, value: Any) -> Tuple[Any, ...]:
        d = self.default
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{self.name} must be a list ({self.description}), got {value!r}")
        if d and isinstance(d[0], str):
            if self.choices and not (value and all(isinstance(x, str) for x in value) and len(set(value)) == len(
                    value) and set(value) <= set(self.choices)):
                raise ConfigError(f"{self.name} must be distinct names among {list(self.choices)}, got {value!r}")
            if not all(isinstance(x, str) for x in value):
                raise ConfigError(f"{self.name} must be a list of names, got {value!r}")
            if not self.choices and len(value) != len(d):
                raise ConfigError(f"{self.name} must be {len(d)} names ({self.description}), got {value!r}")
            return tuple(value)
        if len(value) != len(d) or not all(_is_number(x) for x in value):
            raise ConfigError(f"{self.name} must be {len(d)} numbers ({self.description}), got {value!r}")
        x = tuple(float(e) for e in value)
        if not all(math.isfinite(e) for e in x) or (self.low is not None and not all(
                self.low <= e <= self.high for e in x)):
            raise ConfigError(f"{self.name} = {list(value)}: each value must be a finite number in "
                              f"[{self.low:g}, {self.high:g}]" if self.low is not None else
                              f"{self.name} = {list(value)}: each value must be finite")
        return x


def _is_number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


PARAMETERS: Tuple[ParameterSpec, ...] = (
    ParameterSpec("geometry.base_side", 1.0, "base triangle side L (m)", 1e-3, 100.0),
    ParameterSpec("geometry.platform_side", 0.6, "platform triangle side l (m)", 1e-3, 100.0),
    ParameterSpec("limits.leg_min", 1.0, "shortest leg length r_min (m)", 1e-3, 100.0),
    ParameterSpec("limits.leg_max", 1.3, "longest leg length r_max (m)", 1e-3, 100.0),
    ParameterSpec("limits.alpha", [-0.6, 0.6], "[min, max] of alpha, the R1 motor angle (rad)", -1.57, 1.57),
    ParameterSpec("limits.beta", [-0.6, 0.6], "[min, max] of beta, the passive R2 angle (rad)", -1.57, 1.57),
    ParameterSpec("limits.lambda", [-0.6, 0.6], "[min, max] of lambda, the R4 motor angle (rad)", -1.57, 1.57),
    ParameterSpec("limits.max_condition", 1000.0, "largest accepted unit-free condition number of J", 1.0, 1e12),
    ParameterSpec("base_frame", "base_link", "frame of the fixed base {B}, origin O"),
    ParameterSpec("platform_frame", "platform", "frame of the moving platform {m}, origin o"),
    ParameterSpec("joint_names", ["r1", "r2", "r3", "alpha", "lambda"],
                  "actuator names, in the order r1 r2 r3 alpha lambda"),
    ParameterSpec("description.prefix", "", "prefix of the URDF's passive joints and inner links "
                  "(platform/joint_states names them so); give joint_names, base_frame and platform_frame the same "
                  "prefix for several machines in one TF tree (upu5dof urdf --prefix)"),
    ParameterSpec("constraint_policy", "reject", "off-constraint pose/twist/accel targets: 'reject' or 'project'",
                  choices=POLICIES),
    ParameterSpec("constraint_tolerance", 1e-6, "accepted 5-DoF constraint residual (m, m/s, m/s^2)", 0.0, 1.0),
    ParameterSpec("input_timeout", 0.5, "age (s) after which the latest twist/accel/wrench counts as zero (and the "
                  "online filter brakes to rest; the forward node's following-error check ignores an older "
                  "actuator/setpoint)", 0.0, 3600.0),
    ParameterSpec("home", [0.15, 0.0, 0.2, 0.0, 1.1], "home pose [alpha, beta, lambda, Yo, Zo] (rad, rad, rad, m, m)"),
    ParameterSpec("max_branch_jump", 0.2, "largest pose change between FK updates before it is a branch jump "
                  "(unit-free: rad, and m divided by the platform radius e)", 0.0, 100.0),
    ParameterSpec("marker_rate", 20.0, "largest rate (Hz) of RViz marker updates; 0 disables markers", 0.0, 1000.0),
    ParameterSpec("tf.publish", True, "forward node: broadcast base_frame -> platform_frame on /tf (false when "
                  "robot_state_publisher publishes the tree from platform/joint_states)"),
    ParameterSpec("limits.max_speed", 100.0, "largest accepted target twist: |v| + e |omega| (m/s), e the platform "
                  "radius", 1e-6, 1e6),
    ParameterSpec("limits.max_acceleration", 1e4, "largest accepted target acceleration: |a| + e |omega_dot| "
                  "(m/s^2)", 1e-6, 1e9),
    ParameterSpec("limits.max_wrench", 1e7, "largest accepted target wrench: |F| + |T| / e (N)", 1e-6, 1e12),
    # The drives (r1 r2 r3 in m, alpha lambda in rad; docs/planning.md "The limits"): what the planner keeps to. A value
    # of 1e6 and up means "no limit in practice". Efforts: the peaks along trajectories.demo_trajectory with the
    # paper's load and the example mass model are 581, 26, 551 kN and 125, 333 kN m; these leave >= 1.35x margin.
    ParameterSpec("limits.actuator_velocity", [0.2, 0.2, 0.2, 0.5, 0.5], "largest |actuator rate|: r1 r2 r3 (m/s; "
                  "ball/roller-screw electric cylinders run 0.1-0.3 m/s), alpha lambda (rad/s; geared motors)",
                  1e-9, 1e12),
    ParameterSpec("limits.actuator_acceleration", [1.0, 1.0, 1.0, 2.0, 2.0], "largest |actuator acceleration|: "
                  "r1 r2 r3 (m/s^2), alpha lambda (rad/s^2)", 1e-9, 1e12),
    ParameterSpec("limits.actuator_effort", [8.0e5, 8.0e5, 8.0e5, 2.0e5, 5.0e5], "largest |dynamic effort| (mass "
                  "model, gravity and load): Fa1 Fa2 Fa3 (N; roller-screw actuators), T_alpha T_lambda (N m); sized "
                  "for the demo trajectory with the paper's load", 1e-9, 1e12),
    ParameterSpec("limits.actuator_jerk", [10.0, 10.0, 10.0, 20.0, 20.0], "largest |actuator jerk| (online "
                  "filter): r1 r2 r3 (m/s^3), alpha lambda (rad/s^3)", 1e-9, 1e12),
    ParameterSpec("plan.rate", 1000.0, "points per second (Hz) of a planned trajectory's samples", 1.0, 100000.0),
    ParameterSpec("motion.online_filter", "none", "streamed set-points: 'none' (each solved target is commanded as "
                  "it arrives) or 'ruckig' (commands on a timer at motion.rate, each Ruckig's next state towards the "
                  "latest target within limits.actuator_velocity, _acceleration and _jerk)", choices=ONLINE_FILTERS),
    ParameterSpec("motion.rate", 1000.0, "rate (Hz) of the online filter's commands and of a stop's braking "
                  "set-points", 1.0, 10000.0),
    # The stop (docs/nodes.md "Stop and following error"): latched until the inverse node's ~/reset.
    ParameterSpec("motion.input_timeout", 0.0, "inverse node: a stream of targets (target/pose, one-point "
                  "target/trajectory: two within this time) that stops arriving for this long (s) brings a stop, "
                  "latched until ~/reset; 0: off (a stream may just end)", 0.0, 3600.0),
    ParameterSpec("limits.following_error", [0.005, 0.005, 0.005, 0.02, 0.02], "forward node: largest |set-point - "
                  "measured| (actuator/setpoint against joint_states): r1 r2 r3 (m), alpha lambda (rad); beyond it, "
                  "ERROR on /diagnostics", 1e-9, 1e6),
    ParameterSpec("motion.stop_on_following_error", False, "forward node: a following error beyond "
                  "limits.following_error also requests a stop (std_msgs/Bool true on emergency_stop)"),
    ParameterSpec("servo.enabled", False, "jogging: target/twist (base or platform frame) or target/actuator_jog "
                  "alone moves the platform from the current set-point; its state on servo/status (docs/jogging.md)"),
    ParameterSpec("servo.rate", 100.0, "rate (Hz) of the jog's set-points", 1.0, 2000.0),
    ParameterSpec("servo.timeout", 0.2, "age (s) of the latest jog command (target/twist, target/actuator_jog) "
                  "after which the jog stops (within the acceleration limits)", 0.001, 60.0),
    ParameterSpec("servo.slowdown_condition", 200.0, "condition number from which the jog slows down (to a stop at "
                  "limits.max_condition)", 1.0, 1e12),
    ParameterSpec("servo.clearance_slowdown", 0.05, "clearance (m) from which the jog slows down (to a stop before "
                  "limits.min_clearance; docs/clearance.md)", 0.0, 100.0),
    # The clearance model (core.clearance; docs/clearance.md): the bodies, the tool and the part, in metres.
    ParameterSpec("limits.check_clearance", True, "refuse every motion whose clearance (the least distance between "
                  "two bodies of the machine, its tool and its part) is below limits.min_clearance"),
    ParameterSpec("limits.min_clearance", 0.005, "smallest accepted clearance (m) between any checked pair of bodies",
                  0.0, 100.0),
    ParameterSpec("bodies.cylinder_radius", 0.03, "radius (m) of each SPS leg's cylinder, a capsule from A_i along the "
                  "leg", 0.0, 10.0),
    ParameterSpec("bodies.cylinder_length", 0.75, "length (m) of each SPS leg's cylinder from A_i toward a_i",
                  0.0, 100.0),
    ParameterSpec("bodies.rod_radius", 0.02, "radius (m) of each SPS leg's rod, a capsule from a_i back along the leg",
                  0.0, 10.0),
    ParameterSpec("bodies.rod_length", 0.65, "length (m) of each SPS leg's rod from a_i toward A_i", 0.0, 100.0),
    ParameterSpec("bodies.upu_cylinder_radius", 0.0, "the UPU leg's (r2) cylinder radius (m); 0: "
                  "bodies.cylinder_radius", 0.0, 10.0),
    ParameterSpec("bodies.upu_cylinder_length", 0.0, "the UPU leg's cylinder length (m); 0: bodies.cylinder_length",
                  0.0, 100.0),
    ParameterSpec("bodies.upu_rod_radius", 0.0, "the UPU leg's rod radius (m); 0: bodies.rod_radius", 0.0, 10.0),
    ParameterSpec("bodies.upu_rod_length", 0.0, "the UPU leg's rod length (m); 0: bodies.rod_length", 0.0, 100.0),
    ParameterSpec("bodies.platform_thickness", 0.01, "thickness (m) of the platform plate: the joints' triangle, "
                  "rounded, above them", 0.0, 10.0),
    ParameterSpec("bodies.base_thickness", 0.01, "thickness (m) of the base plate: the joints' triangle, rounded, "
                  "below them", 0.0, 10.0),
    ParameterSpec("bodies.spindle_radius", 0.04, "radius (m) of the spindle, a capsule continuing from the tool's end "
                  "along tool.axis", 0.0, 10.0),
    ParameterSpec("bodies.spindle_length", 0.04, "length (m) of the spindle (the default sits on the platform; the "
                  "usual build hangs through it: docs/clearance.md)", 0.0, 100.0),
    ParameterSpec("tool.offset", [0.0, 0.0, 0.1], "the tool tip (TCP) in the platform frame (m), from o",
                  -100.0, 100.0),
    ParameterSpec("tool.axis", [0.0, 0.0, -1.0], "unit vector in the platform frame from the tip toward the spindle "
                  "(the APT i, j, k direction)", -1.0, 1.0),
    ParameterSpec("tool.length", 0.05, "the cutter's length (m) from the tip along tool.axis", 0.0, 100.0),
    ParameterSpec("tool.radius", 0.005, "the cutter's radius (m)", 0.0, 10.0),
    ParameterSpec("workpiece.position", [0.0, 0.0, 1.2], "origin of the part frame in the base frame (m)",
                  -1000.0, 1000.0),
    ParameterSpec("workpiece.orientation", [1.0, 0.0, 0.0, 0.0], "the part frame's unit quaternion (x, y, z, w) in the "
                  "base frame; the default's +z points down, toward the spindle at the upright pose", -1.0, 1.0),
    ParameterSpec("workpiece.size", [0.0, 0.0, 0.0], "the part as a box (x, y, z extents, m) under the part frame's "
                  "z = 0, centred on its origin; all zero: no part", 0.0, 1000.0),
    ParameterSpec("max_trajectory_points", 10000, "largest target/trajectory accepted (points)", 1, 1000000),
    ParameterSpec("controller.fields", ["positions"], "fields of controller/joint_trajectory points",
                  choices=CONTROLLER_FIELDS),
    ParameterSpec("controller.time_from_start", 0.02, "time_from_start (s) of a streamed set-point on "
                  "controller/joint_trajectory (its header stamp is 0: the controller starts it now; > 0: at 0 every "
                  "set-point would be a step)", 1e-6, 3600.0),
    ParameterSpec("controller.commands", "positions", "what controller/commands carries",
                  choices=CONTROLLER_COMMANDS),
    # The mass model (docs/dynamics.md); all masses zero = the static efforts of Eq. 12b.
    ParameterSpec("dynamics.gravity", [0.0, 0.0, -9.81], "gravity (m/s^2) in the base frame", -1000.0, 1000.0),
    ParameterSpec("dynamics.platform.mass", 0.0, "platform mass (kg)", 0.0, 1e6),
    ParameterSpec("dynamics.platform.com", [0.0, 0.0, 0.0], "platform centre of mass (m), platform frame, from o",
                  -100.0, 100.0),
    ParameterSpec("dynamics.platform.inertia", [0.0] * 6, "platform inertia about its CoM (kg m^2), platform "
                  "axes: Ixx Iyy Izz Ixy Ixz Iyz", -1e6, 1e6),
    ParameterSpec("dynamics.legs.lower_mass", 0.0, "mass of each leg's lower body, the cylinder hinged at A_i (kg)",
                  0.0, 1e6),
    ParameterSpec("dynamics.legs.lower_com", 0.0, "its centre of mass (m) from A_i along the leg", -100.0, 100.0),
    ParameterSpec("dynamics.legs.lower_inertia", [0.0, 0.0], "its inertia about the CoM (kg m^2): transverse, "
                  "axial", 0.0, 1e6),
    ParameterSpec("dynamics.legs.upper_mass", 0.0, "mass of each leg's upper body, the rod hinged at a_i (kg)",
                  0.0, 1e6),
    ParameterSpec("dynamics.legs.upper_com", 0.0, "its centre of mass (m) from a_i towards A_i", -100.0, 100.0),
    ParameterSpec("dynamics.legs.upper_inertia", [0.0, 0.0], "its inertia about the CoM (kg m^2): transverse, "
                  "axial", 0.0, 1e6),
    # The simulated machine (upu5dof_sim; docs/simulator.md). Gains suit the example mass model.
    ParameterSpec("sim.rate", 1000.0, "integration rate (Hz): fixed-step RK4", 10.0, 100000.0),
    ParameterSpec("sim.publish_rate", 100.0, "rate (Hz, simulated time) of joint_states, /clock and markers",
                  1.0, 10000.0),
    ParameterSpec("sim.command_interface", "position", "what the drives take: position | velocity | effort",
                  choices=SIM_INTERFACES),
    ParameterSpec("sim.kp", [1.3e7, 1.3e7, 1.3e7, 2.05e7, 1.8e6], "servo stiffness per actuator (N/m, N m/rad)",
                  0.0, 1e12),
    ParameterSpec("sim.kd", [8000.0, 8000.0, 8000.0, 12000.0, 1200.0], "servo damping per actuator (N s/m, N m s/rad)",
                  0.0, 1e12),
    ParameterSpec("sim.external_wrench", [0.0] * 6, "load (F, T) on the platform at o (N, N m) until target/wrench "
                  "arrives", -1e9, 1e9),
    ParameterSpec("sim.publish_clock", False, "publish /clock (rosgraph_msgs/Clock) with the simulated time and "
                  "stamp every output with it; false: stamp with the node's clock (wall time). Fixed at start-up",
                  read_only=True),
    ParameterSpec("sim.real_time_factor", 1.0, "simulated seconds per wall second; 0 = as fast as possible",
                  0.0, 1000.0),
    # The stiffness model (core.stiffness; docs/stiffness.md): lumped springs on the joint coordinates of J's rows.
    ParameterSpec("stiffness.leg_axial", [1.0e8, 1.0e8, 1.0e8], "axial stiffness (N/m) of each leg's drive and "
                  "screw, r1 r2 r3: a roller-screw cylinder of ~1 m (screw E A / L ~ 2e8 N/m in series with its nut, "
                  "bearings and joints)", 1.0, 1e15),
    ParameterSpec("stiffness.rotary", [1.0e7, 1.0e7], "torsional stiffness (N m/rad) of the alpha and lambda drives: "
                  "a large precision reducer (RV/cycloidal class) with its output bearing", 1.0, 1e15),
    ParameterSpec("stiffness.constraint", 2.0e8, "the UPU leg's stiffness (N/m) along its constraint force line "
                  "(Fc along c through Q, the direction the drives do not control): its bending under Fc, a ~1.1 m "
                  "steel leg of ~0.28 m section, and its joints; a rigid part is a large number, 0 or inf are "
                  "refused", 1.0, 1e15),
    # The built machine's geometric errors (docs/calibration.md; `upu5dof calibrate` writes them): all zero is the
    # nominal machine, and then every result is the nominal one, bit for bit.
    *(ParameterSpec(f"calibration.{g.name}", [0.0] * g.size, f"{g.description} ({g.unit})", -1.0, 1.0)
      for g in calibration_table.GROUPS),
)
SPEC_BY_NAME: Dict[str, ParameterSpec] = {p.name: p for p in PARAMETERS}
