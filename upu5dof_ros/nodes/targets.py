"""Target validation for the inverse node: a pose (position + quaternion) with its twist, accel and wrench ->
a checked InverseSolution, or InputRejected with the reason. Pure Python + core; no rclpy."""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from ..config import Settings
from ..core.errors import Upu5dofError
from ..core.solve import InverseSolution, PoseSolver
from .messages import InputRejected


def solver_for(settings: Settings) -> PoseSolver:
    """The core's stream solver for these settings (geometry, constraint policy and tolerance, limits)."""
    return PoseSolver(settings.geometry, settings.constraint_policy, settings.constraint_tolerance, settings.limits)


def solve_target(settings: Settings, position: Sequence[float], quat: Sequence[float],
                 twist: Optional[Sequence[float]] = None, accel: Optional[Sequence[float]] = None,
                 wrench: Optional[Sequence[float]] = None, solver: Optional[PoseSolver] = None) -> InverseSolution:
    """The actuator command for one target, or InputRejected (off-constraint under 'reject', unreachable,
    outside limits, near-singular, or anything the core refuses). One kernel call (core.solve.PoseSolver; pass
    the node's `solver_for(settings)` to reuse it)."""
    limits = settings.limits
    try:
        sol = (solver or solver_for(settings)).solve(position, quat, twist, accel, wrench)
    except Upu5dofError as exc:
        raise InputRejected(str(exc)) from None
    if not sol.inside_limits:
        raise InputRejected("unreachable: " + "; ".join(limits.violations(sol.q.tolist(), sol.actuators[:3].tolist())))
    if not sol.condition <= limits.max_condition:
        q = sol.q
        raise InputRejected(f"near-singular pose: condition number {sol.condition:.4g} > limits.max_condition "
                            f"{limits.max_condition:g}" + (" (on the singular slice alpha = lambda = 0)"
                                                           if abs(q[0]) < 1e-9 and abs(q[2]) < 1e-9 else ""))
    if sol.efforts is None:
        raise InputRejected("J is singular at this pose")
    return sol
