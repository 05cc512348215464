"""The drives' limits (r1 r2 r3 alpha lambda): velocity, acceleration, effort and jerk, each a symmetric bound
|x_j| <= limit_j. Validated here; the parameters are `limits.actuator_*` (config.PARAMETERS)."""
from __future__ import annotations

from dataclasses import dataclass
from operator import le
from typing import Tuple

import numpy as np
from numpy.typing import NDArray

from .errors import ConfigError

#: The units of each limit, legs first (r1 r2 r3), then the two motor angles (alpha lambda).
UNITS = {"velocity": ("m/s", "rad/s"), "acceleration": ("m/s^2", "rad/s^2"), "effort": ("N", "N m"),
         "jerk": ("m/s^3", "rad/s^3")}
#: What a streamed set-point is checked against (ActuatorLimits.exceeded), in this order.
CHECKED = ("velocity", "acceleration", "effort")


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
                raise ConfigError(f"limits.actuator_{name} must be 5 positive finite values (r1 r2 r3 in "
                                    f"{linear}, alpha lambda in {angular}), got {given!r}")
            object.__setattr__(self, name, values)

    def array(self, name: str) -> NDArray[np.float64]:
        """One limit as a (5,) array: 'velocity', 'acceleration', 'effort' or 'jerk'."""
        return np.array(getattr(self, name), dtype=np.float64)

    def exceeded(self, names, velocity: NDArray[np.float64], acceleration: NDArray[np.float64],
                 effort: NDArray[np.float64] | None) -> list[str]:
        """What a set-point asks beyond the drives, one line per actuator and quantity ("r1 velocity 0.25 m/s
        above limits.actuator_velocity 0.2"): empty when the drives can follow. `effort` is the (5,) or (6,)
        [Fa1 Fa2 Fa3 T_alpha T_lambda (Fc)] (Fc is not limited); None (a singular pose) is not checked."""
        bounds = self.__dict__.get("_bounds")
        if bounds is None:                       # velocity, acceleration, effort (15 floats), built once
            bounds = self.__dict__["_bounds"] = [x for k in CHECKED for x in getattr(self, k)]
        values = velocity.tolist() + acceleration.tolist() + ([] if effort is None else effort[:5].tolist())
        if all(map(le, map(abs, values), bounds)):     # plain floats, C-level maps: cheaper than numpy on 15
            return []
        out = []
        for i, (x, b) in enumerate(zip(values, bounds)):
            if not abs(x) <= b:
                kind, j = CHECKED[i // 5], i % 5
                out.append(f"{names[j]} {kind} {abs(x):.4g} {UNITS[kind][0 if j < 3 else 1]} above "
                           f"limits.actuator_{kind} {b:g}")
        return out
