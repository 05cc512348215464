"""The simulate kernel's typed face (core.kernels.simulate.simulate_steps), no ROS: the drive parameters packed
for it, the command rows it reads with named views, and its output as a StepOutput. sim/machine.py is its one
user; nothing above core/ needs a buffer offset (kernels.layout: SP_*, SC_*, SO_*, SIM_*).

    params = pack_parameters(kp, kd, max_effort, *stops(limits), h, limits.max_condition)
    rows = CommandRows.holding(n, positions)         # 2 n + 1 rows: t, t + h/2, ..., t + n h
    rows.efforts[:] = gravity                         # (2 n + 1, 5) views: positions, velocities, efforts
    out = run_steps(geom, mass, params, wrench, y, q, rows)      # y = [x, v] (10,) and q (5,) in place
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import InputShapeError, NonFiniteInputError
from .geometry import Geometry, Limits
from .kernels import layout
from .kernels import simulate as ks
from .mass import MassModel

#: The kernel's status codes (StepOutput.status).
SIM_OK, SIM_SINGULAR, SIM_NO_POSE = layout.SIM_OK, layout.SIM_SINGULAR, layout.SIM_NO_POSE
SIM_NONFINITE, SIM_ILL_CONDITIONED = layout.SIM_NONFINITE, layout.SIM_ILL_CONDITIONED

#: What each status means (StepOutput.text, the simulator node's diagnostics).
STATUS_TEXT = {SIM_OK: "ok", SIM_SINGULAR: "J singular: the simulation stopped",
               SIM_NO_POSE: "no pose for these actuator values (tracking lost): the simulation stopped",
               SIM_NONFINITE: "non-finite accelerations: the simulation stopped",
               SIM_ILL_CONDITIONED: "condition number above limits.max_condition: the simulation stopped before "
                                    "leaving the regular workspace"}


def _five(at: int) -> slice:
    return slice(at, at + 5)


def stops(limits: Limits) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The hard stops (low, high), each (5,) [r1 r2 r3 alpha lambda]: the stroke ends and the motor-angle limits
    (beta is passive: no stop of its own)."""
    low = np.array([limits.leg_min] * 3 + [limits.alpha[0], limits.lambda_[0]], dtype=np.float64)
    high = np.array([limits.leg_max] * 3 + [limits.alpha[1], limits.lambda_[1]], dtype=np.float64)
    return low, high


def pack_parameters(kp: ArrayLike, kd: ArrayLike, max_effort: ArrayLike, low: ArrayLike, high: ArrayLike,
                    h: float, max_condition: float) -> NDArray[np.float64]:
    """The kernel's parameter buffer (SP_SIZE,): per drive the gains kp, kd (0 for an effort drive), the effort
    saturation and the stops (low, high), each (5,); the step h (s) and the largest condition number."""
    S = np.zeros(layout.SP_SIZE)
    for at, values in ((layout.SP_KP, kp), (layout.SP_KD, kd), (layout.SP_MAX, max_effort), (layout.SP_LO, low),
                       (layout.SP_HI, high)):
        S[_five(at)] = values
    S[layout.SP_H], S[layout.SP_MAX_COND] = h, max_condition
    return S


class CommandRows:
    """What the drives are told at the 2 n + 1 half steps t, t + h/2, ..., t + n h of n steps: per row a position
    reference (5), a velocity reference (5) and a feed-forward effort (5). `positions`, `velocities` and `efforts`
    are (2 n + 1, 5) views: writing into them writes the rows."""

    __slots__ = ("array",)

    def __init__(self, array: NDArray[np.float64]) -> None:
        if array.ndim != 2 or array.shape[1] != layout.SC_SIZE or array.shape[0] % 2 != 1:
            raise InputShapeError(f"command rows must be (2 n + 1, {layout.SC_SIZE}), got {array.shape}")
        self.array = array

    @classmethod
    def zeros(cls, n: int) -> "CommandRows":
        """Rows for n steps, all zero (an effort drive: no effort)."""
        return cls(np.zeros((2 * n + 1, layout.SC_SIZE)))

    @classmethod
    def holding(cls, n: int, positions: ArrayLike) -> "CommandRows":
        """Rows for n steps that hold `positions` (5,) at rest, with no feed-forward."""
        rows = cls.zeros(n)
        rows.positions[:] = positions
        return rows

    @property
    def steps(self) -> int:
        return (self.array.shape[0] - 1) // 2

    @property
    def positions(self) -> NDArray[np.float64]:
        return self.array[:, _five(layout.SC_POS)]

    @property
    def velocities(self) -> NDArray[np.float64]:
        return self.array[:, _five(layout.SC_VEL)]

    @property
    def efforts(self) -> NDArray[np.float64]:
        return self.array[:, _five(layout.SC_EFF)]

    def window(self, first: int, n: int) -> "CommandRows":
        """The rows of steps first .. first + n (a view: 2 n + 1 rows from row 2 first)."""
        return CommandRows(self.array[2 * first:2 * (first + n) + 1])


@dataclass(frozen=True)
class StepOutput:
    """What one run_steps call did."""

    status: int                          # SIM_*; `text` says it in words
    steps: int                           # steps done (all of them unless the simulation stopped)
    effort: NDArray[np.float64]          # (5,) drive efforts applied at the last step (saturated)
    contact: NDArray[np.float64]         # (5,) -1 / +1 at the low / high stop during the call, else 0
    condition: float                     # condition number at the last step's start

    @property
    def ok(self) -> bool:
        return self.status == SIM_OK

    @property
    def text(self) -> str:
        return STATUS_TEXT[self.status]

    @classmethod
    def nothing(cls, status: int) -> "StepOutput":
        """No step done (the machine was stopped): no effort, no contact, no condition number."""
        return cls(status, 0, np.zeros(5), np.zeros(5), math.nan)


def run_steps(geom: Geometry, mass: MassModel, params: NDArray[np.float64], wrench: ArrayLike,
              y: NDArray[np.float64], q: NDArray[np.float64], commands: CommandRows) -> StepOutput:
    """commands.steps RK4 steps (kernels.simulate.simulate_steps) from the state y = [x (5), v (5)] and the pose
    q (5,), both updated in place (to the last good state when the simulation stops), under the parameters of
    pack_parameters and an external wrench (6,) at o. NonFiniteInputError for a command that is not finite."""
    n = commands.steps
    C = np.ascontiguousarray(commands.array, dtype=np.float64)
    if not np.isfinite(C).all():
        raise NonFiniteInputError(f"commands must be {2 * n + 1} finite rows of {layout.SC_SIZE}")
    out = np.zeros(layout.SO_SIZE)
    status = int(ks.simulate_steps(geom.packed, mass.packed, params, np.asarray(wrench, dtype=np.float64), y, q, C,
                                   n, out))
    return StepOutput(status, int(out[layout.SO_STEPS]), out[_five(layout.SO_EFFORT)].copy(),
                      out[_five(layout.SO_CONTACT)].copy(), float(out[layout.SO_COND]))


__all__ = ["SIM_ILL_CONDITIONED", "SIM_NONFINITE", "SIM_NO_POSE", "SIM_OK", "SIM_SINGULAR", "STATUS_TEXT",
           "CommandRows", "StepOutput", "pack_parameters", "run_steps", "stops"]
