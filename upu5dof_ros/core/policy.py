"""The constraint policy for 6-D inputs that are off the 5-DoF motion: 'reject' raises InadmissibleMotionError,
'project' recomputes the x component (Xo of a pose, v_x of a twist, a_x of an acceleration; Eq. 4c and its rates)
and says so in a note. The kernels do the arithmetic; this module turns their residuals into errors and notes."""
from __future__ import annotations

from .constants import POLICIES, POLICY_REJECT
from .errors import InadmissibleMotionError

#: The reason given when finite inputs overflow double precision somewhere in a chain.
NONFINITE_RESULT = ("the result is not finite: the inputs are too large for double precision (nothing is "
                    "published for them)")

#: How a pose off the constraint (its Xo residual) is named in reasons and notes.
POSE_WHAT = "pose position (Xo)"


def check_policy(policy: str) -> None:
    if policy not in POLICIES:
        raise ValueError(f"constraint policy must be one of {POLICIES}, got {policy!r}")


def apply_policy(residual: float, tolerance: float, policy: str, what: str, unit: str, notes: list[str]) -> bool:
    """True if a projection is needed; raise under 'reject' when |residual| > tolerance."""
    if abs(residual) <= tolerance:
        return False
    if policy == POLICY_REJECT:
        raise InadmissibleMotionError(f"{what} is off the 5-DoF constraint by {residual:.3g} {unit} "
                                      f"(tolerance {tolerance:g}); policy 'reject'")
    notes.append(f"{what} projected onto the 5-DoF constraint (residual was {residual:.3g} {unit})")
    return True
