"""The design sweep's schedule (sweep.schedule.tail_split): which designs are split into slab tasks, and into how
many, for given costs and workers, computed by hand; a seeded property loop against an independent simulation of
list scheduling (the bound the rule promises); and through Dask: the decisions the runner takes (after every head,
one task per design while designs are still queued) and that a design's numbers do not depend on them.
"""
import heapq
import math
import random
from dataclasses import replace

import pytest

from upu5dof_ros.sweep import split as sp
from upu5dof_ros.sweep.evaluate import evaluate_design
from upu5dof_ros.sweep.schedule import MIN_PIECE, PIECES_PER_WORKER, SLACK, tail_split

from test_design_split import DESIGNS, JOB, without_seconds

#: The worked example's nine designs that go on past their heads (docs/design_example.yaml; the prototype among
#: them): their first-level cells at (0.08, 0.04), largest first.
EXAMPLE = [68040, 64554, 61480, 61152, 61152, 58240, 57120, 55080, 52920]
#: The benchmark's four designs, in its order: (1.0, 0.6, 1.30), (1.0, 0.6, 1.35), (1.1, 0.5, 1.35), (1.1, 0.6, 1.35).
FOUR = [61152, 64554, 61480, 68040]


def test_the_defaults_the_hand_computed_cases_assume():
    assert (SLACK, PIECES_PER_WORKER, MIN_PIECE) == (0.02, 2, 4096)


def test_designs_outnumbering_the_workers_stay_one_task_each_but_the_tail():
    # Nine equal designs on 2 workers: T = 270000, limit 1.02 T = 275400; after eight the slots hold 240000 each,
    # the ninth would end at 300000: split, into 60000 / max(60000 / (2 * 2), 4096) = 4 slabs per level.
    assert tail_split([60000] * 9, 2) == [1] * 8 + [4]
    # The example's nine on 2 workers: sum 539738, limit 275266.4. LPT: A 68040, B 64554, B 126034, A 129192,
    # B 187186, A 187432, B 244306, A 242512; the last (52920) would end at 295432 on A: split, 52920 / 13230 = 4.
    assert tail_split(EXAMPLE, 2) == [1] * 8 + [4]
    # The four on 2 workers: sum 255226, limit 130165.3. A 68040, B 64554, B 126034, A 129192: all within it.
    assert tail_split(FOUR, 2) == [1, 1, 1, 1]
    assert tail_split(FOUR, 1) == [1, 1, 1, 1] and tail_split(EXAMPLE, 1) == [1] * 9    # one worker: never
    # Three equal designs on 2 workers (min_piece 0): A 5, B 5, the third would end at 10 > 7.65: the last given.
    assert tail_split([5, 5, 5], 2, min_piece=0) == [1, 1, 4]
    assert tail_split([], 2) == []


def test_more_workers_than_designs_or_one_design_too_heavy_splits_it():
    # The four on 4 workers: T = 63806.5, limit 65082.6: 68040 cannot be one task; the three others fit (one slot
    # each); 68040 / max(68040 / (2 * 4), 4096) = 8 slabs.
    assert tail_split(FOUR, 4) == [1, 1, 1, 8]
    # On 8 workers every design is split: grain 255226 / 16 = 15951.6, so 4, 5, 4, 5 slabs (ceil of 3.83, 4.05,
    # 3.85, 4.27).
    assert tail_split(FOUR, 8) == [4, 5, 4, 5]
    # One design heavier than the others together: T = 6.5, limit 6.63; 10 is split (grain 10 / 4), the rest fit.
    assert tail_split([1, 10, 1, 1], 2, min_piece=0) == [1, 4, 1, 1]
    # Alone on 2 workers: at least 2 slabs; MIN_PIECE bounds their number (5000 / 4096 -> 2, 61152 / 15288 -> 4).
    assert tail_split([5000], 2) == [2] and tail_split([1000], 2) == [2] and tail_split([61152], 2) == [4]
    assert tail_split([61152], 64) == [math.ceil(61152 / 4096)] == [15]


def list_schedule(tasks, workers):
    """Makespan of list scheduling: tasks (cost) in the given order, each started on the slot free first."""
    free = [0.0] * workers
    for cost in tasks:
        heapq.heapreplace(free, free[0] + cost)
    return max(free)


def test_the_schedule_ends_within_the_rules_bound_and_splits_nothing_when_lpt_fits():
    """For seeded random costs and workers, the tasks of the decision run by list scheduling (the one-task designs
    largest first, then the slabs: what Dask's priorities do) end by max((1 + SLACK) T, T + the largest piece);
    nothing is split exactly when LPT of one task per design ends within (1 + SLACK) T of every placement."""
    rng = random.Random(5)
    for _ in range(300):
        m = rng.randint(1, 8)
        costs = [rng.uniform(1.0, 100.0) for _ in range(rng.randint(1, 30))]
        pieces = tail_split(costs, m, min_piece=0.0)
        T = sum(costs) / m
        whole = sorted((c for c, n in zip(costs, pieces) if n == 1), reverse=True)
        slabs = [c / n for c, n in zip(costs, pieces) if n > 1 for _ in range(n)]
        largest = max(slabs, default=0.0)
        assert list_schedule(whole + slabs, m) <= max((1 + SLACK) * T, T + largest) + 1e-9
        assert all(n == 1 or n >= 2 for n in pieces) and (m > 1 or pieces == [1] * len(costs))
        lpt_fits = all(end <= (1 + SLACK) * T + 1e-9 for end in _lpt_ends(sorted(costs, reverse=True), m))
        assert (pieces == [1] * len(costs)) == lpt_fits


def _lpt_ends(tasks, workers):
    """The end of each task of LPT (tasks largest first, each on the least loaded slot)."""
    free, ends = [0.0] * workers, []
    for cost in tasks:
        ends.append(free[0] + cost)
        heapq.heapreplace(free, ends[-1])
    return ends


def test_the_scheduled_plan_gives_the_one_call_evaluation_whatever_it_is_told():
    for values in DESIGNS:
        whole = without_seconds(evaluate_design(values, JOB))
        for n in (1, 2, 3, 10**6):                          # one task, slabs, one slab per column
            result = sp.run_plan(sp.scheduled_plan(values, JOB), values, JOB, slabs=n)
            assert without_seconds(result) == whole, (values, n)
            assert result["seconds"] is not None and result["seconds"] >= 0.0
    plan = sp.scheduled_plan({}, JOB)
    [head] = next(plan)
    ready = plan.send([sp.design_head({}, JOB)])
    assert isinstance(ready, sp.Ready) and ready.cost == sp.design_cost({}, JOB) > 0
    [body] = plan.send(1)
    assert body.fn is sp.design_body and body.name == "body"
    assert head.priority > body.priority > sp.priority(9, 10**12)        # after the heads, before any slab


def test_the_runner_decides_after_the_heads_and_one_task_each_while_designs_are_queued(monkeypatch):
    from distributed import Client

    from upu5dof_ros.sweep import runner
    job = replace(JOB, objectives=("volume", "usable_volume", "mean_condition", "stiffness"))
    # Three designs of one bounding box (so one cost: 7280 cells at 0.16) and a lone one.
    same = [("a", {}), ("b", {"stiffness.constraint": 5e7}),
            ("c", {"bodies.spindle_length": 0.45, "bodies.spindle_radius": 0.08})]
    assert {sp.design_cost(v, job) for _, v in same} == {7280}
    expected = {i: without_seconds(evaluate_design(v, job)) for i, v in same}
    with runner.local_cluster(2) as cluster, Client(cluster) as client:
        client.wait_for_workers(2)

        def run(designs, token):
            ev = runner.Evaluations(client, job, token, lambda i, r: None)
            out = ev.run(designs)
            assert {i: without_seconds(r) for i, r in out.items()} == {i: expected[i] for i, _ in designs}
            return ev.pieces
        # On 2 workers: A a, B b, c would end at 14560 > 1.02 x 10920: split into ceil(7280 / 4096) = 2 slabs.
        assert run(same, "three") == {"a": 1, "b": 1, "c": 2}
        assert run(same[:2], "two") == {"a": 1, "b": 1}                 # two designs, two workers: one task each
        assert run(same[2:], "one") == {"c": 2}                         # alone: split
        monkeypatch.setattr(runner, "WINDOW", 1)                        # a is decided while b is still queued
        assert run(same[:2], "window") == {"a": 1, "b": 2}


@pytest.mark.parametrize("workers, expected", [(2, [1] * 8 + [4]), (3, [1] * 9), (16, None)])
def test_the_example_on_more_workers(workers, expected):
    """The example's nine designs: on 3 workers LPT fits (T = 179912.7); on 16 every design is split."""
    pieces = tail_split(EXAMPLE, workers)
    if expected is not None:
        assert pieces == expected
    else:
        grain = max(sum(EXAMPLE) / (2 * 16), MIN_PIECE)           # 16866.8
        assert pieces == [math.ceil(c / grain) for c in EXAMPLE] and min(pieces) >= 2
