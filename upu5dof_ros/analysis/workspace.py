"""Reachable workspace W of point o, decided per position (Section 6 of the paper, computed instead of drawn).

For a position p the constraint fixes alpha = atan(Xo / (E - Yo)) (Eq. 4c; E - Yo may be negative); p is in W
when some (beta, lambda) within the limits satisfies every constraint: leg strokes, and optionally the joint-cone
limit, the platform-tilt limit and a minimum distance between the leg axes (the axes-only proxy of interference).
The decision is core.membership's compiled branch and bound: every "inside" comes with a witness pose, every
"outside" is proved with Lipschitz bounds, and what neither budget settles is reported as undecided and counted in
the volume's error bar. With WorkspaceOptions.min_clearance (`upu5dof workspace --clearance M`) a position also
needs its witness pose to have a clearance >= M in the body model (core.clearance): the interference-free volume,
filtered in core.membership.membership after the kernel (not certified: a lower bound). The grid is classified
z-slice by z-slice, in parallel over the cores, so memory stays at one slice of work plus the grid itself.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Optional

import numpy as np
from numpy.typing import NDArray

from ..core.geometry import Geometry, Limits
from ..core.membership import INSIDE, UNDECIDED, WorkspaceOptions, membership, segment_distance  # noqa: F401


#: The budget of `certify`: deeper and longer than a grid pass, for the positions that pass left undecided
#: (measured on the prototype at 1 cm: the 5000-box grid pass leaves 4468 of 4.2 million cells open, this budget
#: settles all but 896; a budget of 2 million settles all but ~250 at twice the cost).
CERTIFY = dict(max_depth=60, max_evals=200_000)


def classify(geom: Geometry, limits: Limits, points: NDArray[np.float64],
             options: WorkspaceOptions = WorkspaceOptions()):
    """(inside (N,), witness q (N, 5)) for positions (N, 3); witnesses are valid where inside."""
    status, witness = membership(geom, limits, points, options)
    return status == INSIDE, witness


def certify(geom: Geometry, limits: Limits, points: NDArray[np.float64],
            options: WorkspaceOptions = WorkspaceOptions()):
    """membership() with the deeper budget CERTIFY: (status, witness)."""
    return membership(geom, limits, points, replace(options, **CERTIFY))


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
    open_ = status == UNDECIDED
    if settle and np.any(open_):
        P = np.stack(np.meshgrid(x, y, z, indexing="ij"), -1)[open_]
        st, w = certify(geom, limits, P, options)
        status[open_], witness[open_] = st, w
    return Grid(x, y, z, status == INSIDE, witness, status == UNDECIDED)


def bounding_box(geom: Geometry, limits: Limits):
    """A box surely containing W above the base: o is within r_max + e of every base joint."""
    r = limits.leg_max + geom.e
    return ((-geom.E - r, geom.E + r), (-geom.E / 2 - r, geom.E + r), (0.0, r))
