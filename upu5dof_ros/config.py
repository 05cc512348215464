"""The project's parameters: one table (name, default, description, range) shared by the nodes and the CLI,
and loading of ROS 2 parameter files (`/**: ros__parameters: ...`) into Geometry, Limits and settings.

No rclpy import here: the nodes turn PARAMETERS into declared parameters with ParameterDescriptors.
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Dict, Iterable, Mapping, Optional, Tuple

import numpy as np
import yaml

from .core.actuator_limits import ActuatorLimits
from .core.calibration import parameters as calibration_table
from .core.calibration.model import CalibratedModel
from .core.clearance import Bodies
from .core.errors import ConfigError
from .core.files import NumberLoader, read_yaml_file
from .core.geometry import Geometry, Limits
from .core.mass import PARAMETER_OF, MassModel
from .core.pose import POLICIES
from .core.stiffness import PARAMETER_OF as STIFFNESS_PARAMETER_OF
from .core.stiffness import StiffnessModel
from .core.tool import Tool, Workpiece
from .parameter_table import (CONTROLLER_COMMANDS, CONTROLLER_FIELDS, ONLINE_FILTERS, PARAMETERS,  # noqa: F401
                              SIM_INTERFACES, SPEC_BY_NAME, ParameterSpec)

CONFIG_NAME = "upu5dof.yaml"
#: The example mass model shipped beside CONFIG_NAME (README "Inverse dynamics").
DYNAMICS_EXAMPLE_NAME = "upu5dof_dynamics_example.yaml"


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
    #: The clearance model's bodies, tool and part (bodies.*, tool.*, workpiece.*; core.clearance).
    bodies: Bodies = field(default_factory=Bodies)
    check_clearance: bool = True
    min_clearance: float = 0.005
    #: The calibrated machine (calibration.* parameters), None when they are all zero (the nominal kinematics).
    calibration: Optional[CalibratedModel] = None
    #: The lumped springs of the stiffness model (stiffness.*; core.stiffness).
    stiffness: StiffnessModel = field(default_factory=StiffnessModel)
    #: The stop and the following-error check (motion.input_timeout, limits.following_error, ...; nodes.stop).
    stop: "StopSettings" = field(default_factory=lambda: StopSettings())


@dataclass(frozen=True)
class StopSettings:
    """motion.input_timeout (s, 0 = off), limits.following_error (5 values: m m m rad rad) and
    motion.stop_on_following_error."""

    input_timeout: float = 0.0
    following_error: Tuple[float, ...] = (0.005, 0.005, 0.005, 0.02, 0.02)
    stop_on_following_error: bool = False


def stop_settings(values: Mapping[str, Any]) -> StopSettings:
    """StopSettings of the parameters (ConfigError unless limits.following_error is 5 positive finite numbers)."""
    x = values["limits.following_error"]
    if not isinstance(x, (list, tuple)) or len(x) != 5 or any(
            isinstance(e, bool) or not isinstance(e, (int, float)) or not 1e-9 <= e <= 1e6 for e in x):
        raise ConfigError(f"limits.following_error must be 5 numbers in [1e-09, 1e+06] (r1 r2 r3 in m, alpha lambda "
                          f"in rad), got {x!r}")
    return StopSettings(float(values["motion.input_timeout"]), tuple(float(e) for e in x),
                        bool(values["motion.stop_on_following_error"]))


@dataclass(frozen=True)
class ServoSettings:
    """servo.*: jogging by target/twist (nodes.servo)."""

    enabled: bool
    rate: float
    timeout: float
    slowdown_condition: float
    clearance_slowdown: float = 0.05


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
                                        slowdown_condition=float(v["servo.slowdown_condition"]),
                                        clearance_slowdown=float(v["servo.clearance_slowdown"])),
                    bodies=bodies_from_values(v), check_clearance=bool(v["limits.check_clearance"]),
                    min_clearance=float(v["limits.min_clearance"]),
                    calibration=calibration_model(geometry, v), stop=stop_settings(v),
                    stiffness=StiffnessModel(**{f: v[name] for f, name in STIFFNESS_PARAMETER_OF.items()}))


def bodies_from_values(values: Mapping[str, Any]) -> Bodies:
    """The clearance model's Bodies of the bodies.*, tool.* and workpiece.* parameters (ConfigError when invalid)."""
    for name in ("tool.offset", "tool.axis", "workpiece.position", "workpiece.orientation", "workpiece.size"):
        spec, x = SPEC_BY_NAME[name], values[name]
        if not isinstance(x, (list, tuple)) or len(x) != len(spec.default):
            raise ConfigError(f"{name} must be {len(spec.default)} numbers, got {x!r}")
        if any(isinstance(e, bool) or not isinstance(e, (int, float)) or not spec.low <= e <= spec.high for e in x):
            raise ConfigError(f"{name} = {list(x)}: each value must be a number in [{spec.low:g}, {spec.high:g}]")
    tool = Tool(offset=values["tool.offset"], axis=values["tool.axis"], length=values["tool.length"],
                radius=values["tool.radius"])
    part = Workpiece(position=values["workpiece.position"], orientation=values["workpiece.orientation"],
                     size=values["workpiece.size"])
    return Bodies(**{f.name: values[f"bodies.{f.name}"] for f in fields(Bodies) if f.init
                     and f"bodies.{f.name}" in SPEC_BY_NAME}, tool=tool, workpiece=part)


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
