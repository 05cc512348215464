"""The project's parameters: one table (name, default, description, range) shared by the nodes and the CLI,
and loading of ROS 2 parameter files (`/**: ros__parameters: ...`) into Geometry, Limits and settings.

No rclpy import here: the nodes turn PARAMETERS into declared parameters with ParameterDescriptors.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, Iterable, Mapping, Optional, Tuple

import numpy as np
import yaml

from .core.actuator_limits import ActuatorLimits
from .core.calibration import parameters as calibration_table
from .core.calibration.model import CalibratedModel
from .core.constants import COMMAND_FIELDS
from .core.errors import ConfigError
from .core.files import NumberLoader, read_yaml_file
from .core.geometry import Geometry, Limits
from .core.mass import PARAMETER_OF, MassModel
from .core.pose import POLICIES

CONFIG_NAME = "upu5dof.yaml"
#: The example mass model shipped beside CONFIG_NAME (README "Inverse dynamics").
DYNAMICS_EXAMPLE_NAME = "upu5dof_dynamics_example.yaml"
#: JointTrajectoryPoint fields that controller/joint_trajectory may carry, and what controller/commands may carry.
CONTROLLER_FIELDS = COMMAND_FIELDS
CONTROLLER_COMMANDS = ("positions", "velocities", "effort")
#: What the simulator's drives take (sim.command_interface).
SIM_INTERFACES = ("position", "velocity", "effort")
#: How streamed set-points reach the drives (motion.online_filter; nodes.online).
ONLINE_FILTERS = ("none", "ruckig")


def params_file_candidates(name: str = CONFIG_NAME) -> list[Path]:
    """Where msg_config/<name> may be, in order: beside the source tree (a checkout), the package's share
    folder from the ament index (a colcon install or a sourced workspace), and under sys.prefix (pip, the venv)."""
    import sys
    out = [Path(__file__).resolve().parent.parent / "msg_config" / name]
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
        try:
            out.append(Path(get_package_share_directory("upu5dof_ros")) / "msg_config" / name)
        except (PackageNotFoundError, ValueError, LookupError, OSError):   # OSError: no AMENT_PREFIX_PATH
            pass
    except ImportError:                                  # ament_index_python not installed
        pass
    out.append(Path(sys.prefix) / "share" / "upu5dof_ros" / "msg_config" / name)
    return out


def default_params_file(name: str = CONFIG_NAME) -> Optional[Path]:
    """The first existing file of params_file_candidates(name), or None."""
    return next((p for p in params_file_candidates(name) if p.is_file()), None)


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
    ParameterSpec("input_timeout", 0.5, "age (s) after which the latest twist/accel/wrench counts as zero",
                  0.0, 3600.0),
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
    # The drives (r1 r2 r3 in m, alpha lambda in rad; docs/planning.md "Limits"): what the planner keeps to. A value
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
    ParameterSpec("motion.rate", 1000.0, "rate (Hz) of the online filter's commands", 1.0, 10000.0),
    ParameterSpec("servo.enabled", False, "jogging: target/twist alone moves the platform from the current set-point "
                  "(docs/jogging.md)"),
    ParameterSpec("servo.rate", 100.0, "rate (Hz) of the jog's set-points", 1.0, 2000.0),
    ParameterSpec("servo.timeout", 0.2, "age (s) of the latest target/twist after which the jog stops (within the "
                  "acceleration limits)", 0.001, 60.0),
    ParameterSpec("servo.slowdown_condition", 200.0, "condition number from which the jog slows down (to a stop at "
                  "limits.max_condition)", 1.0, 1e12),
    ParameterSpec("max_trajectory_points", 10000, "largest target/trajectory accepted (points)", 1, 1000000),
    ParameterSpec("controller.fields", ["positions"], "fields of controller/joint_trajectory points",
                  choices=CONTROLLER_FIELDS),
    ParameterSpec("controller.time_from_start", 0.02, "time_from_start (s) of a streamed set-point on "
                  "controller/joint_trajectory (its header stamp is 0: the controller starts it now; > 0: at 0 every "
                  "set-point would be a step)", 1e-6, 3600.0),
    ParameterSpec("controller.commands", "positions", "what controller/commands carries",
                  choices=CONTROLLER_COMMANDS),
    # The mass model (README "Inverse dynamics"); all masses zero = the static efforts of Eq. 12b.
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
    # The simulated machine (upu5dof_sim; README "Simulator"). Gains suit the example mass model (README "Simulator").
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
    # The built machine's geometric errors (docs/calibration.md; `upu5dof calibrate` writes them): all zero is the
    # nominal machine, and then every result is the nominal one, bit for bit.
    *(ParameterSpec(f"calibration.{g.name}", [0.0] * g.size, f"{g.description} ({g.unit})", -1.0, 1.0)
      for g in calibration_table.GROUPS),
)
SPEC_BY_NAME: Dict[str, ParameterSpec] = {p.name: p for p in PARAMETERS}


@dataclass(frozen=True)
class Settings:
    """Validated configuration of the machine and of the nodes' behaviour."""

    geometry: Geometry
    limits: Limits
    base_frame: str
    platform_frame: str
    joint_names: Tuple[str, ...]
    constraint_policy: str
    constraint_tolerance: float
    input_timeout: float
    home: Tuple[float, ...]
    max_branch_jump: float
    marker_rate: float
    tf_publish: bool
    max_speed: float
    max_acceleration: float
    max_wrench: float
    max_trajectory_points: int
    controller_fields: Tuple[str, ...]
    controller_time_from_start: float
    controller_commands: str
    mass: MassModel
    sim: "SimSettings"
    actuator_limits: ActuatorLimits
    plan_rate: float
    online_filter: str
    motion_rate: float
    description_prefix: str = ""
    servo: "ServoSettings" = None  # type: ignore[assignment]
    #: The calibrated machine (calibration.* parameters), None when they are all zero (the nominal kinematics).
    calibration: Optional[CalibratedModel] = None


@dataclass(frozen=True)
class ServoSettings:
    """servo.*: jogging by target/twist (nodes.servo)."""

    enabled: bool
    rate: float
    timeout: float
    slowdown_condition: float


@dataclass(frozen=True)
class SimSettings:
    """The simulator's parameters (sim.*), validated."""

    rate: float
    publish_rate: float
    command_interface: str
    kp: Tuple[float, ...]
    kd: Tuple[float, ...]
    max_effort: Tuple[float, ...]         # the drives' saturation: limits.actuator_effort (one number per drive)
    external_wrench: Tuple[float, ...]
    publish_clock: bool
    real_time_factor: float


def sim_settings(values: Mapping[str, Any]) -> SimSettings:
    """SimSettings of the sim.* parameters (ConfigError with the reason when invalid)."""
    def floats(name: str, n: int) -> Tuple[float, ...]:
        out = tuple(float(x) for x in values[name])
        if len(out) != n:
            raise ConfigError(f"{name} must have {n} values, got {list(out)}")
        return out
    if values["sim.command_interface"] not in SIM_INTERFACES:
        raise ConfigError(f"sim.command_interface must be one of {SIM_INTERFACES}, got "
                            f"{values['sim.command_interface']!r}")
    out = SimSettings(rate=float(values["sim.rate"]), publish_rate=float(values["sim.publish_rate"]),
                      command_interface=values["sim.command_interface"], kp=floats("sim.kp", 5),
                      kd=floats("sim.kd", 5), max_effort=floats("limits.actuator_effort", 5),
                      external_wrench=floats("sim.external_wrench", 6),
                      publish_clock=bool(values["sim.publish_clock"]),
                      real_time_factor=float(values["sim.real_time_factor"]))
    if out.publish_rate > out.rate:
        raise ConfigError(f"sim.publish_rate {out.publish_rate:g} Hz must not exceed sim.rate {out.rate:g} Hz")
    return out


def defaults() -> Dict[str, Any]:
    return {p.name: p.default for p in PARAMETERS}


def flatten(tree: Mapping[str, Any], prefix: str = "") -> Dict[str, Any]:
    """{'geometry': {'base_side': 1}} -> {'geometry.base_side': 1} (ROS parameter-file nesting)."""
    out: Dict[str, Any] = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def read_parameter_file(path: str | Path, node_names: Iterable[str] = ()) -> Dict[str, Any]:
    """Flat parameters of a ROS 2 parameter file: the `/**` section, then each named node's section over it."""
    with open(path, encoding="utf-8") as fh:
        data = yaml.load(fh, Loader=NumberLoader) or {}
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: not a ROS 2 parameter file (top level must be a mapping)")
    values: Dict[str, Any] = {}
    for section in ("/**", *node_names, *(f"/{n}" for n in node_names)):
        body = data.get(section)
        if isinstance(body, Mapping) and isinstance(body.get("ros__parameters"), Mapping):
            values.update(flatten(body["ros__parameters"]))
    unknown = sorted(set(values) - set(SPEC_BY_NAME))
    if unknown:
        raise ConfigError(f"{path}: unknown parameter(s) {', '.join(unknown)}")
    return values


def _pair(values: Mapping[str, Any], name: str) -> Tuple[float, float]:
    v = values[name]
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise ConfigError(f"{name} must be [min, max], got {v!r}")
    return float(v[0]), float(v[1])


def settings_from_values(values: Mapping[str, Any]) -> Settings:
    """Validate a flat parameter mapping (missing names take defaults); ConfigError with the reason if invalid."""
    v = {**defaults(), **values}
    for spec in PARAMETERS:
        x = v[spec.name]
        if spec.low is not None and isinstance(x, (int, float)) and not isinstance(x, bool):
            if not spec.low <= x <= spec.high:
                raise ConfigError(f"{spec.name} = {x} outside its range [{spec.low}, {spec.high}]")
        if spec.choices and isinstance(spec.default, str) and x not in spec.choices:
            raise ConfigError(f"{spec.name} must be one of {spec.choices}, got {x!r}")
    geometry = Geometry(float(v["geometry.base_side"]), float(v["geometry.platform_side"]))
    limits = Limits(leg_min=float(v["limits.leg_min"]), leg_max=float(v["limits.leg_max"]),
                    alpha=_pair(v, "limits.alpha"), beta=_pair(v, "limits.beta"),
                    lambda_=_pair(v, "limits.lambda"), max_condition=float(v["limits.max_condition"]))
    names = tuple(str(n) for n in v["joint_names"])
    if len(names) != 5 or len(set(names)) != 5 or not all(names):
        raise ConfigError(f"joint_names must be 5 distinct non-empty names, got {list(names)}")
    if v["constraint_policy"] not in POLICIES:
        raise ConfigError(f"constraint_policy must be one of {POLICIES}, got {v['constraint_policy']!r}")
    home = tuple(float(x) for x in v["home"])
    if len(home) != 5:
        raise ConfigError(f"home must be [alpha, beta, lambda, Yo, Zo], got {list(home)}")
    for frame in ("base_frame", "platform_frame"):
        if not isinstance(v[frame], str) or not v[frame]:
            raise ConfigError(f"{frame} must be a non-empty frame id")
    fields = tuple(str(f) for f in v["controller.fields"])
    if not fields or len(set(fields)) != len(fields) or not set(fields) <= set(CONTROLLER_FIELDS):
        raise ConfigError(f"controller.fields must be distinct names among {list(CONTROLLER_FIELDS)}, got "
                            f"{list(fields)}")
    if not {"positions", "velocities"} & set(fields):
        raise ConfigError(f"controller.fields {list(fields)} needs positions or velocities: "
                            "joint_trajectory_controller rejects points with neither")
    prefix = v["description.prefix"]
    if not isinstance(prefix, str) or not all(c.isalnum() or c in "_/" for c in prefix):
        raise ConfigError(f"description.prefix must be letters, digits, '_' or '/', got {prefix!r}")
    if v["controller.commands"] not in CONTROLLER_COMMANDS:
        raise ConfigError(f"controller.commands must be one of {CONTROLLER_COMMANDS}, got "
                            f"{v['controller.commands']!r}")
    return Settings(geometry=geometry, limits=limits, base_frame=v["base_frame"], platform_frame=v["platform_frame"],
                    joint_names=names, constraint_policy=v["constraint_policy"],
                    constraint_tolerance=float(v["constraint_tolerance"]), input_timeout=float(v["input_timeout"]),
                    home=home, max_branch_jump=float(v["max_branch_jump"]),
                    marker_rate=float(v["marker_rate"]),
                    tf_publish=bool(v["tf.publish"]), description_prefix=prefix,
                    max_speed=float(v["limits.max_speed"]),
                    max_acceleration=float(v["limits.max_acceleration"]), max_wrench=float(v["limits.max_wrench"]),
                    max_trajectory_points=int(v["max_trajectory_points"]),
                    controller_fields=fields,
                    controller_time_from_start=float(v["controller.time_from_start"]),
                    controller_commands=v["controller.commands"], mass=mass_model(v), sim=sim_settings(v),
                    actuator_limits=ActuatorLimits(velocity=v["limits.actuator_velocity"],
                                                   acceleration=v["limits.actuator_acceleration"],
                                                   effort=v["limits.actuator_effort"], jerk=v["limits.actuator_jerk"]),
                    plan_rate=float(v["plan.rate"]), online_filter=v["motion.online_filter"],
                    motion_rate=float(v["motion.rate"]),
                    servo=ServoSettings(enabled=bool(v["servo.enabled"]), rate=float(v["servo.rate"]),
                                        timeout=float(v["servo.timeout"]),
                                        slowdown_condition=float(v["servo.slowdown_condition"])),
                    calibration=calibration_model(geometry, v))


def calibration_model(geometry: Geometry, values: Mapping[str, Any]) -> Optional[CalibratedModel]:
    """The CalibratedModel of the calibration.* parameters, or None when every one is zero."""
    p = calibration_table.vector_from_values({g.name: values[f"calibration.{g.name}"]
                                              for g in calibration_table.GROUPS})
    return CalibratedModel(geometry, p) if np.any(p) else None


def mass_model(values: Mapping[str, Any]) -> MassModel:
    """The MassModel of the `dynamics.*` parameters (ConfigError when unphysical)."""
    return MassModel(**{name: values[param] for name, param in PARAMETER_OF.items()})


def load_settings(path: str | Path | None = None, node_names: Iterable[str] = ()) -> Settings:
    """Settings from a parameter file; the built-in defaults (equal to msg_config/upu5dof.yaml) when path is None."""
    return settings_from_values({} if path is None else read_parameter_file(path, node_names))



__all__ = ["PARAMETERS", "Settings", "load_settings", "settings_from_values", "read_parameter_file",
           "read_yaml_file"]
