"""`upu5dof design` with each design split into tasks (sweep.split): the split evaluation gives evaluate_design's
numbers to the last bit for every objective (stiffness and min_clearance included), on any partition into slabs; a
task that fails fails its design with the reason; a batch is submitted heaviest first (the cost is the first
level's real grid size, and on one worker the heavy designs finish first); and a whole sweep through Dask gives the
same designs.csv and prototype.csv split or not.

Coarse grids keep it fast: resolution (0.16, 0.08), (0.16, 0.08, 0.04) for one design; the task is three waypoints
of trajectories.DEMO_PATH.
"""
from dataclasses import replace

import numpy as np
import pytest

from upu5dof_ros.analysis.report import workspace_summary
from upu5dof_ros.config import settings_from_values
from upu5dof_ros.core.trajectories import DEMO_PATH, PAPER_WRENCH
from upu5dof_ros.sweep import split as sp
from upu5dof_ros.sweep.evaluate import EvaluationJob, evaluate_design
from upu5dof_ros.sweep.spec import OBJECTIVES, parse_spec

TASK = DEMO_PATH[:3]
CONSTRAINTS = {"min_leg_distance": 0.05, "angle_limit": 1.0472}
JOB = EvaluationJob(base={}, objectives=OBJECTIVES, constraints=CONSTRAINTS, resolution=(0.16, 0.08),
                    task_poses=TASK.copy(), task_wrench=PAPER_WRENCH.copy())
#: Designs of every outcome: ok (the prototype, other dimensions, softer springs, a long spindle that meets the
#: legs), a task pose out of reach, an empty workspace, parameters that do not validate.
DESIGNS = [{}, {"geometry.base_side": 1.1, "geometry.platform_side": 0.5}, {"limits.leg_max": 1.35},
           {"stiffness.constraint": 5e7, "geometry.platform_side": 0.7},
           {"bodies.spindle_length": 0.45, "bodies.spindle_radius": 0.08}, {"limits.leg_max": 1.0001},
           {"geometry.base_side": 1.6}, {"limits.leg_min": 1.4}]


def without_seconds(result):
    return {k: v for k, v in result.items() if k != "seconds"}


def test_split_evaluation_equals_the_one_call_evaluation_exactly():
    statuses = set()
    for values in DESIGNS:
        whole = evaluate_design(values, JOB)
        statuses.add(whole["status"])
        for cells in (sp.CELLS_PER_SLAB, 1, 10**9):            # the default, one slab per x column, MIN_SLABS
            split = sp.evaluate_split(values, JOB, cells_per_slab=cells)
            assert without_seconds(split) == without_seconds(whole), (values, cells)
            assert list(split) == list(whole)                   # the same columns, in the same order
            assert split["seconds"] is not None and split["seconds"] >= 0.0
        if whole["status"] == "ok":
            assert all(whole[name] is not None and np.isfinite(whole[name]) for name in OBJECTIVES)
    assert statuses == {"ok", "infeasible", "failed"}


def test_split_equals_one_call_with_each_objective_alone_the_clearance_constraint_and_three_levels():
    """Each objective alone (the others not computed), the clearance constraint (the body model in the membership
    filter and on the task), and three levels (the middle one neither the first nor the last)."""
    for name in OBJECTIVES:
        job = replace(JOB, objectives=(name,))
        for values in DESIGNS[:3]:
            assert without_seconds(sp.evaluate_split(values, job)) == without_seconds(evaluate_design(values, job))
    job = replace(JOB, constraints={**CONSTRAINTS, "clearance": 0.005})
    values = {"bodies.spindle_length": 0.45, "bodies.spindle_radius": 0.08}
    whole = evaluate_design(values, job)
    assert whole["status"] == "ok" and whole["min_clearance"] >= 0.005
    assert without_seconds(sp.evaluate_split(values, job, cells_per_slab=4096)) == without_seconds(whole)
    job = replace(JOB, resolution=(0.16, 0.08, 0.04), objectives=("volume", "mean_condition", "stiffness"))
    whole = evaluate_design({}, job)
    assert whole["status"] == "ok"
    assert without_seconds(sp.evaluate_split({}, job)) == without_seconds(whole)


def test_a_level_is_split_into_interleaved_slabs_of_its_columns():
    plan = sp.split_plan({}, JOB)
    [head] = next(plan)
    assert head.fn is sp.design_head and head.name == "head"
    calls = plan.send([sp.design_head({}, JOB)])
    assert len(calls) == sp.MIN_SLABS == 4                    # (0.16) the bounding box: < 4 x CELLS_PER_SLAB cells
    assert [c.name for c in calls] == [f"L0.{k}" for k in range(4)]
    assert [c.args[2:] for c in calls] == [(k, 4) for k in range(4)]
    assert {c.priority for c in calls} == {calls[0].priority} and calls[0].priority < head.priority
    parts = [c.fn({}, JOB, *c.args) for c in calls]
    level1 = plan.send(parts)
    assert all(c.name.startswith("L1.") for c in level1) and level1[0].priority > calls[0].priority
    settings = settings_from_values({})
    study, _ = workspace_summary(settings, JOB.options(settings.bodies), [0.16, 0.08])
    coarse = study.grids[0]
    assert sum(p["inside"] for p in parts) == int(coarse.inside.sum()) > 0
    for k, p in enumerate(parts):                              # slab k: columns k, k + 4, ... of the coarse grid
        assert p["inside"] == int(coarse.inside[k::4].sum())
        assert len(p["conditions"]) == len(coarse.x[k::4])
    assert sp.slab_count(10, 10**9) == 10 and sp.slab_count(10, 1) == 4 and sp.slab_count(2, 1) == 2
    assert sp.slab_count(0, 0) == 1 and sp.slab_count(500, 40 * sp.CELLS_PER_SLAB) == 40


def test_a_task_that_raises_fails_its_design_with_the_reason(monkeypatch):
    from upu5dof_ros.analysis import workspace

    def broken(*args, **kwargs):
        raise RuntimeError("membership  broke\nhere")
    monkeypatch.setattr(workspace, "membership", broken)
    r = sp.evaluate_split({}, JOB)
    assert r["status"] == "failed" and r["reason"] == "RuntimeError: membership broke here"
    assert r["peak_effort"] is not None and r["volume"] is None       # what the head computed is kept
    lost = sp.split_plan({}, JOB)
    next(lost)
    calls = lost.send([sp.design_head({}, JOB)])
    with pytest.raises(StopIteration) as stop:               # a lost worker: no seconds
        lost.send([{"error": "KilledWorker: gone", "seconds": None}] * len(calls))
    result = stop.value.value                                # the plan's return value
    assert result["status"] == "failed" and result["reason"] == "KilledWorker: gone" and result["seconds"] is None


def box_volume(values):
    """The volume (m^3) of the box surely holding W, from the parameters alone: |x| <= E + r,
    -E/2 - r <= y <= E + r, 0 <= z <= r, where r = leg_max + e and E, e the plates' circumradii (side / sqrt 3)."""
    E = values.get("geometry.base_side", 1.0) / np.sqrt(3.0)
    r = values.get("limits.leg_max", 1.3) + values.get("geometry.platform_side", 0.6) / np.sqrt(3.0)
    return 2 * (E + r) * (1.5 * E + 2 * r) * r


SIZES = [{"geometry.base_side": 0.8, "limits.leg_max": 1.2}, {"limits.leg_min": 1.4},
         {"geometry.base_side": 1.0, "limits.leg_max": 1.3}, {"geometry.base_side": 1.2, "limits.leg_max": 1.5},
         {"geometry.base_side": 0.9, "limits.leg_max": 1.25}]


def test_the_cost_is_the_first_levels_grid_and_a_batch_goes_heaviest_first():
    for values in SIZES[::2]:
        settings = settings_from_values(values)
        study, _ = workspace_summary(settings, JOB.options(settings.bodies), list(JOB.resolution))
        assert sp.design_cost(values, JOB) == study.grids[0].inside.size
    designs = [(f"d{k}", v) for k, v in enumerate(SIZES)]
    ordered, costs = sp.heaviest_first(designs, JOB)
    assert [i for i, _ in ordered] == ["d3", "d2", "d4", "d0", "d1"]
    valid = [v for _, v in ordered[:-1]]
    assert all(box_volume(a) > box_volume(b) for a, b in zip(valid, valid[1:]))
    assert costs == sorted(costs, reverse=True) and costs[-1] == 0         # d1 does not validate: it ends at once
    assert sp.design_cost(SIZES[0], replace(JOB, objectives=("peak_effort",))) == 0
    tie = [("a", SIZES[2]), ("b", SIZES[2]), ("c", SIZES[3])]
    assert [i for i, _ in sp.heaviest_first(tie, JOB)[0]] == ["c", "a", "b"]
    assert sp.priority(sp.HEAD_STEP, 0) > sp.priority(2, 10**12) > sp.priority(1, 5) > sp.priority(1, 4)


def test_on_one_worker_the_heaviest_designs_finish_first_split_or_not():
    from distributed import Client

    from upu5dof_ros.sweep.runner import Evaluations, local_cluster
    job = replace(JOB, objectives=("volume", "usable_volume"))
    designs = [(f"d{k}", v) for k, v in enumerate(SIZES) if "limits.leg_min" not in v]   # lightest first: d0, d4
    expected = {i: without_seconds(evaluate_design(values, job)) for i, values in designs}
    with local_cluster(1) as cluster, Client(cluster) as client:
        for split in (True, False):
            finished = []
            ev = Evaluations(client, job, f"order{split:d}", lambda i, r: finished.append(i), split=split)
            out = ev.run(designs)
            assert finished == ["d3", "d2", "d4", "d0"], split
            assert {i: without_seconds(r) for i, r in out.items()} == expected


def test_a_whole_sweep_on_two_workers_gives_the_one_call_evaluation_of_every_design(tmp_path):
    from upu5dof_ros.sweep.driver import run_sweep
    from upu5dof_ros.sweep.results import read_rows
    (tmp_path / "task.yaml").write_text(f"waypoints: {TASK.tolist()}\n")
    spec = parse_spec({"variables": {"geometry.base_side": [0.9, 1.1], "limits.leg_max": [1.25, 1.35]},
                       "objectives": {name: "min" for name in OBJECTIVES}, "constraints": CONSTRAINTS,
                       "method": "grid", "grid": 2, "resolution": [0.16, 0.08], "task": "task.yaml"}, tmp_path)
    r = run_sweep(spec, {}, tmp_path / "out", workers=2)
    assert r["designs"] == 4 and r["workers"] == 2
    job = replace(JOB, objectives=spec.objective_names)
    rows = read_rows(tmp_path / "out" / "designs.csv", spec.columns())
    [proto] = read_rows(tmp_path / "out" / "prototype.csv", spec.columns())
    assert len(rows) == 4 and sum(row["status"] == "ok" for row in rows) >= 2
    for row in rows + [proto]:
        values = {} if row["id"] == "prototype" else {name: row[name] for name in spec.names}
        whole = evaluate_design(values, job)
        assert {k: row[k] for k in whole if k != "seconds"} == without_seconds(whole), row["id"]
    assert proto["status"] == "ok" and proto["stiffness"] > 0 and proto["min_clearance"] > 0
