"""A design's evaluation as several tasks: the numbers of evaluate.evaluate_design, computed in pieces.

evaluate_design is one call, so on a cluster one design is one indivisible task: a sweep whose last designs are
heavy ends with idle workers (the tail), and a cluster with more workers than designs cannot use them. Here the same
evaluation is a plan of tasks, run by runner.Evaluations (or in this process by run_plan):

  head    the parameters validated and the task checked (peak_effort). A design that fails, is infeasible or has
          no workspace objective ends here; otherwise the head gives the bounding box of the first level.
  slabs   each level of the volume study (analysis.design.volume_study: resolution[0] over the bounding box, every
          finer level over the previous level's extents, analysis.design.next_box) as n tasks, slab k taking the
          grid's x columns k, k + n, k + 2n, ... (interleaved, so that the costly columns through W's middle are
          shared by every slab): the membership with the grid pass's budget, then the deeper certify budget for its
          undecided cells (analysis.workspace.certify); on the coarsest level the best condition number of each
          inside cell (mean_condition), on the finest the usable flags and, at the usable cells' witnesses, the
          smallest clearance and tip stiffness (evaluate.usable_cells, min_clearance, min_stiffness).

Every per-cell figure is a function of its cell alone (the kernels loop over positions), and the client combines a
level as the one call does: the cell counts are sums of integers, the extents the union of the slabs' index ranges
(Grid.extents of the whole level's axes), the smallest clearance and stiffness minima of the slabs' minima, and the
mean condition np.mean over the slabs' values put back in the grid's C order (design.usable's cond[grid.inside]).
So the split evaluation gives the same numbers to the last bit (tested), for any number of slabs, one included. A
design's `seconds` is the sum of its tasks' times.

The sweep runs scheduled_plan: after its head a design waits (the plan yields Ready with its cost) until the heads
of its batch are back; runner.Evaluations then decides with schedule.tail_split how many slabs per level each design
gets: 1 is its whole workspace as one task (design_body, the same level loop in one worker), which is what most
designs get while designs outnumber the workers. Priorities (Dask's, higher first): every head first (heads are
short and tell which designs go on), then the one-task designs largest first (LPT), then the slabs, a finer level
before a coarser one (designs under way finish first) and within a level the larger grid first.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Dict, Generator, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from .evaluate import (EMPTY_WORKSPACE, EvaluationJob, _one_line, check_task, design_settings, evaluate_design,
                       failure_reason, min_clearance, min_stiffness, needs_usable, needs_workspace, usable_cells,
                       use_threads, workspace_verdict)

#: A level of n_x * n_y * n_z cells is split into about cells / CELLS_PER_SLAB slabs, at least MIN_SLABS and at most
#: one per x column (the prototype: 4 + 4 slabs at (0.08, 0.04), 30 + 20 at (0.04, 0.02)).
CELLS_PER_SLAB = 16384
MIN_SLABS = 4
#: Priorities: STEP * step + the grid's cells (capped below STEP); heads at HEAD_STEP, a design's workspace as one
#: task at BODY_STEP with its cost, a level's slabs at level + 1, the one-call evaluation (split off) at step 0 with
#: the design's cost.
STEP = 10**10
HEAD_STEP = 1000
BODY_STEP = HEAD_STEP - 1


@dataclass(frozen=True)
class Call:
    """One task of a plan: fn(values, job, *args) -> dict, run in a worker."""

    fn: Callable[..., Dict[str, Any]]
    args: Tuple[Any, ...]
    name: str                   # its part of the task's key, unique within the design
    priority: int               # Dask's priority: higher runs first


@dataclass(frozen=True)
class Ready:
    """scheduled_plan's step after its head: the design goes on, at this cost (design_cost); the plan is sent the
    slab tasks per level it gets (1: its workspace as one task)."""

    cost: int


#: A plan yields the calls of a step and is sent their results in the same order (or yields a Ready and is sent
#: the slabs per level), and returns the design's result.
Plan = Generator[Union[List[Call], Ready], Union[List[Dict[str, Any]], int], Dict[str, Any]]


def priority(step: int, cells: int) -> int:
    return STEP * int(step) + min(max(int(cells), 0), STEP - 1)


def design_cost(values: Mapping[str, float], job: EvaluationJob) -> int:
    """The estimated cost of a design: the cells of its first workspace level (the bounding box at resolution[0],
    which grows with the base, the platform and the stroke); 0 without workspace objectives or for parameters that
    do not validate (such a design ends at once)."""
    if not needs_workspace(job.objectives):
        return 0
    from ..analysis.workspace import bounding_box
    try:
        settings = design_settings(values, job)
    except Exception:                           # noqa: BLE001  (it fails in its worker, with the reason)
        return 0
    return first_level_cells(bounding_box(settings.geometry, settings.limits), job)


def first_level_cells(box, job: EvaluationJob) -> int:
    """The cells of the first workspace level over `box` (the head's bounding box): design_cost."""
    from ..analysis.workspace import grid_axes
    x, y, z = grid_axes(box, job.resolution[0])
    return len(x) * len(y) * len(z)


def heaviest_first(designs: Sequence[Tuple[str, Mapping[str, float]]], job: EvaluationJob):
    """The designs [(id, values)] sorted by design_cost, largest first (ties in their given order)."""
    costs = [design_cost(values, job) for _, values in designs]
    order = sorted(range(len(designs)), key=lambda i: -costs[i])
    return [designs[i] for i in order], [costs[i] for i in order]


def slab_count(nx: int, cells: int, cells_per_slab: int = CELLS_PER_SLAB) -> int:
    """The slabs of a level of `cells` cells and nx x columns (at least 1, at most nx)."""
    return max(1, min(nx, max(MIN_SLABS, math.ceil(cells / cells_per_slab))))


# ---- the tasks (run in the workers; they never raise: an error is {"error": reason})


def _timed(fn, values, job, *args) -> Dict[str, Any]:
    t0 = time.perf_counter()
    try:
        use_threads()
        out = fn(values, job, *args)
    except Exception as exc:                     # noqa: BLE001  (a failed design is a result)
        out = {"error": failure_reason(exc)}
    out["seconds"] = time.perf_counter() - t0
    return out


def _head(values: Mapping[str, float], job: EvaluationJob) -> Dict[str, Any]:
    """{"result": the design's result} when it ends here, else {"out": objectives so far, "box": the first box}."""
    out: Dict[str, Any] = {name: None for name in job.objectives}

    def result(status: str, reason: str = "") -> Dict[str, Any]:
        out.update(status=status, reason=_one_line(reason))
        return {"result": out}
    try:
        settings = design_settings(values, job)
        if not job.objectives:
            return result("ok")
        options = job.options(settings.bodies)
        why = check_task(settings, options, job, out)
        if why is not None:
            return result("infeasible", why)
        if not needs_workspace(job.objectives):
            return result("ok")
        from ..analysis.workspace import bounding_box
        return {"out": out, "box": bounding_box(settings.geometry, settings.limits)}
    except Exception as exc:                     # noqa: BLE001
        return result("failed", failure_reason(exc))


def _slab(values: Mapping[str, float], job: EvaluationJob, level: int, box, k: int, n: int) -> Dict[str, Any]:
    """Level `level` of the volume study (grid step resolution[level] over `box`), its x columns k, k + n, ...:
    {"inside": cells, "lo"/"hi": index range of the inside cells (x global) or None, on level 0 "conditions" (per
    column, the finite best conditions of its inside cells in C order), on the last level "usable", and
    "min_clearance" / "stiffness" over its usable cells (None: none)}."""
    from ..analysis.workspace import INSIDE, UNDECIDED, Grid, certify, grid_axes, membership
    from ..core.membership import best_conditions
    settings = design_settings(values, job)
    options = job.options(settings.bodies)
    geom, lim = settings.geometry, settings.limits
    x, y, z = grid_axes(box, job.resolution[level])
    cols = np.arange(k, len(x), n)
    P = np.stack(np.meshgrid(x[cols], y, z, indexing="ij"), -1)          # (columns, ny, nz, 3)
    points = P.reshape(-1, 3)
    status, witness = membership(geom, lim, points, options)
    open_ = status == UNDECIDED
    if np.any(open_):
        status[open_], witness[open_] = certify(geom, lim, points[open_], options)
    shape = P.shape[:3]
    inside = (status == INSIDE).reshape(shape)
    part: Dict[str, Any] = {"inside": int(inside.sum()), "lo": None, "hi": None}
    idx = np.argwhere(inside)
    if len(idx):
        idx[:, 0] = cols[idx[:, 0]]
        part["lo"], part["hi"] = idx.min(0).tolist(), idx.max(0).tolist()
    if level == 0 and "mean_condition" in job.objectives:
        best = best_conditions(geom, lim, P[inside], options)
        pieces = np.split(best, np.cumsum(inside.reshape(len(cols), -1).sum(1))[:-1])
        part["conditions"] = [b[np.isfinite(b)] for b in pieces]
    if level == len(job.resolution) - 1 and needs_usable(job.objectives):
        grid = Grid(x[cols], y, z, inside, witness.reshape(shape + (5,)))   # these columns only: no .h, .extents
        flags = usable_cells(geom, lim, grid, lim.max_condition, options)
        part["usable"] = int(flags.sum())
        if "min_clearance" in job.objectives:
            part["min_clearance"] = min_clearance(geom, settings.bodies, grid, flags)
        if "stiffness" in job.objectives:
            part["stiffness"] = min_stiffness(settings, grid, flags)
    return part


def _whole(values: Mapping[str, float], job: EvaluationJob) -> Dict[str, Any]:
    return {"result": evaluate_design(values, job)}


def design_head(values: Mapping[str, float], job: EvaluationJob) -> Dict[str, Any]:
    """The head task (_head, timed; an error is {"error": reason})."""
    return _timed(_head, values, job)


def level_slab(values: Mapping[str, float], job: EvaluationJob, level: int, box, k: int, n: int) -> Dict[str, Any]:
    """A slab task (_slab, timed; an error is {"error": reason})."""
    return _timed(_slab, values, job, level, box, k, n)


def whole_design(values: Mapping[str, float], job: EvaluationJob) -> Dict[str, Any]:
    """The one-call task (evaluate_design)."""
    return _timed(_whole, values, job)


def _one(nx: int, cells: int) -> int:
    return 1


def _body(values: Mapping[str, float], job: EvaluationJob, out, box, seconds) -> Dict[str, Any]:
    head = {"out": dict(out), "box": box, "seconds": seconds}
    return {"result": run_plan(_levels(values, job, head, _one), values, job)}


def design_body(values: Mapping[str, float], job: EvaluationJob, out, box, seconds) -> Dict[str, Any]:
    """The workspace after a head ({"out", "box", "seconds"} of design_head) as one task: every level as one slab,
    in this worker (the head's work is not done again); {"result": the design's result}."""
    return _timed(_body, values, job, out, box, seconds)


# ---- the plans (run in the client)


def _smallest(parts: List[Dict[str, Any]], name: str) -> Optional[float]:
    found = [p[name] for p in parts if p.get(name) is not None]
    return min(found) if found else None


def _extents(x, y, z, lo, hi) -> dict:
    """Grid.extents of a level whose inside cells span the index range [lo, hi] (its two corners set)."""
    from ..analysis.workspace import Grid
    mask = np.zeros((len(x), len(y), len(z)), dtype=np.bool_)
    mask[tuple(lo)] = mask[tuple(hi)] = True
    return Grid(x, y, z, mask, None).extents()


def whole_plan(values: Mapping[str, float], job: EvaluationJob, cost: int = 0) -> Plan:
    """The design as one task (evaluate_design)."""
    [r] = yield [Call(whole_design, (), "whole", priority(0, cost))]
    return _finish(r, r.get("result"))


def _finish(task: Dict[str, Any], result: Optional[Dict[str, Any]]) -> Dict[str, Any]:
    """A task's error (or its lost worker) as a failed result; else the result, with the task's seconds when it has
    none of its own."""
    if result is None:
        return {"status": "failed", "reason": task.get("error", "no result"), "seconds": task.get("seconds")}
    return result if "seconds" in result else {**result, "seconds": task.get("seconds")}


def split_plan(values: Mapping[str, float], job: EvaluationJob, cost: int = 0,
               cells_per_slab: int = CELLS_PER_SLAB) -> Plan:
    """The design as a head and slab_count(nx, cells, cells_per_slab) slabs per workspace level (module docstring);
    the result of evaluate_design."""
    [head] = yield [Call(design_head, (), "head", priority(HEAD_STEP, cost))]
    if "out" not in head:
        return _finish(head, head.get("result"))
    return (yield from _levels(values, job, head, lambda nx, cells: slab_count(nx, cells, cells_per_slab)))


def scheduled_plan(values: Mapping[str, float], job: EvaluationJob, cost: int = 0) -> Plan:
    """The design as a head, then (after a Ready, answered with n) its workspace as one task (n <= 1: design_body)
    or as n slabs per level (at most one per x column); the result of evaluate_design."""
    [head] = yield [Call(design_head, (), "head", priority(HEAD_STEP, cost))]
    if "out" not in head:
        return _finish(head, head.get("result"))
    cost = first_level_cells(head["box"], job)
    n = int((yield Ready(cost)))
    if n <= 1:
        [body] = yield [Call(design_body, (head["out"], head["box"], head["seconds"]), "body",
                             priority(BODY_STEP, cost))]
        return _finish(body, body.get("result"))
    return (yield from _levels(values, job, head, lambda nx, cells: max(1, min(nx, n))))


def _levels(values: Mapping[str, float], job: EvaluationJob, head: Dict[str, Any],
            slabs: Callable[[int, int], int]) -> Plan:
    """The workspace levels after a head that goes on, level by level as slabs(nx, cells) slab tasks (module
    docstring); the design's result, its seconds the head's plus the slabs'."""
    from ..analysis.design import next_box
    from ..analysis.workspace import Grid, grid_axes
    out, box, seconds = head["out"], head["box"], head["seconds"]

    def result(status: str, reason: str = "") -> Dict[str, Any]:
        out.update(status=status, reason=_one_line(reason), seconds=seconds)
        return out
    conditions: List[np.ndarray] = []
    last = len(job.resolution) - 1
    for level, h in enumerate(job.resolution):
        x, y, z = grid_axes(box, h)
        cells = len(x) * len(y) * len(z)
        n = slabs(len(x), cells)
        parts = yield [Call(level_slab, (level, box, k, n), f"L{level}.{k}", priority(level + 1, cells))
                       for k in range(n)]
        times = [p.get("seconds") for p in parts]
        seconds = None if None in times or seconds is None else seconds + sum(times)     # None: a worker was lost
        error = next((p["error"] for p in parts if "error" in p), None)
        if error is not None:
            return result("failed", error)
        if level == 0 and "mean_condition" in job.objectives:
            conditions = [parts[i % n]["conditions"][i // n] for i in range(len(x))]
        if sum(p["inside"] for p in parts) == 0:
            return result("infeasible", EMPTY_WORKSPACE)
        spans = [p for p in parts if p["lo"] is not None]
        extents = _extents(x, y, z, np.min([p["lo"] for p in spans], 0), np.max([p["hi"] for p in spans], 0))
        if level < last:
            box = next_box(extents, h)
    fine_h = Grid(x, y, z, None, None).h
    inside = sum(p["inside"] for p in parts)
    values_of = {"volume": float(inside) * fine_h**3}
    if needs_usable(job.objectives):
        values_of["usable_volume"] = float(sum(p["usable"] for p in parts)) * fine_h**3
        values_of["min_clearance"] = _smallest(parts, "min_clearance")
        values_of["stiffness"] = _smallest(parts, "stiffness")
    if conditions:
        best = np.concatenate(conditions)
        values_of["mean_condition"] = float(np.mean(best)) if len(best) else float("inf")
    for name in out:
        if name in values_of:
            out[name] = None if values_of[name] is None else float(values_of[name])
    why = workspace_verdict(out, job.objectives)
    return result("ok") if why is None else result("infeasible", why)


def run_plan(plan: Plan, values: Mapping[str, float], job: EvaluationJob, slabs: int = 1) -> Dict[str, Any]:
    """A plan's result with every task run here, one after the other (the tests; a re-verification); a Ready is
    answered with `slabs`."""
    try:
        step = next(plan)
        while True:
            step = plan.send(slabs if isinstance(step, Ready) else [c.fn(values, job, *c.args) for c in step])
    except StopIteration as stop:
        return stop.value


def evaluate_split(values: Mapping[str, float], job: EvaluationJob,
                   cells_per_slab: int = CELLS_PER_SLAB) -> Dict[str, Any]:
    """evaluate_design's result through split_plan, its tasks run in this process."""
    return run_plan(split_plan(values, job, cells_per_slab=cells_per_slab), values, job)


__all__ = ["Call", "Plan", "Ready", "split_plan", "scheduled_plan", "whole_plan", "run_plan", "evaluate_split",
           "design_cost", "first_level_cells", "heaviest_first", "slab_count", "priority", "design_body",
           "CELLS_PER_SLAB", "MIN_SLABS"]
