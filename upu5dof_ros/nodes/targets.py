"""Target validation for the inverse node: a pose (position + quaternion) with its twist, accel and wrench ->
a checked InverseSolution, or InputRejected with the reason. Pure Python + core; no rclpy."""
from __future__ import annotations

from typing import Optional

import numpy as np
from numpy.typing import NDArray

from ..config import Settings
from ..core.errors import Upu5dofError
from ..core.pose import position_quaternion_to_q_one
from ..core.solve import InverseSolution, apply_policy, solve_inverse
from .messages import InputRejected


def solve_target(settings: Settings, position: NDArray[np.float64], quat: NDArray[np.float64],
                 twist: Optional[NDArray[np.float64]] = None, accel: Optional[NDArray[np.float64]] = None,
                 wrench: Optional[NDArray[np.float64]] = None) -> InverseSolution:
    """The actuator command for one target, or InputRejected (off-constraint under 'reject', unreachable,
    outside limits, near-singular, or anything the core refuses)."""
    notes: list[str] = []
    try:
        q, residual = position_quaternion_to_q_one(settings.geometry, position, quat)
        apply_policy(float(residual), settings.constraint_tolerance, settings.constraint_policy,
                     "pose position (Xo)", "m", notes)
        sol = solve_inverse(settings.geometry, q, twist, accel, wrench, policy=settings.constraint_policy,
                            twist_tolerance=settings.constraint_tolerance,
                            accel_tolerance=settings.constraint_tolerance)
    except Upu5dofError as exc:
        raise InputRejected(str(exc)) from None
    violations = settings.limits.violations(sol.ik.q, sol.ik.legs)
    if violations:
        raise InputRejected("unreachable: " + "; ".join(violations))
    if not sol.condition <= settings.limits.max_condition:
        raise InputRejected(f"near-singular pose: condition number {sol.condition:.4g} > limits.max_condition "
                            f"{settings.limits.max_condition:g}" + (" (on the singular slice alpha = lambda = 0)"
                                                                    if abs(q[0]) < 1e-9 and abs(q[2]) < 1e-9 else ""))
    if sol.efforts is None:
        raise InputRejected("J is singular at this pose")
    sol.notes[:0] = notes
    return sol
