"""The geometric error model of a built 2SPS+UPU (docs/calibration.md): the calibration.* parameters, one table, and the
packed model (kernels.layout.CAL_*) they give with the nominal geometry. All zero is the nominal machine.

The UPU leg is the chain R1 (alpha), R2 (passive), P (r2), R3 (passive), R4 (lambda); nominally every axis passes
through A_2 at zero joint values, with directions Z, X, Z, X, Y. Joint i's error is a rigid motion C_i of its
nominal axis: turned by the rotation vector `tilt` = t1 e1 + t2 e2 about A_2, then moved by `shift` = s1 e1 + s2 e2,
with (e1, e2) the two base axes across the nominal one (Z: X, Y; X: Y, Z; Y: Z, X). The prismatic joint has only
a tilt (a direction). The SPS ball centres move by their vectors (A_1, A_3 in the base frame; a_1, a_3 in the
platform frame). Readings are offset: joint value = reading + offset (r1 r2 r3 in m, alpha lambda in rad). The
measured frame (what a tracker sees) is the platform frame moved by `frame.position` (m) and turned by the
rotation vector `frame.rotation` (rad), both in the platform frame.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Mapping, Tuple

import numpy as np
from numpy.typing import NDArray

from ..errors import ConfigError
from ..geometry import Geometry
from ..kernels.layout import (CAL_AXES, CAL_BASE_BALLS, CAL_HOME_BALLS, CAL_HOME_R, CAL_HOME_T, CAL_OFFSETS,
                              CAL_POINTS, CAL_SIZE)
from ..rotations import matrix_from_rotvec

X, Y, Z = np.eye(3)
#: The chain's joints: name, nominal axis, the two directions across it (tilt and shift components).
JOINTS = (("r1_axis", Z, (X, Y)), ("r2_axis", X, (Y, Z)), ("prismatic", Z, (X, Y)), ("r3_axis", X, (Y, Z)),
          ("r4_axis", Y, (Z, X)))
_AXIS_LETTER = {0: "x", 1: "y", 2: "z"}


@dataclass(frozen=True)
class ErrorGroup:
    """One calibration.* parameter: a double array of `size` values in `unit`, named per component."""

    name: str
    size: int
    unit: str
    description: str
    components: Tuple[str, ...]


def _across(k: int) -> Tuple[str, ...]:
    return tuple(_AXIS_LETTER[int(np.argmax(d))] for d in JOINTS[k][2])


def _groups() -> Tuple[ErrorGroup, ...]:
    out = []
    for k, (name, axis, _) in enumerate(JOINTS):
        across = _across(k)
        label = {"r1_axis": "R1 (alpha motor)", "r2_axis": "R2 (passive)", "prismatic": "P (r2)",
                 "r3_axis": "R3 (passive)", "r4_axis": "R4 (lambda motor)"}[name]
        nominal = _AXIS_LETTER[int(np.argmax(axis))].upper()
        out.append(ErrorGroup(f"{name}.tilt", 2, "rad", f"{label} axis (nominal {nominal} through A_2): rotation "
                              f"vector components about {across[0]}, {across[1]}", across))
        if name != "prismatic":
            out.append(ErrorGroup(f"{name}.shift", 2, "m", f"{label} axis: displacement along {across[0]}, "
                                  f"{across[1]} (base frame, zero joint values)", across))
    for name, frame in (("base_ball_1", "base"), ("base_ball_3", "base"), ("platform_ball_1", "platform"),
                        ("platform_ball_3", "platform")):
        out.append(ErrorGroup(name, 3, "m", f"SPS ball centre {'A' if frame == 'base' else 'a'}_{name[-1]}: "
                              f"displacement, {frame} frame", ("x", "y", "z")))
    out.append(ErrorGroup("offsets", 5, "m, m, m, rad, rad", "encoder zero offsets r1 r2 r3 alpha lambda (joint "
                          "value = reading + offset)", ("r1", "r2", "r3", "alpha", "lambda")))
    out.append(ErrorGroup("frame.position", 3, "m", "measured frame's origin from the platform frame's o, "
                          "platform frame", ("x", "y", "z")))
    out.append(ErrorGroup("frame.rotation", 3, "rad", "measured frame's turn from the platform frame: rotation "
                          "vector, platform frame", ("x", "y", "z")))
    return tuple(out)


#: The calibration.* parameters, in the order of the flat parameter vector.
GROUPS: Tuple[ErrorGroup, ...] = _groups()
#: Each group's slice of the flat vector.
SLICES: Dict[str, slice] = {}
_start = 0
for _g in GROUPS:
    SLICES[_g.name] = slice(_start, _start + _g.size)
    _start += _g.size
#: Length of the flat parameter vector (41).
SIZE = _start
#: One name per element of the flat vector ("r1_axis.tilt.x", "offsets.lambda", ...).
NAMES: Tuple[str, ...] = tuple(f"{g.name}.{c}" for g in GROUPS for c in g.components)
#: The unit of each element.
UNITS: Tuple[str, ...] = tuple(u for g in GROUPS for u in ([g.unit] * g.size if g.name != "offsets"
                                                          else ["m", "m", "m", "rad", "rad"]))


def vector_from_values(values: Mapping[str, object]) -> NDArray[np.float64]:
    """The flat vector (SIZE,) from {group name: its list} (missing groups are zero); a wrong length or a value
    that is not a finite number raises ConfigError naming the parameter."""
    p = np.zeros(SIZE)
    for name, v in values.items():
        if name not in SLICES:
            raise ConfigError(f"unknown parameter calibration.{name} (known: {', '.join(SLICES)})")
        try:
            a = np.asarray(v, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise ConfigError(f"calibration.{name} must be a list of numbers, got {v!r}") from None
        sl = SLICES[name]
        if a.size != sl.stop - sl.start:
            raise ConfigError(f"calibration.{name} needs {sl.stop - sl.start} values, got {a.size}")
        if not np.all(np.isfinite(a)):
            raise ConfigError(f"calibration.{name} is not finite: {a.tolist()}")
        p[sl] = a
    return p


def values_from_vector(p: NDArray[np.float64]) -> Dict[str, list]:
    """{group name: list of floats}: the parameter-file form of a flat vector."""
    return {g.name: [float(x) for x in p[SLICES[g.name]]] for g in GROUPS}


def joint_motion(geom: Geometry, p, k: int) -> Tuple[object, object]:
    """C_k = (R, t): the rigid motion that takes joint k's nominal axis to the calibrated one (x -> R (x - A_2) +
    A_2 + shift). Works on complex p too."""
    name, _, (e1, e2) = JOINTS[k]
    tilt = p[SLICES[f"{name}.tilt"]]
    R = matrix_from_rotvec(tilt[0] * e1 + tilt[1] * e2)
    A2 = geom.base_joints[1]
    shift = p[SLICES[f"{name}.shift"]] if name != "prismatic" else np.zeros(2)
    return R, A2 + shift[0] * e1 + shift[1] * e2 - R @ A2


def home_origin(geom: Geometry) -> NDArray[np.float64]:
    """The platform frame's origin at zero joint values (the leg of length 0: a_2 on A_2), rotation identity."""
    return geom.base_joints[1] - geom.platform_joints[1]


def frame_motion(p) -> Tuple[object, object]:
    """The measured frame in the platform frame: (R, t) = (rotation of frame.rotation, frame.position)."""
    return matrix_from_rotvec(p[SLICES["frame.rotation"]]), p[SLICES["frame.position"]]


def pack(geom: Geometry, p: NDArray[np.float64]) -> NDArray[np.float64]:
    """The kernels' packed model (layout.CAL_*) of the machine with error vector p (SIZE,)."""
    p = np.asarray(p, dtype=np.float64)
    cal = np.zeros(CAL_SIZE)
    A2 = geom.base_joints[1]
    for k, (_, axis, _) in enumerate(JOINTS):
        R, t = joint_motion(geom, p, k)
        cal[CAL_AXES + 3 * k:CAL_AXES + 3 * k + 3] = R @ axis
        cal[CAL_POINTS + 3 * k:CAL_POINTS + 3 * k + 3] = R @ A2 + t
    t0 = home_origin(geom)
    RX, tX = frame_motion(p)
    cal[CAL_HOME_R:CAL_HOME_R + 9] = RX.ravel()
    cal[CAL_HOME_T:CAL_HOME_T + 3] = t0 + tX
    cal[CAL_BASE_BALLS:CAL_BASE_BALLS + 3] = geom.base_joints[0] + p[SLICES["base_ball_1"]]
    cal[CAL_BASE_BALLS + 3:CAL_BASE_BALLS + 6] = geom.base_joints[2] + p[SLICES["base_ball_3"]]
    cal[CAL_HOME_BALLS:CAL_HOME_BALLS + 3] = t0 + geom.platform_joints[0] + p[SLICES["platform_ball_1"]]
    cal[CAL_HOME_BALLS + 3:CAL_HOME_BALLS + 6] = t0 + geom.platform_joints[2] + p[SLICES["platform_ball_3"]]
    cal[CAL_OFFSETS:CAL_OFFSETS + 5] = p[SLICES["offsets"]]
    cal.flags.writeable = False
    return cal
