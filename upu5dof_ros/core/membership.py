"""Certified workspace membership of positions: the typed face of kernels/membership.py and kernels/usable.py.

For a position p the constraint fixes alpha (Eq. 4c); p is in the workspace W when some (beta, lambda) within the
limits satisfies every constraint: leg strokes and, as WorkspaceOptions chooses, the joint-cone limit, the
platform-tilt limit and a smallest distance between the leg axes. The kernels decide it by a branch and bound with
Lipschitz bounds (every "inside" has a witness pose, every "outside" is proved, the rest is undecided); these
functions pack the options, shape the arrays, call the kernels (compiled with numba, interpreted with
UPU5DOF_JIT=0) and return plain numpy arrays. analysis/ and sweep/ call these, never the kernels.

WorkspaceOptions.min_clearance adds the body model (core.clearance) on top, here in Python after the kernel: a
position proved inside whose witness pose has a clearance below it is counted outside. That filter is not
certified like the kernel's constraints (another orientation of that position may be clear): it gives the
interference-free workspace as seen at the witnesses, a lower bound of the true one.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .batching import flat, unflat
from .clearance import Bodies, clearance_batch
from .errors import ConfigError
from .geometry import Geometry, Limits
from .kernels import membership as _mb
from .kernels import usable as _usable

#: Membership status of a position: inside (with a witness pose), outside (proved), undecided (budget spent).
INSIDE, OUTSIDE, UNDECIDED = _mb.MB_INSIDE, _mb.MB_OUTSIDE, _mb.MB_UNDECIDED
#: The constraint margins g (>= 0 where a constraint holds; 0 where its option is off), in the kernels' order.
CONSTRAINT_NAMES = ("leg 1 stroke", "leg 2 stroke", "leg 3 stroke", "leg 1 cone", "leg 2 cone", "leg 3 cone",
                    "platform tilt", "leg axes 1-2 distance", "leg axes 1-3 distance", "leg axes 2-3 distance")
N_CONSTRAINTS = _mb.MB_N_CONSTRAINTS
#: Columns of the margins: the legs' strokes, the legs' cones, the platform tilt, the leg-axis distances, and
#: every optional constraint (cones, tilt, distances).
STROKE_MARGINS, CONE_MARGINS, TILT_MARGIN, DISTANCE_MARGINS = slice(0, 3), slice(3, 6), slice(6, 7), slice(7, 10)
OPTION_MARGINS = slice(3, 10)
assert len(CONSTRAINT_NAMES) == N_CONSTRAINTS


@dataclass(frozen=True)
class WorkspaceOptions:
    """Extra limits beyond Limits, None = not applied: joint-cone limit (rad, angle of each leg from the base
    normal), largest platform tilt (rad, platform normal from Z), smallest distance between the leg axes (m).
    max_depth and max_evals bound the branch and bound per position (beyond them: undecided); n_beta and n_lambda
    are the samples of the usable-workspace search (best_conditions, usable_flags)."""

    cone_limit: Optional[float] = None
    max_tilt: Optional[float] = None
    n_beta: int = 61
    n_lambda: int = 17
    min_leg_distance: Optional[float] = None
    max_depth: int = 40
    max_evals: int = 5000
    min_clearance: Optional[float] = None
    bodies: Optional[Bodies] = None

    def __post_init__(self) -> None:
        if self.min_clearance is None:
            return
        x = self.min_clearance
        if isinstance(x, bool) or not isinstance(x, (int, float, np.floating)) or not np.isfinite(x):
            raise ConfigError(f"the clearance filter must be a finite distance (m), got {x!r}")
        if not isinstance(self.bodies, Bodies):
            raise ConfigError("the clearance filter needs the machine's bodies (settings.bodies)")
        object.__setattr__(self, "min_clearance", float(x))

    def packed(self) -> NDArray[np.float64]:
        """The kernels' form (kernels.membership.MB_*)."""
        return np.array([2.0 if self.cone_limit is None else np.cos(self.cone_limit),
                         -2.0 if self.max_tilt is None else np.cos(self.max_tilt),
                         -1.0 if self.min_leg_distance is None else self.min_leg_distance,
                         float(self.max_depth), float(self.max_evals)])


def _points(points: ArrayLike) -> NDArray[np.float64]:
    return np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)


def alpha_of_position(geom: Geometry, p: ArrayLike) -> Tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """(alpha, defined) fixed by positions p (..., 3) through Eq. 4c, Xo = (E - Yo) tan(alpha), |alpha| < pi/2:
    arctan(Xo / (E - Yo)); E - Yo may be negative (o beyond the R1 axis). Not defined where E - Yo = 0."""
    pts, lead = flat(np.asarray(p, dtype=np.float64))
    alpha, defined = np.empty(len(pts)), np.empty(len(pts), dtype=np.bool_)
    _mb.alphas_of_positions(float(geom.E), pts, alpha, defined)
    return unflat(alpha, lead), unflat(defined, lead)


def membership(geom: Geometry, limits: Limits, points: ArrayLike,
               options: WorkspaceOptions = WorkspaceOptions()) -> Tuple[NDArray[np.int64], NDArray[np.float64]]:
    """(status (N,): INSIDE, OUTSIDE (proved) or UNDECIDED; witness q (N, 5), valid where inside) of positions
    (N, 3) (any shape ending in 3 is flattened)."""
    pts = _points(points)
    status, witness = np.empty(len(pts), np.int64), np.zeros((len(pts), 5))
    _mb.members(geom.packed, limits.packed, options.packed(), pts, status, witness)
    if options.min_clearance is not None:
        inside = np.flatnonzero(status == INSIDE)
        status[inside[~clear_poses(geom, options, witness[inside])]] = OUTSIDE
    return status, witness


def clear_poses(geom: Geometry, options: WorkspaceOptions, q: ArrayLike) -> NDArray[np.bool_]:
    """Whether each pose q (N, 5) has a clearance (core.clearance.clearance_batch with options.bodies) >=
    options.min_clearance; all True without that option."""
    qs = np.ascontiguousarray(q, dtype=np.float64).reshape(-1, 5)
    if options.min_clearance is None or not len(qs):
        return np.ones(len(qs), dtype=np.bool_)
    return clearance_batch(geom, options.bodies, qs).distance >= options.min_clearance


def best_conditions(geom: Geometry, limits: Limits, points: ArrayLike,
                    options: WorkspaceOptions = WorkspaceOptions()) -> NDArray[np.float64]:
    """Per position (N, 3): the smallest condition number of J found over feasible configurations (on each of
    options.n_beta betas, the middle feasible one of options.n_lambda lambdas); inf where none is feasible."""
    pts = _points(points)
    out = np.empty(len(pts))
    _mb.best_conditions(geom.packed, limits.packed, options.packed(), pts, options.n_beta, options.n_lambda, out)
    return out


def usable_flags(geom: Geometry, limits: Limits, points: ArrayLike, threshold: float,
                 options: WorkspaceOptions = WorkspaceOptions()) -> NDArray[np.bool_]:
    """best_conditions(...) <= threshold per position (N, 3), the same samples, with an early exit."""
    pts = _points(points)
    flags = np.zeros(len(pts), dtype=np.bool_)
    if len(pts):
        _usable.usable_flags(geom.packed, limits.packed, options.packed(), pts, options.n_beta, options.n_lambda,
                             float(threshold), flags)
    return flags


def pose_margins(geom: Geometry, limits: Limits, q: ArrayLike,
                 options: WorkspaceOptions = WorkspaceOptions()) -> NDArray[np.float64]:
    """The constraint margins (N, N_CONSTRAINTS) at poses q (N, 5), columns as CONSTRAINT_NAMES."""
    qs = np.ascontiguousarray(q, dtype=np.float64).reshape(-1, 5)
    out = np.empty((len(qs), N_CONSTRAINTS))
    _usable.pose_margins(geom.packed, limits.packed, options.packed(), qs, out)
    return out


def segment_distance(p0: ArrayLike, p1: ArrayLike, q0: ArrayLike, q1: ArrayLike) -> NDArray[np.float64]:
    """Smallest distance between segments [p0, p1] and [q0, q1] (..., 3), broadcast (kernel segment_distance)."""
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (p0, p1, q0, q1)))
    lead = arrays[0].shape[:-1]
    flat_ = [np.ascontiguousarray(a).reshape(-1, 3) for a in arrays]
    out = np.empty(len(flat_[0]))
    _mb.segment_distances(*flat_, out)
    return out.reshape(lead)


__all__ = ["INSIDE", "OUTSIDE", "UNDECIDED", "CONSTRAINT_NAMES", "N_CONSTRAINTS", "STROKE_MARGINS", "CONE_MARGINS",
           "TILT_MARGIN", "DISTANCE_MARGINS", "OPTION_MARGINS", "WorkspaceOptions", "alpha_of_position",
           "membership", "clear_poses", "best_conditions", "usable_flags", "pose_margins", "segment_distance"]
