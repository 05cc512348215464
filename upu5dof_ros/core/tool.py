"""The tool and the part (workpiece) frames: where the tool tip (TCP) sits on the platform and which way its axis
points, and where the part frame sits in the base frame. SI units: metres; quaternions xyzw.

- `tool.offset` (3): the tip in the platform frame {m}, from o.
- `tool.axis` (3): a unit vector in {m}, from the tip toward the spindle (the APT i, j, k direction).
- `tool.length`, `tool.radius`: the cutter, a capsule from the tip along the axis (core.clearance).
- `workpiece.position` (3), `workpiece.orientation` (xyzw): the part frame in the base frame. Its +z points toward
  the spindle at the upright pose (the CAM convention): the default turns base_link half a turn about x.
- `workpiece.size` (3): the part as a box (x, y, z extents, m) whose top face is the part frame's z = 0, centred on
  its origin; all zero: no part.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Tuple

import numpy as np
from numpy.typing import NDArray

from .constants import QUATERNION_NORM_TOLERANCE
from .errors import ConfigError
from .geometry import Rebuilt
from .rotations import matrix_from_quaternion, unit_norm

#: A tool axis is a unit vector within this (THE unit rule, core.rotations): a parameter is refused, never
#: renormalised.
AXIS_NORM_TOLERANCE = QUATERNION_NORM_TOLERANCE


def _vector(name: str, value, n: int) -> Tuple[float, ...]:
    try:
        out = tuple(float(x) for x in value)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be {n} numbers, got {value!r}") from None
    if len(out) != n or not all(np.isfinite(out)):
        raise ConfigError(f"{name} must be {n} finite numbers, got {list(out)}")
    return out


def _length(name: str, value, low: float = 0.0) -> float:
    x = float(value)
    if not (np.isfinite(x) and x >= low):
        raise ConfigError(f"{name} must be a finite length >= {low:g} m, got {value!r}")
    return x


@dataclass(frozen=True)
class Tool(Rebuilt):
    """The tool on the platform: tip `offset` and unit `axis` (tip -> spindle) in {m}, the cutter's length and
    radius (m)."""

    offset: Tuple[float, float, float] = (0.0, 0.0, 0.1)
    axis: Tuple[float, float, float] = (0.0, 0.0, -1.0)
    length: float = 0.05
    radius: float = 0.005

    def __post_init__(self) -> None:
        object.__setattr__(self, "offset", _vector("tool.offset", self.offset, 3))
        axis = _vector("tool.axis", self.axis, 3)
        unit_norm(axis, "tool.axis", "vector", AXIS_NORM_TOLERANCE, error=ConfigError)
        object.__setattr__(self, "axis", axis)
        object.__setattr__(self, "length", _length("tool.length", self.length))
        object.__setattr__(self, "radius", _length("tool.radius", self.radius))


@dataclass(frozen=True)
class Workpiece(Rebuilt):
    """The part frame in the base frame (position, unit quaternion xyzw) and the part's box size (m; zero: none)."""

    position: Tuple[float, float, float] = (0.0, 0.0, 1.2)
    orientation: Tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    size: Tuple[float, float, float] = (0.0, 0.0, 0.0)
    rotation: NDArray[np.float64] = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        object.__setattr__(self, "position", _vector("workpiece.position", self.position, 3))
        quat = _vector("workpiece.orientation", self.orientation, 4)
        norm = float(unit_norm(quat, "workpiece.orientation", "quaternion (x, y, z, w)", error=ConfigError))
        object.__setattr__(self, "orientation", quat)
        size = _vector("workpiece.size", self.size, 3)
        if any(s < 0.0 for s in size) or (any(s > 0.0 for s in size) and not all(s > 0.0 for s in size)):
            raise ConfigError(f"workpiece.size must be three lengths > 0 m (a box), or all zero (no part), got "
                              f"{list(size)}")
        object.__setattr__(self, "size", size)
        R = matrix_from_quaternion(np.asarray(quat) / norm)
        R.flags.writeable = False
        object.__setattr__(self, "rotation", R)

    @property
    def has_box(self) -> bool:
        """Whether a part box is set (workpiece.size not all zero)."""
        return self.size[0] > 0.0
