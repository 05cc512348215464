"""Stroke, angle limits, conditioning and clearance along the whole path, on a dense grid of s: the path is refused
at the first s where it leaves them (PathRefusedError with that s and the reason)."""
from __future__ import annotations

from typing import Optional

import numpy as np
from numpy.typing import NDArray

from ..clearance import ClearanceCheck
from ..errors import PathRefusedError
from ..geometry import Geometry, Limits
from ..inverse import inverse_displacement
from ..singularity import condition_number, on_symmetric_slice
from ..solve import solve_inverse_batch
from .path import SplinePath


def _first(bad: NDArray[np.bool_]) -> int:
    """Index of the first True, or len(bad) when there is none."""
    hits = np.flatnonzero(bad)
    return int(hits[0]) if len(hits) else len(bad)


def check_path(geom: Geometry, limits: Limits, path: SplinePath, s: NDArray[np.float64],
               clearance: Optional[ClearanceCheck] = None) -> None:
    """Refuse the path at the first s (ascending samples) where an angle or a leg is outside `limits`, where J is
    singular, where the unit-free condition number exceeds limits.max_condition, or, with `clearance`, where two
    bodies come closer than its min_clearance."""
    q = path.q(s)
    angles_ok = np.ones(len(s), dtype=bool)
    for (lo, hi), idx in ((limits.alpha, 0), (limits.beta, 1), (limits.lambda_, 2)):
        angles_ok &= (q[:, idx] >= lo) & (q[:, idx] <= hi)
    n = _first(~angles_ok)                     # q[:n] is inside the angle limits, hence inside the pose domain
    legs = inverse_displacement(geom, q[:n], check_legs=False).legs
    n = min(n, _first(~np.all((legs >= limits.leg_min) & (legs <= limits.leg_max), axis=1)))
    if n:
        J = solve_inverse_batch(geom, q[:n]).J   # every leg is within the stroke here: no degenerate leg
        cond = condition_number(geom, J)
        singular = on_symmetric_slice(q[:n]) | ~np.isfinite(cond)
        n = min(n, _first(singular | ~(cond <= limits.max_condition)))
    if n and clearance is not None:
        hit = clearance.first_below(q[:n])
        if hit is not None:
            k, c = hit
            raise PathRefusedError(f"{clearance.reason(c)} (q = {np.round(q[k], 6).tolist()})", float(s[k]))
    if n == len(s):
        return
    reasons = limits.violations(q[n], inverse_displacement(geom, q[n], check_legs=False).legs)
    if not reasons:
        c = float(condition_number(geom, solve_inverse_batch(geom, q[n:n + 1]).J)[0])
        if on_symmetric_slice(q[n]) or not np.isfinite(c):
            reasons = ["J is singular there (on the slice alpha = lambda = 0, or det J = 0)"]
        else:
            reasons = limits.condition_violation(c)
    raise PathRefusedError(f"{'; '.join(reasons)} (q = {np.round(q[n], 6).tolist()})", float(s[n]))
