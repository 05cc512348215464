"""The drives' limits (r1 r2 r3 alpha lambda): velocity, acceleration, effort and jerk, each a symmetric bound
|x_j| <= limit_j. Validated here; the parameters are `limits.actuator_*` (config.PARAMETERS)."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Tuple

import numpy as np
from numpy.typing import NDArray

from .errors import GeometryError

#: The units of each limit, legs first (r1 r2 r3), then the two motor angles (alpha lambda).
UNITS = {"velocity": ("m/s", "rad/s"), "acceleration": ("m/s^2", "rad/s^2"), "effort": ("N", "N m"),
         "jerk": ("m/s^3", "rad/s^3")}


@dataclass(frozen=True)
class ActuatorLimits:
    """|actuator rate| <= velocity, |acceleration| <= acceleration, |[Fa1 Fa2 Fa3 T_alpha T_lambda]| <= effort and
    |jerk| <= jerk (5 values each, SI). A very large value (1e6 and up) means "no limit in practice"."""

    velocity: Tuple[float, ...]
    acceleration: Tuple[float, ...]
    effort: Tuple[float, ...]
    jerk: Tuple[float, ...]

    def __post_init__(self) -> None:
        for name in UNITS:
            given = getattr(self, name)
            try:
                values = tuple(float(x) for x in given)
            except (TypeError, ValueError):
                values = ()
            if len(values) != 5 or not all(np.isfinite(x) and x > 0.0 for x in values):
                linear, angular = UNITS[name]
                raise GeometryError(f"limits.actuator_{name} must be 5 positive finite values (r1 r2 r3 in "
                                    f"{linear}, alpha lambda in {angular}), got {given!r}")
            object.__setattr__(self, name, values)

    def array(self, name: str) -> NDArray[np.float64]:
        """One limit as a (5,) array: 'velocity', 'acceleration', 'effort' or 'jerk'."""
        return np.array(getattr(self, name), dtype=np.float64)
