"""The project's parameters: one table (name, default, description, range) shared by the nodes and the CLI,
and loading of ROS 2 parameter files (`/**: ros__parameters: ...`) into Geometry, Limits and settings.

No rclpy import here: the nodes turn PARAMETERS into declared parameters with ParameterDescriptors.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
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
from .core.stiffness import PARAMETER_OF as STIFFNESS_PARAMETER_OF
from .core.stiffness import StiffnessModel
from .core.tool import Tool, Workpiece
from .parameter_table import (CONTROLLER_COMMANDS, CONTROLLER_FIELDS, ONLINE_FILTERS, PARAMETERS,  # noqa: F401
                              SIM_INTERFACES, SPEC_BY_NAME, ParameterSpec)

CONFIG_NAME = "upu5dof.yaml"
#: The example mass model shipped beside CONFIG_NAME (docs/dynamics.md).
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
    """Validated configuration of the machine and of the nodes' behaviour: the typed groups of GROUPS, then one
    plain field per other parameter, named plain_field(its name) (test_config checks both against the table)."""

    geometry: Geometry
    limits: Limits
    actuator_limits: ActuatorLimits
    mass: MassModel
    sim: "SimSettings"
    servo: "ServoSettings"
    #: The clearance model's bodies, tool and part (bodies.*, tool.*, workpiece.*; core.clearance).
    bodies: Bodies
    #: The calibrated machine (calibration.* parameters), None when they are all zero (the nominal kinematics).
    calibration: Optional[CalibratedModel]
    #: The lumped springs of the stiffness model (stiffness.*; core.stiffness).
    stiffness: StiffnessModel
    #: The stop and the following-error check (motion.input_timeout, limits.following_error, ...; nodes.inverse.stop).
    stop: "StopSettings"
    base_frame: str
    platform_frame: str
    joint_names: Tuple[str, ...]
    description_prefix: str
    constraint_policy: str
    constraint_tolerance: float
    input_timeout: float
    home: Tuple[float, ...]
    max_branch_jump: float
    marker_rate: float
    tf_publish: bool
    limits_max_speed: float
    limits_max_acceleration: float
    limits_max_wrench: float
    limits_check_clearance: bool
    limits_min_clearance: float
    plan_rate: float
    motion_online_filter: str
    motion_rate: float
    max_trajectory_points: int
    controller_fields: Tuple[str, ...]
    controller_time_from_start: float
    controller_commands: str


@dataclass(frozen=True)
class StopSettings:
    """motion.input_timeout (s, 0 = off), limits.following_error (5 values: m m m rad rad) and
    motion.stop_on_following_error."""

    input_timeout: float = 0.0
    following_error: Tuple[float, ...] = (0.005, 0.005, 0.005, 0.02, 0.02)
    stop_on_following_error: bool = False


def stop_settings(values: Mapping[str, Any]) -> StopSettings:
    """StopSettings of the (checked) parameters."""
    return StopSettings(values["motion.input_timeout"], values["limits.following_error"],
                        values["motion.stop_on_following_error"])


@dataclass(frozen=True)
class ServoSettings:
    """servo.*: jogging by target/twist (nodes.inverse.servo)."""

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
    """SimSettings of the (checked) sim.* parameters (ConfigError when the publish rate exceeds the rate)."""
    out = SimSettings(**{f.name: values[f"sim.{f.name}"] for f in fields(SimSettings) if f.name != "max_effort"},
                      max_effort=values["limits.actuator_effort"])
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


#: The typed groups of Settings and the parameters each reads (a name, or a prefix ending in "." or "_"); True
#: where the group's own model checks its lists first (its messages name the rule: "must be >= 0", "5 positive
#: finite values"), the table's rule (ParameterSpec.checked) right after it. Every parameter that no group reads is
#: a plain field of Settings, named plain_field(name).
GROUPS: Dict[str, Tuple[Tuple[str, ...], bool]] = {
    "geometry": (("geometry.",), False),
    "limits": (("limits.leg_min", "limits.leg_max", "limits.alpha", "limits.beta", "limits.lambda",
                "limits.max_condition"), False),
    "actuator_limits": (("limits.actuator_",), True),
    "mass": (("dynamics.",), True),
    "sim": (("sim.",), False),
    "servo": (("servo.",), False),
    "bodies": (("bodies.", "tool.", "workpiece."), False),
    "calibration": (("calibration.",), True),
    "stiffness": (("stiffness.",), True),
    "stop": (("motion.input_timeout", "limits.following_error", "motion.stop_on_following_error"), False),
}


def group_of(name: str) -> Optional[str]:
    """The Settings group that reads the parameter `name`, or None for a plain field."""
    for group, (keys, _) in GROUPS.items():
        if any(name == k or (k[-1] in "._" and name.startswith(k)) for k in keys):
            return group
    return None


def plain_field(name: str) -> str:
    """The Settings field of a parameter no group reads: its name with "." -> "_" (tf.publish -> tf_publish)."""
    return name.replace(".", "_")


PLAIN = tuple(p for p in PARAMETERS if group_of(p.name) is None)


def settings_from_values(values: Mapping[str, Any]) -> Settings:
    """Validate a flat parameter mapping (missing names take defaults); ConfigError with the reason if invalid.

    Every value first passes its ParameterSpec.checked (type, length, finite, range, choices; for the lists of a
    group marked True in GROUPS, right after that group's own model); then the rules between values."""
    raw = {**defaults(), **values}
    later = {p.name for p in PARAMETERS if isinstance(p.default, list) and GROUPS.get(group_of(p.name) or "",
                                                                                     ((), False))[1]}
    v = {p.name: raw[p.name] if p.name in later else p.checked(raw[p.name]) for p in PARAMETERS}
    geometry = Geometry(v["geometry.base_side"], v["geometry.platform_side"])
    limits = Limits(leg_min=v["limits.leg_min"], leg_max=v["limits.leg_max"], alpha=v["limits.alpha"],
                    beta=v["limits.beta"], lambda_=v["limits.lambda"], max_condition=v["limits.max_condition"])
    if len(set(v["joint_names"])) != 5 or not all(v["joint_names"]):
        raise ConfigError(f"joint_names must be 5 distinct non-empty names, got {list(v['joint_names'])}")
    for frame in ("base_frame", "platform_frame"):
        if not v[frame]:
            raise ConfigError(f"{frame} must be a non-empty frame id")
    fields_ = v["controller.fields"]
    if not {"positions", "velocities"} & set(fields_):
        raise ConfigError(f"controller.fields {list(fields_)} needs positions or velocities: "
                          "joint_trajectory_controller rejects points with neither")
    if not all(c.isalnum() or c in "_/" for c in v["description.prefix"]):
        raise ConfigError(f"description.prefix must be letters, digits, '_' or '/', got {v['description.prefix']!r}")
    groups = dict(
        geometry=geometry, limits=limits, mass=mass_model(v),
        actuator_limits=ActuatorLimits(velocity=v["limits.actuator_velocity"],
                                       acceleration=v["limits.actuator_acceleration"],
                                       effort=v["limits.actuator_effort"], jerk=v["limits.actuator_jerk"]),
        calibration=calibration_model(geometry, v),
        stiffness=StiffnessModel(**{f: v[name] for f, name in STIFFNESS_PARAMETER_OF.items()}))
    v.update({name: SPEC_BY_NAME[name].checked(raw[name]) for name in later})
    groups.update(sim=sim_settings(v), servo=ServoSettings(**{f.name: v[f"servo.{f.name}"] for f in
                                                              fields(ServoSettings)}),
                  bodies=bodies_from_values(v), stop=stop_settings(v))
    return Settings(**groups, **{plain_field(p.name): v[p.name] for p in PLAIN})


def bodies_from_values(values: Mapping[str, Any]) -> Bodies:
    """The clearance model's Bodies of the (checked) bodies.*, tool.* and workpiece.* parameters."""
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
