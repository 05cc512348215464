"""Which designs of a batch are split into slab tasks, and into how many (the tail rule).

A design's head (sweep.split) tells whether it goes on to the workspace and how large that is: its cost, the cells
of its first level (split.design_cost; relative, only compared with the other designs' costs). The designs that go
on are then scheduled together, on the cluster's task slots m (the workers' threads):

* one task per design, largest first (longest processing time first, LPT): while designs outnumber the workers this
  balances the load without extra tasks. Each design is placed, as LPT would, on the least loaded slot, and kept as
  one task when it ends there by (1 + SLACK) T, T = (sum of the costs) / m: the best any schedule can do.
* A design that would end later is split: the design too large for T (more workers than designs, or one design
  heavier than all the others together), or the tail (the last designs of an LPT run, that start when the other
  slots are about to go idle). Its levels become n slab tasks each, run after every one-task design (lower priority),
  by whichever workers are free: n = ceil(cost / g), at least 2, the grain g = (the split designs' costs) /
  (PIECES_PER_WORKER m), but not below MIN_PIECE cells (a slab's fixed cost: its Dask task, the settings read again).

So the pieces fill what LPT would leave idle, and a slot ends at most a piece after T: the estimated makespan is
at most max((1 + SLACK) T, T + the largest piece) (list scheduling's bound; the wait between a split design's
levels left out), with extra tasks only for the designs that need them. On one
worker nothing is split. The costs are estimates (the first level's cells, not its seconds); SLACK keeps a design
whole when the imbalance it would leave is within that error and below the split's own cost (a few tasks' overhead
and a barrier per level).
"""
from __future__ import annotations

import heapq
import math
from typing import List, Sequence

#: A design is kept as one task when, placed as LPT would, it ends by (1 + SLACK) x the balanced load.
SLACK = 0.02
#: The split designs' pieces: about this many per worker in all.
PIECES_PER_WORKER = 2
#: The smallest piece worth a task, in first-level cells (about 0.1-0.2 s of work at the example's resolution).
MIN_PIECE = 4096


def tail_split(costs: Sequence[float], workers: int, slack: float = SLACK, per_worker: int = PIECES_PER_WORKER,
               min_piece: float = MIN_PIECE) -> List[int]:
    """For designs of estimated `costs` on `workers` task slots: the slab tasks per level of each (1: one task).

    Designs are taken largest first (ties in their given order); each is kept as one task when the least loaded
    slot, with it, stays within (1 + slack) x sum(costs) / workers (and is loaded with it), else split into
    max(2, ceil(cost / g)) slabs, g = max(sum of the split costs / (per_worker x workers), min_piece)."""
    m = max(1, int(workers))
    pieces = [1] * len(costs)
    if m == 1 or not costs:
        return pieces
    limit = (1.0 + slack) * float(sum(costs)) / m
    loads = [(0.0, k) for k in range(m)]                     # (load, slot): a heap, least loaded first
    split = []
    for i in sorted(range(len(costs)), key=lambda i: -costs[i]):
        load, slot = loads[0]
        if load + costs[i] <= limit:
            heapq.heapreplace(loads, (load + costs[i], slot))
        else:
            split.append(i)
    if split:
        grain = max(sum(costs[i] for i in split) / (per_worker * m), min_piece)
        for i in split:
            pieces[i] = max(2, math.ceil(costs[i] / grain))
    return pieces


__all__ = ["tail_split", "SLACK", "PIECES_PER_WORKER", "MIN_PIECE"]
