"""Geometry (L, l -> E, e, A_i, a_i^m; Eq. 3) and joint limits of the 2SPS+UPU manipulator, in SI units."""
from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Tuple

import numpy as np
from numpy.typing import NDArray

from .errors import GeometryError

SQRT3 = float(np.sqrt(3.0))


def _rebuild(cls, values: dict):
    return cls(**values)


class Rebuilt:
    """Pickles as its constructor's arguments, so that an unpickled copy is built again by __post_init__: its packed
    arrays are read-only as in the original (numba compiles one specialisation per array type, and a writable copy
    in a planner's worker process compiled every kernel again mid-run: a regression of CI)."""

    def __reduce__(self):
        return _rebuild, (type(self), {f.name: getattr(self, f.name) for f in fields(self) if f.init})


def _triangle(radius: float) -> NDArray[np.float64]:
    """Vertices 1, 2, 3 (rows) of an equilateral triangle of circumradius `radius` (Eq. 3 layout)."""
    return radius * np.array([[SQRT3 / 2.0, -0.5, 0.0], [0.0, 1.0, 0.0], [-SQRT3 / 2.0, -0.5, 0.0]])


@dataclass(frozen=True)
class Geometry(Rebuilt):
    """Base side L and platform side l in metres; E = L/sqrt3, e = l/sqrt3 are the circumradii."""

    base_side: float = 1.0
    platform_side: float = 0.6
    base_joints: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    platform_joints: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    #: [E, e, L, l, A_1..A_3 (rows), a_1^m..a_3^m (rows)]: the form the kernels take (core.kernels.equations).
    packed: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("base_side", "platform_side"):
            v = getattr(self, name)
            if not np.isfinite(v) or v <= 0.0:
                raise GeometryError(f"geometry.{name} must be a positive finite length in metres, got {v!r}")
        object.__setattr__(self, "base_joints", _triangle(self.E))
        object.__setattr__(self, "platform_joints", _triangle(self.e))
        packed = np.concatenate([[self.E, self.e, self.base_side, self.platform_side],
                                 self.base_joints.ravel(), self.platform_joints.ravel()])
        packed.flags.writeable = False
        object.__setattr__(self, "packed", packed)

    @property
    def E(self) -> float:
        """Distance O-A_i (m)."""
        return self.base_side / SQRT3

    @property
    def e(self) -> float:
        """Distance o-a_i (m)."""
        return self.platform_side / SQRT3


@dataclass(frozen=True)
class Limits(Rebuilt):
    """Actuator stroke, pose-angle ranges [min, max] (rad) and the largest acceptable condition number."""

    leg_min: float = 1.0
    leg_max: float = 1.3
    alpha: Tuple[float, float] = (-0.6, 0.6)
    beta: Tuple[float, float] = (-0.6, 0.6)
    lambda_: Tuple[float, float] = (-0.6, 0.6)
    max_condition: float = 1000.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.leg_min) and np.isfinite(self.leg_max) and 0.0 < self.leg_min < self.leg_max):
            raise GeometryError(f"limits need 0 < leg_min < leg_max, got [{self.leg_min}, {self.leg_max}]")
        for name in ("alpha", "beta", "lambda_"):
            lo, hi = getattr(self, name)
            if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi and abs(lo) < np.pi / 2 and abs(hi) < np.pi / 2):
                raise GeometryError(
                    f"limits.{name.rstrip('_')} must be [min, max] with -pi/2 < min < max < pi/2, got [{lo}, {hi}]")
        if not (np.isfinite(self.max_condition) and self.max_condition > 1.0):
            raise GeometryError(f"limits.max_condition must be a finite number > 1, got {self.max_condition}")
        packed = np.array([self.leg_min, self.leg_max, *self.alpha, *self.beta, *self.lambda_], dtype=float)
        packed.flags.writeable = False
        object.__setattr__(self, "packed", packed)

    #: [leg_min, leg_max, alpha min, max, beta min, max, lambda min, max]: the kernels' form (chains.inside_limits).
    packed: NDArray[np.float64] = field(init=False, repr=False, compare=False, default=None)

    def violations(self, q: NDArray[np.float64], legs: NDArray[np.float64]) -> list[str]:
        """Human-readable reasons why one pose q (5,) with leg lengths (3,) is outside these limits ([] if inside)."""
        out = []
        for k, r in enumerate(legs):
            if not self.leg_min <= r <= self.leg_max:
                out.append(f"leg r{k + 1} = {r:.6f} m outside [{self.leg_min}, {self.leg_max}] m")
        for name, idx in (("alpha", 0), ("beta", 1), ("lambda", 2)):
            lo, hi = getattr(self, name if name != "lambda" else "lambda_")
            if not lo <= q[idx] <= hi:
                out.append(f"{name} = {q[idx]:.6f} rad outside [{lo}, {hi}] rad")
        return out

    def condition_violation(self, condition: float) -> list[str]:
        """[the reason] when a condition number is above max_condition (or not a number), else []."""
        if condition <= self.max_condition:
            return []
        return [f"condition number {condition:.4g} above limits.max_condition {self.max_condition:g}"]

    def verdict(self, q: NDArray[np.float64], legs: NDArray[np.float64], condition: float) -> list[str]:
        """Every reason why a pose q (5,) with legs (3,) and this condition number is not a usable one: outside the
        limits (violations) or too close to a singularity; [] when it is usable."""
        return [f"outside limits: {v}" for v in self.violations(q, legs)] + self.condition_violation(condition)

    def inside(self, q: NDArray[np.float64], legs: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Batch membership test: q (..., 5), legs (..., 3) -> bool (...)."""
        ok = np.all((legs >= self.leg_min) & (legs <= self.leg_max), axis=-1)
        for (lo, hi), idx in ((self.alpha, 0), (self.beta, 1), (self.lambda_, 2)):
            ok &= (q[..., idx] >= lo) & (q[..., idx] <= hi)
        return ok
