"""One design's evaluation: a pure function of parameter values (and the job) -> objectives, status, reason, seconds.

It runs inside a Dask worker, so it takes values only (the job carries the task's poses as arrays) and never
raises: an error is a design with status `failed` and the error in `reason`.

* volume          what `upu5dof workspace --resolution ... [--angle-limit] [--min-leg-distance] [--clearance]`
                  reports: the same call (analysis.report.workspace_summary), the finest grid's cells proved
                  inside (m^3)
* usable_volume   the finest grid's cells where some feasible orientation has a condition number <=
                  limits.max_condition: analysis.design.usable's test (61 betas, on each the middle feasible of
                  17 lambdas), with the constraints, computed with an early exit (core.membership.usable_flags)
* mean_condition  the mean over the workspace of that best condition number (the same search) in the cells where
                  it found a feasible orientation, on the coarsest grid of the resolution (8x fewer cells than
                  the next; the report too computes its conditioning on a coarser grid than its volume)
* peak_effort     the largest |Fa_i| (N, Eq. 12b) over the task's poses under its load (the paper's by default)
* min_clearance   the smallest clearance (m, core.clearance with the design's bodies) over the usable_volume's
                  cells, each at its witness pose (the membership test's first feasible orientation); to maximise
* stiffness       the smallest translational stiffness at the tool tip (N/m, no load: core.stiffness's
                  min_translational_stiffness with the design's stiffness.* and tool.*) over the same cells at the
                  same witness poses (analysis.stiffness_map, the report's map); to maximise

The constraint `clearance` (m) filters the workspace as `upu5dof workspace --clearance` does (a cell counts when its
witness pose is that clear; core.membership) and holds the task's poses to it.
A design is `infeasible` when its workspace under the constraints is empty, or when a task pose is outside its
limits or constraints or has a condition number above limits.max_condition, or when min_clearance or stiffness is
asked for and no cell is usable. Without workspace objectives the workspace is not computed (a design that reaches
every task pose has a non-empty workspace); without any objective only the parameters are validated (what the
overhead benchmark measures).
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from typing import Any, Dict, Mapping, Optional, Tuple

import numpy as np

#: Environment variable of a worker process: the numba threads its tasks use (set by the LocalCluster to
#: cores / workers; unset: numba's own default, NUMBA_NUM_THREADS or every core).
THREADS_ENV = "UPU5DOF_NUMBA_THREADS"
WORKSPACE_OBJECTIVES = ("volume", "usable_volume", "mean_condition", "min_clearance", "stiffness")
#: The objectives over the usable cells (they need usable_cells' flags).
USABLE_OBJECTIVES = ("usable_volume", "min_clearance", "stiffness")


@dataclass(frozen=True)
class EvaluationJob:
    """What every design of a sweep shares: plain values and arrays (they cross to the workers)."""

    base: Mapping[str, Any]                     # the --config file's parameters (flat names)
    objectives: Tuple[str, ...]
    constraints: Mapping[str, float] = field(default_factory=dict)
    resolution: Tuple[float, ...] = (0.04, 0.02)
    task_poses: np.ndarray = field(default_factory=lambda: np.zeros((0, 5)))
    task_wrench: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def options(self, bodies=None):
        """The WorkspaceOptions of the constraints; `bodies` (the design's settings.bodies) for `clearance`."""
        from ..core.membership import WorkspaceOptions
        return WorkspaceOptions(cone_limit=self.constraints.get("angle_limit"),
                                min_leg_distance=self.constraints.get("min_leg_distance"),
                                min_clearance=self.constraints.get("clearance"), bodies=bodies)


def use_threads() -> None:
    """Set this thread's numba threads from THREADS_ENV (numba's thread count is per calling thread)."""
    n = os.environ.get(THREADS_ENV)
    if not n:
        return
    from ..core.backend import set_kernel_threads
    set_kernel_threads(int(n))


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def usable_volume(geom, limits, grid, threshold: float, options, flags=None) -> float:
    """Volume (m^3) of the cells of `grid` inside W where design.usable finds a condition number <= threshold
    (`flags`: usable_cells' answer, when already computed)."""
    flags = usable_cells(geom, limits, grid, threshold, options) if flags is None else flags
    return float(flags.sum()) * grid.h**3


def usable_cells(geom, limits, grid, threshold: float, options) -> np.ndarray:
    """Per cell of grid.inside (in its order): whether design.usable finds a condition number <= threshold."""
    from ..core.membership import usable_flags
    return usable_flags(geom, limits, grid.points()[grid.inside], threshold, options)


def min_clearance(geom, bodies, grid, flags) -> Optional[float]:
    """The smallest clearance (m) over the cells of grid.inside whose `flags` are set, at their witness poses; None
    when no cell is flagged."""
    from ..core.clearance import clearance_batch
    q = grid.witness[grid.inside][flags]
    return float(np.min(clearance_batch(geom, bodies, q).distance)) if len(q) else None


def min_stiffness(settings, grid, flags) -> Optional[float]:
    """The smallest translational stiffness at the tool tip (N/m, no load) over the cells of grid.inside whose
    `flags` are set, at their witness poses (analysis.stiffness_map: singular witnesses left out); None when no cell
    is flagged (or every flagged witness is singular)."""
    from ..analysis.stiffness_map import stiffness_map
    mask = grid.inside.copy()
    mask[grid.inside] = flags
    return stiffness_map(settings.geometry, settings.stiffness, settings.bodies.tool, grid, mask).worst


def mean_condition(geom, limits, grid, options) -> float:
    """Mean of design.usable's best condition number over the cells of `grid` where it found a feasible
    orientation (inf when it found none)."""
    from ..analysis.design import usable
    _, cond = usable(geom, limits, grid, np.inf, options)
    best = cond[grid.inside]
    best = best[np.isfinite(best)]
    return float(np.mean(best)) if len(best) else float("inf")


def _too_close(geom, options, q: np.ndarray, bad: np.ndarray) -> Dict[int, Any]:
    """{index: Clearance} of the poses of q not already `bad` whose clearance is below options.min_clearance."""
    if options.min_clearance is None or np.all(bad):
        return {}
    from ..core.clearance import clearance_batch
    idx = np.flatnonzero(~bad)
    batch = clearance_batch(geom, options.bodies, q[idx])
    return {int(idx[k]): batch.at(int(k)) for k in np.flatnonzero(~(batch.distance >= options.min_clearance))}


def task_effort(settings, options, poses: np.ndarray, wrench: np.ndarray) -> Tuple[Optional[float], str]:
    """(largest |Fa_i| over the poses, "") or (None, why a pose cannot be reached)."""
    from ..core.inverse import inverse_displacement
    from ..core.jacobian import jacobian
    from ..core.singularity import condition_number
    from ..core.statics import actuator_efforts
    from ..core.membership import CONE_MARGINS, DISTANCE_MARGINS, OPTION_MARGINS, pose_margins
    geom, lim = settings.geometry, settings.limits
    q = np.ascontiguousarray(poses, dtype=float)
    g = pose_margins(geom, lim, q, options)
    legs = inverse_displacement(geom, q, check_legs=False).legs
    bad = ~lim.inside(q, legs) | np.any(g[:, OPTION_MARGINS] < 0.0, axis=1)
    cond = np.full(len(q), np.inf)
    if np.any(~bad):
        J = jacobian(inverse_displacement(geom, q[~bad]))
        cond[~bad] = condition_number(geom, J)
    bad |= ~(cond <= lim.max_condition)
    close = _too_close(geom, options, q, bad)
    bad[list(close)] = True
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        why = lim.violations(q[i], legs[i])
        if np.any(g[i, CONE_MARGINS] < 0.0):
            why.append("a leg beyond angle_limit from the base normal")
        if np.any(g[i, DISTANCE_MARGINS] < 0.0):
            why.append("leg axes closer than min_leg_distance")
        if i in close:
            why.append(f"clearance: {close[i].describe()}, below the constraint clearance "
                       f"{options.min_clearance * 1e3:g} mm")
        if not why:
            why += lim.condition_violation(float(cond[i]))
        return None, (f"{int(bad.sum())} of {len(q)} task poses unreachable (first: pose {i}, "
                      f"q = {np.round(q[i], 4).tolist()}: {'; '.join(why)})")
    efforts = actuator_efforts(J, wrench)
    return float(np.max(np.abs(efforts[:, :3]))), ""


#: The reason of a design whose workspace (under the constraints) is empty: the same from every evaluation path.
EMPTY_WORKSPACE = "empty workspace under the constraints"


def needs_workspace(objectives) -> bool:
    return any(name in objectives for name in WORKSPACE_OBJECTIVES)


def needs_usable(objectives) -> bool:
    return any(name in objectives for name in USABLE_OBJECTIVES)


def failure_reason(exc: BaseException) -> str:
    """The `reason` of a failed design: the error's type and message, one line."""
    return _one_line(f"{type(exc).__name__}: {exc}")


def design_settings(values: Mapping[str, float], job: EvaluationJob):
    """The design's Settings: the job's base parameters with the design's values over them (validated: raises)."""
    from ..config import settings_from_values
    return settings_from_values({**job.base, **{k: float(v) for k, v in values.items()}})


def check_task(settings, options, job: EvaluationJob, out: Dict[str, Any]) -> Optional[str]:
    """With peak_effort among the objectives: out["peak_effort"] set, or why a task pose is unreachable (then the
    design is infeasible); None otherwise."""
    if "peak_effort" not in job.objectives:
        return None
    peak, why = task_effort(settings, options, job.task_poses, job.task_wrench)
    if peak is None:
        return why
    out["peak_effort"] = peak
    return None


def workspace_verdict(out: Mapping[str, Any], objectives) -> Optional[str]:
    """Why a design whose workspace objectives are `out` is infeasible (a mean condition without a feasible
    orientation, min_clearance or stiffness without a usable cell); None when it is not."""
    if out.get("mean_condition") == float("inf"):
        return "no workspace cell has a sampled feasible orientation (mean_condition undefined)"
    for name in ("min_clearance", "stiffness"):
        if name in objectives and out[name] is None:
            return ("no usable workspace cell (condition <= limits.max_condition)"
                    + (" with a regular witness pose" if name == "stiffness" else "") + f": {name} undefined")
    return None


def evaluate_design(values: Mapping[str, float], job: EvaluationJob) -> Dict[str, Any]:
    """{objective: value or None, ..., "status": ok | infeasible | failed, "reason": str, "seconds": float}: the
    whole design in one call (sweep.split computes the same numbers as several tasks)."""
    t0 = time.perf_counter()
    out: Dict[str, Any] = {name: None for name in job.objectives}

    def done(status: str, reason: str = "") -> Dict[str, Any]:
        out.update(status=status, reason=_one_line(reason), seconds=time.perf_counter() - t0)
        return out
    try:
        use_threads()
        settings = design_settings(values, job)
        if not job.objectives:
            return done("ok")
        options = job.options(settings.bodies)
        why = check_task(settings, options, job, out)
        if why is not None:
            return done("infeasible", why)
        if needs_workspace(job.objectives):
            from ..analysis.report import workspace_summary
            study, summary = workspace_summary(settings, options, list(job.resolution))
            if not summary["volume_m3"] > 0.0:
                return done("infeasible", EMPTY_WORKSPACE)
            geom, lim, fine = settings.geometry, settings.limits, study.grids[-1]
            flags = None
            if needs_usable(job.objectives):
                flags = usable_cells(geom, lim, fine, lim.max_condition, options)
            values_of = {"volume": lambda: summary["volume_m3"],
                         "usable_volume": lambda: usable_volume(geom, lim, fine, lim.max_condition, options, flags),
                         "mean_condition": lambda: mean_condition(geom, lim, study.grids[0], options),
                         "min_clearance": lambda: min_clearance(geom, settings.bodies, fine, flags),
                         "stiffness": lambda: min_stiffness(settings, fine, flags)}
            for name in WORKSPACE_OBJECTIVES:
                if name in job.objectives:
                    value = values_of[name]()
                    out[name] = None if value is None else float(value)
            why = workspace_verdict(out, job.objectives)
            if why is not None:
                return done("infeasible", why)
        return done("ok")
    except Exception as exc:                     # noqa: BLE001  (a failed design is a result, the sweep goes on)
        return done("failed", failure_reason(exc))
