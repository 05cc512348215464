"""The clearance (core.clearance) over the usable workspace: every usable cell's witness pose through the body model,
the smallest clearance and its pair, and the projections the report draws (plots.clearance_map).

A cell's pose is its witness (the membership test's first feasible orientation, analysis.workspace.Grid.witness),
the pose the report already has: the clearance of the usable workspace as seen at those poses (another
orientation of a position can be closer or farther).
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Dict, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ..core.clearance import Bodies, Clearance, clearance_batch
from ..core.geometry import Geometry
from .workspace import Grid


def pair_class(pair: Tuple[str, str]) -> str:
    """The kind of a pair of bodies, the legs' numbers dropped: ('r1_cylinder', 'spindle') -> 'cylinder-spindle'."""
    return "-".join(re.sub(r"^r\d_", "", name) for name in pair)


@dataclass
class ClearanceMap:
    """The clearance at the witness of every cell of `mask` (NaN elsewhere) and its pair's index in pair_names."""

    grid: Grid
    mask: NDArray[np.bool_]                 # (nx, ny, nz) the cells looked at
    distance: NDArray[np.float64]           # (nx, ny, nz) m, NaN outside mask
    pair: NDArray[np.int64]                 # (nx, ny, nz) index in pair_names, -1 outside mask
    pair_names: Tuple[Tuple[str, str], ...]
    worst: Optional[Clearance]              # the smallest over the mask (None when it is empty)
    worst_q: Optional[NDArray[np.float64]]  # its witness pose
    worst_position: Optional[NDArray[np.float64]]

    @property
    def classes(self) -> Tuple[str, ...]:
        """The pair classes, sorted: the categories of the figure's pair panel."""
        return tuple(sorted({pair_class(p) for p in self.pair_names}))

    def class_index(self) -> NDArray[np.int64]:
        """(nx, ny, nz) index in `classes` of each cell's closest pair, -1 outside mask."""
        lookup = np.array([self.classes.index(pair_class(p)) for p in self.pair_names] + [-1])
        return lookup[self.pair]

    def class_shares(self) -> Dict[str, float]:
        """The share of the cells of mask whose closest pair is of each class (largest first)."""
        k = self.class_index()[self.mask]
        counts = {c: float(np.mean(k == i)) for i, c in enumerate(self.classes) if np.any(k == i)}
        return dict(sorted(counts.items(), key=lambda kv: -kv[1]))

    def projection(self, along: int) -> Tuple[NDArray[np.float64], NDArray[np.int64]]:
        """(smallest clearance over axis `along` (NaN where no cell), the class index of that minimum (-1))."""
        d = np.where(self.mask, self.distance, np.inf)
        at = np.expand_dims(np.argmin(d, axis=along), along)
        best = np.take_along_axis(d, at, along).squeeze(along)
        cls = np.take_along_axis(self.class_index(), at, along).squeeze(along)
        return np.where(np.isfinite(best), best, np.nan), np.where(np.isfinite(best), cls, -1)

    def summary(self) -> dict:
        """The report's JSON: the smallest clearance (m), its pair, points, witness and position; the class shares."""
        if self.worst is None:
            return {"cells": 0, "grid_h_m": self.grid.h, "min_m": None, "pair": None}
        return {"cells": int(self.mask.sum()), "grid_h_m": self.grid.h, "min_m": self.worst.distance,
                "pair": list(self.worst.pair), "points": self.worst.points.tolist(), "q": self.worst_q.tolist(),
                "position": self.worst_position.tolist(), "pair_classes": self.class_shares()}


def clearance_map(geom: Geometry, bodies: Bodies, grid: Grid, mask: NDArray[np.bool_]) -> ClearanceMap:
    """The clearance of the witness poses of the cells of `mask` (one clearance_batch call)."""
    idx = np.flatnonzero(mask.ravel())
    batch = clearance_batch(geom, bodies, grid.witness.reshape(-1, 5)[idx])
    distance = np.full(mask.size, np.nan)
    pair = np.full(mask.size, -1, dtype=np.int64)
    distance[idx], pair[idx] = batch.distance, batch.pair
    worst = q = p = None
    if len(idx):
        k = int(np.argmin(batch.distance))
        worst, q, p = batch.at(k), grid.witness.reshape(-1, 5)[idx[k]], grid.points().reshape(-1, 3)[idx[k]]
    return ClearanceMap(grid=grid, mask=mask, distance=distance.reshape(mask.shape), pair=pair.reshape(mask.shape),
                        pair_names=batch.pair_names, worst=worst, worst_q=q, worst_position=p)
