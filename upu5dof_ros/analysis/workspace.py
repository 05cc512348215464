"""Reachable workspace W of point o, decided per position (Section 6 of the paper, computed instead of drawn).

For a position p the constraint fixes alpha = atan(Xo / (E - Yo)) (Eq. 4c; E - Yo may be negative); p is in W
when some (beta, lambda) within the limits satisfies every constraint: leg strokes, and optionally the joint-cone
limit, the platform-tilt limit and a minimum distance between the leg axes (a simple interference model). The
decision is the compiled branch and bound of `membership`: every "inside" comes with a witness pose, every
"outside" is proved with Lipschitz bounds, and what neither budget settles is reported as undecided and counted in
the volume's error bar. The grid is classified z-slice by z-slice, in parallel over the cores, so memory stays at
one slice of work plus the grid itself.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import NDArray

from ..core.geometry import Geometry, Limits
from . import membership as mb


def alpha_of_position(geom: Geometry, p: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """alpha fixed by a position through Eq. 4c, Xo = (E - Yo) tan(alpha), |alpha| < pi/2: arctan(Xo / (E - Yo)).
    E - Yo may be negative (o beyond the R1 axis, leg 2 leaning outward). Returns (alpha, defined)."""
    K = geom.E - p[..., 1]
    defined = np.abs(K) > 1e-12
    return np.arctan(p[..., 0] / np.where(defined, K, 1.0)), defined


@dataclass(frozen=True)
class WorkspaceOptions:
    """Extra limits beyond Limits, None = not applied: joint-cone limit (rad, angle of each leg from the base
    normal), largest platform tilt (rad, platform normal from Z), smallest distance between the leg axes (m).
    max_depth and max_evals bound the branch and bound per position (beyond them: undecided); n_beta and n_lambda
    are the samples of the usable-workspace search (design.usable)."""

    cone_limit: Optional[float] = None
    max_tilt: Optional[float] = None
    n_beta: int = 61
    n_lambda: int = 17
    min_leg_distance: Optional[float] = None
    max_depth: int = 40
    max_evals: int = 5000

    def packed(self) -> NDArray[np.float64]:
        """The kernels' form (membership.O_*)."""
        return np.array([2.0 if self.cone_limit is None else np.cos(self.cone_limit),
                         -2.0 if self.max_tilt is None else np.cos(self.max_tilt),
                         -1.0 if self.min_leg_distance is None else self.min_leg_distance,
                         float(self.max_depth), float(self.max_evals)])


#: The budget of `certify`: deeper and longer than a grid pass, for the positions that pass left undecided
#: (measured on the prototype at 1 cm: the 5000-box grid pass leaves 4468 of 4.2 million cells open, this budget
#: settles all but 896; a budget of 2 million settles all but ~250 at twice the cost).
CERTIFY = dict(max_depth=60, max_evals=200_000)


def membership(geom: Geometry, limits: Limits, points: NDArray[np.float64],
               options: WorkspaceOptions = WorkspaceOptions()) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """(status (N,): 1 inside, 0 outside (proved), -1 undecided; witness q (N, 5), valid where inside)."""
    pts = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    status, witness = np.empty(len(pts), np.int64), np.zeros((len(pts), 5))
    mb.members(geom.packed, limits.packed, options.packed(), pts, status, witness)
    return status, witness


def classify(geom: Geometry, limits: Limits, points: NDArray[np.float64],
             options: WorkspaceOptions = WorkspaceOptions()):
    """(inside (N,), witness q (N, 5)) for positions (N, 3); witnesses are valid where inside."""
    status, witness = membership(geom, limits, points, options)
    return status == mb.INSIDE, witness


def certify(geom: Geometry, limits: Limits, points: NDArray[np.float64],
            options: WorkspaceOptions = WorkspaceOptions()):
    """membership() with the deeper budget CERTIFY: (status, witness)."""
    from dataclasses import replace
    return membership(geom, limits, points, replace(options, **CERTIFY))


def segment_distance(p0, p1, q0, q1) -> NDArray[np.float64]:
    """Smallest distance between segments [p0, p1] and [q0, q1] (..., 3) (kernel membership.segment_distance)."""
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (p0, p1, q0, q1)))
    lead = arrays[0].shape[:-1]
    flat = [np.ascontiguousarray(a).reshape(-1, 3) for a in arrays]
    out = np.empty(len(flat[0]))
    mb.segment_distances(*flat, out)
    return out.reshape(lead)


@dataclass
class Grid:
    """A cell-centred grid and its membership; x is symmetric about 0 so the O-YZ mirror is an index flip."""

    x: NDArray[np.float64]
    y: NDArray[np.float64]
    z: NDArray[np.float64]
    inside: NDArray[np.bool_]       # (nx, ny, nz)
    witness: NDArray[np.float64]    # (nx, ny, nz, 5)
    undecided: Optional[NDArray[np.bool_]] = None   # (nx, ny, nz) neither proved inside nor outside

    @property
    def h(self) -> float:
        return float(self.x[1] - self.x[0])

    @property
    def volume(self) -> float:
        return float(self.inside.sum()) * self.h**3

    def points(self) -> NDArray[np.float64]:
        X, Y, Z = np.meshgrid(self.x, self.y, self.z, indexing="ij")
        return np.stack([X, Y, Z], -1)

    def extents(self) -> dict:
        idx = np.argwhere(self.inside)
        if len(idx) == 0:
            return {}
        lo, hi = idx.min(0), idx.max(0)
        h = self.h / 2
        return {"x": [float(self.x[lo[0]] - h), float(self.x[hi[0]] + h)],
                "y": [float(self.y[lo[1]] - h), float(self.y[hi[1]] + h)],
                "z": [float(self.z[lo[2]] - h), float(self.z[hi[2]] + h)]}

    def symmetry_mismatch(self) -> float:
        """|W xor mirror(W)| / |W| for the mirror x -> -x (the paper claims W is symmetric about O-YZ), over the
        cells decided on both sides (an undecided cell is neither in nor out)."""
        n = self.inside.sum()
        decided = np.ones(self.inside.shape, bool) if self.undecided is None else ~self.undecided
        both = decided & decided[::-1]
        return float((np.logical_xor(self.inside, self.inside[::-1]) & both).sum() / n) if n else 0.0


def dilate(mask: NDArray[np.bool_]) -> NDArray[np.bool_]:
    """mask grown by one cell along each axis (6-neighbourhood), without wrapping at the grid's edges."""
    out = mask.copy()
    for ax in range(mask.ndim):
        lo = [slice(None)] * mask.ndim
        hi = [slice(None)] * mask.ndim
        lo[ax], hi[ax] = slice(1, None), slice(None, -1)
        out[tuple(lo)] |= mask[tuple(hi)]
        out[tuple(hi)] |= mask[tuple(lo)]
    return out


def grid_axes(box, h):
    """Cell centres covering box = ((x0, x1), (y0, y1), (z0, z1)); x symmetric about 0."""
    xm = max(abs(box[0][0]), abs(box[0][1]))
    nx = int(np.ceil(xm / h))
    x = (np.arange(-nx, nx) + 0.5) * h
    y = np.arange(box[1][0] + h / 2, box[1][1], h)
    z = np.arange(box[2][0] + h / 2, box[2][1], h)
    return x, y, z


def compute_grid(geom: Geometry, limits: Limits, box, h, options: WorkspaceOptions = WorkspaceOptions(),
                 progress=None, settle: bool = True) -> Grid:
    """Membership of every cell centre, one z-slice at a time (each slice in parallel over the cores); with
    `settle`, the cells left undecided get the deeper `certify` budget."""
    x, y, z = grid_axes(box, h)
    X, Y = np.meshgrid(x, y, indexing="ij")
    status = np.empty(X.shape + (len(z),), np.int8)
    witness = np.zeros(X.shape + (len(z), 5))
    for k, zk in enumerate(z):
        st, w = membership(geom, limits, np.stack([X.ravel(), Y.ravel(), np.full(X.size, zk)], -1), options)
        status[:, :, k] = st.reshape(X.shape)
        witness[:, :, k] = w.reshape(X.shape + (5,))
        if progress:
            progress(k + 1, len(z))
    open_ = status == mb.UNDECIDED
    if settle and np.any(open_):
        P = np.stack(np.meshgrid(x, y, z, indexing="ij"), -1)[open_]
        st, w = certify(geom, limits, P, options)
        status[open_], witness[open_] = st, w
    return Grid(x, y, z, status == mb.INSIDE, witness, status == mb.UNDECIDED)


def bounding_box(geom: Geometry, limits: Limits):
    """A box surely containing W above the base: o is within r_max + e of every base joint."""
    r = limits.leg_max + geom.e
    return ((-geom.E - r, geom.E + r), (-geom.E / 2 - r, geom.E + r), (0.0, r))
