"""Target validation for the inverse node: a pose (position + quaternion) with its twist, accel and wrench ->
a checked InverseSolution, or InputRejected with the reason. Pure Python + core; no rclpy."""
from __future__ import annotations

import math
from typing import Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from ...config import Settings, plain_field
from ...core.errors import Upu5dofError
from ...core.calibration.solver import CalibratedPoseSolver
from ...core.solve import PoseSolver
from ...core.solution import InverseSolution, PoseBatch
from ...core.errors import InputRejected


#: (parameter name, unit) of the magnitude bound of each motion input: |linear| + e |angular| for twist and
#: acceleration, |F| + |T| / e for the wrench (e = platform radius). Its Settings field is plain_field(name).
MAGNITUDE_BOUNDS = {"twist": ("limits.max_speed", "m/s"), "accel": ("limits.max_acceleration", "m/s^2"),
                    "wrench": ("limits.max_wrench", "N")}


def magnitude_bound(settings: Settings, kind: str) -> float:
    """The bound of MAGNITUDE_BOUNDS[kind] in these settings."""
    return getattr(settings, plain_field(MAGNITUDE_BOUNDS[kind][0]))


def magnitude(kind: str, linear, angular, e: float):
    """The size bounded by MAGNITUDE_BOUNDS[kind] from the norms of the linear and angular parts (floats or
    arrays): |linear| + e |angular| for a twist or acceleration, |F| + |T| / e for a wrench."""
    return linear + angular / e if kind == "wrench" else linear + e * angular


def check_magnitude(settings: Settings, kind: str, value: Sequence[float], what: str) -> None:
    """InputRejected when a (finite) twist, accel or wrench exceeds its bound in MAGNITUDE_BOUNDS: far beyond any
    real motion of the machine, and large enough to overflow the velocity bias or the efforts."""
    name, unit = MAGNITUDE_BOUNDS[kind]
    size = magnitude(kind, math.hypot(*value[0:3]), math.hypot(*value[3:6]), settings.geometry.e)
    bound = magnitude_bound(settings, kind)
    if not size <= bound:
        formula = "|F| + |T| / e" if kind == "wrench" else "|linear| + e |angular|"
        raise InputRejected(f"{what}: {formula} = {size:.4g} {unit} exceeds {name} = {bound:g} {unit}")


class PointRejected(InputRejected):
    """InputRejected for one point of a batch: str() is "point k: reason"; `index` (k) and `reason` as values, so
    that a caller can name the point its own way (a path's "path pose k") without reading the text back."""

    def __init__(self, index: int, reason: str) -> None:
        self.index, self.reason = index, reason
        super().__init__(f"point {index}: {reason}")


def solver_for(settings: Settings) -> PoseSolver:
    """The core's stream solver for these settings (geometry, constraint policy and tolerance, limits, and the mass
    model: dynamic efforts unless every mass is zero); with calibration.* set, the calibrated machine's
    (core.calibration.solver: targets are poses of its measured frame)."""
    mass = None if settings.mass.is_static else settings.mass
    if settings.calibration is not None:
        return CalibratedPoseSolver(settings.calibration, settings.constraint_policy, settings.constraint_tolerance,
                                    settings.limits, mass)
    return PoseSolver(settings.geometry, settings.constraint_policy, settings.constraint_tolerance, settings.limits,
                      mass)


def solve_target(settings: Settings, position: Sequence[float], quat: Sequence[float],
                 twist: Optional[Sequence[float]] = None, accel: Optional[Sequence[float]] = None,
                 wrench: Optional[Sequence[float]] = None, solver: Optional[PoseSolver] = None) -> InverseSolution:
    """The actuator command for one target, or InputRejected (off-constraint under 'reject', unreachable,
    outside limits, near-singular, or anything the core refuses). One kernel call (core.solve.PoseSolver; pass
    the node's `solver_for(settings)` to reuse it)."""
    try:
        sol = (solver or solver_for(settings)).solve(position, quat, twist, accel, wrench)
    except Upu5dofError as exc:
        raise InputRejected(str(exc)) from None
    return check_solution(settings, sol)


def solve_targets(settings: Settings, solver: PoseSolver, positions: NDArray[np.float64],
                  quats: NDArray[np.float64], twists: Optional[NDArray[np.float64]] = None,
                  accels: Optional[NDArray[np.float64]] = None, wrench: Optional[Sequence[float]] = None,
                  first: int = 0) -> PoseBatch:
    """solve_target for n targets in one batch kernel call (PoseSolver.solve_batch; NaN rows of twists/accels
    mean "not given"); the first refused one raises PointRejected "point k: reason", k counted from `first`."""
    try:
        batch = solver.solve_batch(positions, quats, twists, accels, wrench, first)
    except Upu5dofError as exc:                         # the core's "point k: reason": k and the reason as values
        found = _first_refused(solver, positions, quats, twists, accels, wrench, first)
        raise (InputRejected(str(exc)) if found is None else found) from None
    ok = batch.inside_limits & (batch.condition <= settings.limits.max_condition) & batch.regular
    if not ok.all():
        i = int(np.argmin(ok))
        try:
            check_solution(settings, batch.solution(i))
        except InputRejected as exc:
            raise PointRejected(i + first, str(exc)) from None
    return batch


def _first_refused(solver: PoseSolver, positions, quats, twists, accels, wrench, first: int
                   ) -> Optional[PointRejected]:
    """The first target that solver.solve refuses (the one solve_batch refused: the same exception, the same
    reason), by single solves in order (only after a refusal), as PointRejected; None if none is."""
    def row(rows, i):
        return None if rows is None or np.isnan(rows[i]).all() else rows[i]
    for i in range(len(positions)):
        try:
            solver.solve(positions[i], quats[i], row(twists, i), row(accels, i), wrench)
        except Upu5dofError as exc:
            return PointRejected(i + first, str(exc))
    return None


def check_solution(settings: Settings, sol: InverseSolution) -> InverseSolution:
    """sol, or InputRejected when it is outside the limits, near-singular or singular."""
    limits = settings.limits
    if not sol.inside_limits:
        raise InputRejected("unreachable: " + "; ".join(limits.violations(sol.q.tolist(), sol.actuators[:3].tolist())))
    near_singular = limits.condition_violation(sol.condition)
    if near_singular:
        q = sol.q
        raise InputRejected(f"near-singular pose: {near_singular[0]}" + (" (on the singular slice alpha = lambda = 0)"
                                                                         if abs(q[0]) < 1e-9 and abs(q[2]) < 1e-9
                                                                         else ""))
    if sol.efforts is None:
        raise InputRejected("J is singular at this pose")
    return sol
