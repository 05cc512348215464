"""Design measures over W: usable workspace (condition number below a threshold), volume with an error estimate
and a convergence study, and maps of conditioning, det J sign and worst actuator force over slices."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from ..core.geometry import Geometry, Limits
from ..core.inverse import inverse_displacement
from ..core.jacobian import jacobian
from ..core.linalg import is_singular
from ..core.membership import INSIDE, UNDECIDED, alpha_of_position, best_conditions
from ..core.singularity import condition_number, jacobian_determinant
from ..core.statics import actuator_efforts
from . import workspace as ws


@dataclass
class VolumeStudy:
    grids: list                 # Grid per resolution, coarse to fine
    volumes: list               # m^3
    volume: float               # finest grid: cells proved inside (each with a witness pose)
    error: float                # |V(h) - V(2h)| + the volume of the cells left undecided
    beta_refinement_cells: int  # finest grid: cells that the deeper certify budget settled (inside or outside)
    undecided_cells: int        # finest grid: cells neither proved inside nor outside
    extents: dict
    symmetry_mismatch: float


def next_box(extents: dict, h: float):
    """The box of the next (finer) level of a volume study: a level's extents (Grid.extents) padded by 2 h, its
    step, and cut at the base plane Z = 0 (sweep.split uses it too)."""
    pad = 2 * h
    e = extents
    return ((e["x"][0] - pad, e["x"][1] + pad), (e["y"][0] - pad, e["y"][1] + pad),
            (max(0.0, e["z"][0] - pad), e["z"][1] + pad))


def volume_study(geom: Geometry, limits: Limits, resolutions=(0.04, 0.02, 0.01),
                 options: ws.WorkspaceOptions = ws.WorkspaceOptions(), progress: Optional[Callable] = None,
                 workers: int = 2) -> VolumeStudy:
    """Volumes at successive resolutions (each on a box fitted to the previous level's extents). `workers` is
    kept for compatibility: the kernels use every core (numba threads)."""
    box = ws.bounding_box(geom, limits)
    grids, volumes = [], []
    settled = 0
    for level, h in enumerate(resolutions):
        g = ws.compute_grid(geom, limits, box, h, options, settle=False,
                            progress=(lambda k, n, level=level: progress(level, k, n)) if progress else None)
        open_ = g.undecided.copy()
        if np.any(open_):
            status, wit = ws.certify(geom, limits, g.points()[open_], options)
            g.inside[open_], g.undecided[open_] = status == INSIDE, status == UNDECIDED
            g.witness[open_] = wit
        settled = int(open_.sum() - g.undecided.sum())
        grids.append(g)
        volumes.append(g.volume)
        e = g.extents()
        if not e:
            break
        box = next_box(e, h)
    fine = grids[-1]
    undecided = int(fine.undecided.sum())
    err = abs(fine.volume - volumes[-2]) if len(volumes) > 1 else float("nan")
    return VolumeStudy(grids=grids, volumes=volumes, volume=fine.volume, error=err + undecided * fine.h**3,
                       beta_refinement_cells=settled, undecided_cells=undecided, extents=fine.extents(),
                       symmetry_mismatch=fine.symmetry_mismatch())


def usable(geom: Geometry, limits: Limits, grid: ws.Grid, threshold: float,
           options: ws.WorkspaceOptions = ws.WorkspaceOptions()):
    """(usable mask, best condition per cell): a cell is usable when some feasible (beta, lambda) found there has a
    condition number <= threshold (on each of options.n_beta betas, the middle feasible one of options.n_lambda
    lambda samples; core.membership.best_conditions)."""
    idx = np.flatnonzero(grid.inside.ravel())
    best = best_conditions(geom, limits, grid.points().reshape(-1, 3)[idx], options)
    cond = np.full(grid.inside.size, np.inf)
    cond[idx] = best
    cond = cond.reshape(grid.inside.shape)
    return grid.inside & (cond <= threshold), cond


def slice_maps(geom: Geometry, limits: Limits, q_fixed, axis: str, value: float, extent, h: float,
               wrench) -> dict:
    """Maps over a plane (axis 'z': X-Y at Z = value; axis 'y': X-Z at Y = value) at fixed (beta, lambda) =
    q_fixed: condition number, sign of det J and the worst |actuator force| for `wrench`; NaN outside limits."""
    a = np.arange(extent[0][0] + h / 2, extent[0][1], h)
    b = np.arange(extent[1][0] + h / 2, extent[1][1], h)
    A, B = np.meshgrid(a, b, indexing="ij")
    if axis == "z":
        X, Y, Z = A, B, np.full(A.shape, value)
    else:
        X, Y, Z = A, np.full(A.shape, value), B
    alpha, ok = alpha_of_position(geom, np.stack([X, Y, Z], -1))
    q = np.stack([alpha, np.full(A.shape, q_fixed[0]), np.full(A.shape, q_fixed[1]), Y, Z], -1)
    ik = inverse_displacement(geom, q)
    ok &= limits.inside(q, ik.legs)
    J = jacobian(ik)
    cond = np.where(ok, condition_number(geom, J), np.nan)
    det_sign = np.where(ok, np.sign(jacobian_determinant(J)), np.nan)
    force = np.full(A.shape, np.nan)
    reg = ok & ~is_singular(J)
    if np.any(reg):
        f = actuator_efforts(J[reg], wrench)
        force[reg] = np.max(np.abs(f[:, 0:3]), axis=-1)
    return {"a": a, "b": b, "condition": cond, "det_sign": det_sign, "worst_force": force}
