"""The tool tip's stiffness (core.stiffness) over the usable workspace: every usable cell's witness pose through
stiffness_batch, the smallest translational stiffness (min_translational_stiffness: the smallest eigenvalue of
K_tool's translational block, no load), its median and where the smallest is, and the projections the report draws
(plots.stiffness_map). `upu5dof design`'s `stiffness` objective is this map's smallest value.

A cell's pose is its witness (the membership test's first feasible orientation, analysis.workspace.Grid.witness),
the pose the report already has, as for the clearance map: the stiffness of the usable workspace as seen at those
poses (another orientation of a position can be stiffer or softer). A singular witness has no stiffness: it is
counted (`singular`) and left out of the figures.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import NDArray

from ..core.geometry import Geometry
from ..core.stiffness import N_PER_UM, StiffnessModel, stiffness_batch
from ..core.tool import Tool
from .workspace import Grid


@dataclass
class StiffnessMap:
    """min_translational_stiffness (N/m) at the witness of every cell of `mask` (NaN elsewhere and where the
    witness is singular) and the weakest of them."""

    grid: Grid
    mask: NDArray[np.bool_]                  # (nx, ny, nz) the cells looked at
    stiffness: NDArray[np.float64]           # (nx, ny, nz) N/m, NaN outside mask or at a singular witness
    singular: int                            # cells of mask whose witness is singular (no figure)
    worst: Optional[float]                   # N/m, the smallest over the mask (None when no figure)
    worst_q: Optional[NDArray[np.float64]]   # its witness pose
    worst_position: Optional[NDArray[np.float64]]
    worst_direction: Optional[NDArray[np.float64]]  # its weakest direction (base frame, unit)

    @property
    def values(self) -> NDArray[np.float64]:
        """The figures (N/m) of the cells of mask with a regular witness, in the grid's order."""
        v = self.stiffness[self.mask]
        return v[np.isfinite(v)]

    @property
    def median(self) -> Optional[float]:
        v = self.values
        return float(np.median(v)) if len(v) else None

    def projection(self, along: int) -> NDArray[np.float64]:
        """The smallest stiffness (N/m) over axis `along` (NaN where no cell has a figure)."""
        k = np.where(np.isfinite(self.stiffness), self.stiffness, np.inf).min(axis=along)
        return np.where(np.isfinite(k), k, np.nan)

    def summary(self) -> dict:
        """The report's JSON: the smallest and the median (N/um), the smallest's witness, position and direction."""
        head = {"cells": int(self.mask.sum()), "singular": self.singular, "grid_h_m": self.grid.h}
        if self.worst is None:
            return {**head, "min_N_per_um": None, "median_N_per_um": None}
        return {**head, "min_N_per_um": self.worst / N_PER_UM, "median_N_per_um": self.median / N_PER_UM,
                "q": self.worst_q.tolist(), "position": self.worst_position.tolist(),
                "weakest_direction": self.worst_direction.tolist()}


def stiffness_map(geom: Geometry, model: StiffnessModel, tool: Tool, grid: Grid,
                  mask: NDArray[np.bool_]) -> StiffnessMap:
    """The tip's stiffness (no load) at the witness poses of the cells of `mask` (one stiffness_batch call)."""
    idx = np.flatnonzero(mask.ravel())
    k = np.full(mask.size, np.nan)
    worst = q = p = u = None
    singular = 0
    if len(idx):
        batch = stiffness_batch(geom, model, tool, grid.witness.reshape(-1, 5)[idx])
        k[idx] = batch.min_translational_stiffness
        singular = int(np.sum(~batch.regular))
        if np.any(batch.regular):
            j = int(np.nanargmin(batch.min_translational_stiffness))
            worst, u = float(batch.min_translational_stiffness[j]), batch.weakest_direction[j]
            q, p = grid.witness.reshape(-1, 5)[idx[j]], grid.points().reshape(-1, 3)[idx[j]]
    return StiffnessMap(grid=grid, mask=mask, stiffness=k.reshape(mask.shape), singular=singular, worst=worst,
                        worst_q=q, worst_position=p, worst_direction=u)
