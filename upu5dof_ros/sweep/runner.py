"""Dask: the cluster a sweep runs on, and design evaluations streamed back as they finish.

`--scheduler local` (the default) starts a LocalCluster of N worker processes with one task thread each
(`processes=True, threads_per_worker=1`: numba's default threading layer is not thread-safe, so one thread per
process launches its parallel kernels), and each process's kernels use cores / N numba threads (THREADS_ENV;
set in the environment, it overrides that number).
`--scheduler ADDRESS` connects to a running `dask scheduler` (within CONNECT_TIMEOUT) and waits until N workers
(default 1) are connected. No dashboard is started.
"""
from __future__ import annotations

import logging
import os
from collections import deque
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Callable, Dict, Iterator, List, Optional, Sequence, Set, Tuple

from ..core.errors import Upu5dofError
from .evaluate import THREADS_ENV, EvaluationJob, failure_reason
from .schedule import tail_split
from .split import Call, Plan, Ready, design_cost, heaviest_first, scheduled_plan, whole_plan

#: Seconds to reach a scheduler given by address, and to wait for its workers.
CONNECT_TIMEOUT = 5.0
WORKER_TIMEOUT = 30.0
#: Designs under way at once (more are started as these finish).
WINDOW = 1000


class ClusterError(Upu5dofError):
    """The scheduler cannot be reached, no workers came, or the worker count is not valid."""


def default_workers() -> int:
    """One worker process per core (cores / N = 1 numba thread each): tied for the best throughput here."""
    return os.cpu_count() or 1


@dataclass
class Session:
    client: Any
    workers: int            # workers connected


def _quiet() -> None:
    for name in ("distributed", "distributed.client", "distributed.scheduler", "distributed.nanny",
                 "distributed.worker", "distributed.core", "distributed.comm", "tornado", "asyncio"):
        logging.getLogger(name).setLevel(logging.CRITICAL)


def local_cluster(workers: Optional[int] = None):
    """The LocalCluster of `--scheduler local`: `workers` processes (default one per core), one task thread each,
    cores / workers numba threads each (THREADS_ENV overrides), loopback only, no dashboard. The caller closes it."""
    from distributed import LocalCluster
    n = workers or default_workers()
    threads = int(os.environ.get(THREADS_ENV) or max(1, (os.cpu_count() or 1) // n))
    return LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                        dashboard_address="127.0.0.1:0", silence_logs=logging.CRITICAL,
                        env={THREADS_ENV: str(threads)})


@contextmanager
def session(scheduler: str = "local", workers: Optional[int] = None) -> Iterator[Session]:
    """A connected Dask client (and its LocalCluster when scheduler is 'local'); both closed on exit."""
    if workers is not None and workers < 1:
        raise ClusterError(f"--workers must be >= 1, got {workers}")
    import dask
    from distributed import Client
    _quiet()
    cluster = client = None
    try:
        with dask.config.set({"distributed.admin.system-monitor.gil.enabled": False}):
            if scheduler == "local":
                cluster = local_cluster(workers)
                client = Client(cluster)
            else:
                try:
                    client = Client(scheduler, timeout=CONNECT_TIMEOUT)
                except Exception as exc:               # noqa: BLE001  (OSError, TimeoutError, ValueError, ...)
                    raise ClusterError(f"cannot reach the Dask scheduler at {scheduler} within "
                                       f"{CONNECT_TIMEOUT:g} s ({type(exc).__name__}: {exc})") from None
                need = workers or 1
                try:
                    client.wait_for_workers(need, timeout=WORKER_TIMEOUT)
                except Exception:                      # noqa: BLE001  (dask's TimeoutError)
                    raise ClusterError(f"{len(client.nthreads())} worker(s) connected to {scheduler}, {need} "
                                       f"wanted, after {WORKER_TIMEOUT:g} s") from None
        yield Session(client=client, workers=len(client.nthreads()))
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


@dataclass
class _Design:
    """A design under way: its plan, the job (and its future on the cluster), its step's futures and results."""

    values: Dict[str, float]
    job: EvaluationJob
    job_future: Any
    plan: Plan
    on_done: Callable[[str, Dict], None]
    calls: List[Call] = field(default_factory=list)
    results: List[Any] = field(default_factory=list)
    left: int = 0


def _lost(fut, result) -> Dict[str, Any]:
    """The task result of a future that errored (its worker died, or the task could not run) or was cancelled."""
    if fut.status == "error":
        exc = result[1] if isinstance(result, tuple) and len(result) > 1 else result
        return {"error": " ".join(f"{type(exc).__name__}: {exc}".split()), "seconds": None}
    return {"error": f"task {fut.status}", "seconds": None}


class Evaluations:
    """Designs evaluated on the cluster, each handed to its callback (default `on_row`) as it finishes.

    With `split` (the default) a design is sweep.split's scheduled_plan: a head task, then its workspace as one task
    or as slab tasks per level, as schedule.tail_split decides for the designs past their heads together (below);
    without, one task (evaluate_design). A batch is submitted heaviest first (split.heaviest_first), at most WINDOW
    designs under way at once; the job is sent to every worker once.

    The decision waits until no head is under way (heads run first, and are short), so that it sees every design
    of the batch that goes on; while designs are still queued behind WINDOW, more work follows and each design
    is one task. `pieces` keeps each decision: {design id: slabs per level, 1 = one task}."""

    def __init__(self, client, job: EvaluationJob, token: str, on_row: Callable[[str, Dict], None],
                 split: bool = True) -> None:
        from distributed import as_completed
        self.client, self.token, self.on_row = client, token, on_row
        self.job, self.split = job, split
        self.job_future = client.scatter(job, broadcast=True, hash=False)
        self.pending = as_completed(with_results=True, raise_errors=False)
        self.queue: deque = deque()
        self.active: Dict[str, _Design] = {}
        self.by_key: Dict[str, Tuple[str, int]] = {}
        self.heads: Set[str] = set()                 # started, neither past their head nor done
        self.ready: Dict[str, int] = {}              # past their head, waiting for the decision: their cost
        self.pieces: Dict[str, int] = {}

    def add(self, design_id: str, values: Dict[str, float], job: Optional[EvaluationJob] = None,
            on_done: Optional[Callable[[str, Dict], None]] = None, cost: Optional[int] = None) -> None:
        """Queue one design (`job`: another job than the sweep's, e.g. the prototype's; `on_done` instead of
        on_row; `cost`: split.design_cost, computed when not given)."""
        if job is None:
            job, job_future = self.job, self.job_future
        else:
            job_future = self.client.scatter(job, broadcast=True, hash=False)
        cost = design_cost(values, job) if cost is None else cost
        plan = scheduled_plan(values, job, cost) if self.split else whole_plan(values, job, cost)
        self.queue.append((design_id, _Design(values, job, job_future, plan, on_done or self.on_row)))

    def run(self, designs: Sequence[Tuple[str, Dict[str, float]]]) -> Dict[str, Dict]:
        """Evaluate designs [(id, values)] (heaviest first); {id: result} once all of them are done (on_row called
        for each as it finishes; designs added before may finish meanwhile)."""
        out: Dict[str, Dict] = {}

        def done(i: str, result: Dict) -> None:
            out[i] = result
            self.on_row(i, result)
        ordered, costs = heaviest_first(list(dict(designs).items()), self.job)
        for (i, values), cost in zip(ordered, costs):
            self.add(i, values, on_done=done, cost=cost)
        self._drive(lambda: len(out) == len(ordered))
        return out

    def finish(self) -> None:
        """Wait until every design added is done."""
        self._drive(lambda: not self.queue and not self.active)

    def slots(self) -> int:
        """The cluster's task slots now (its workers' threads)."""
        return max(1, sum(self.client.nthreads().values()))

    def _drive(self, done: Callable[[], bool]) -> None:
        self._start()
        while not done():
            if not self.by_key:
                raise RuntimeError("internal: designs under way without tasks")
            fut, result = next(self.pending)
            i, slot = self.by_key.pop(fut.key)
            if fut.status != "finished" or not isinstance(result, dict):
                result = _lost(fut, result)
            fut.release()
            d = self.active[i]
            d.results[slot] = result
            d.left -= 1
            if d.left == 0:
                self._step(i, d, d.results)
                self._start()

    def _start(self) -> None:
        while self.queue and len(self.active) < WINDOW:
            i, d = self.queue.popleft()
            self.active[i] = d
            self.heads.add(i)
            self._step(i, d, None)

    def _decide(self) -> None:
        """Send the designs past their heads their slabs per level, once no head is under way (or, with designs
        still queued, at once: one task each)."""
        if not self.ready or (self.heads and not self.queue):
            return
        ids = list(self.ready)
        if self.queue:
            pieces = [1] * len(ids)
        else:                                          # in the order they were added: ties in that order
            order = {i: k for k, i in enumerate(self.active)}
            ids.sort(key=order.__getitem__)
            pieces = tail_split([self.ready[i] for i in ids], self.slots())
        self.ready = {}
        for i, n in zip(ids, pieces):
            self.pieces[i] = n
            self._step(i, self.active[i], n)

    def _step(self, i: str, d: _Design, answer) -> None:
        """Send the plan its answer (None: start it; the step's results; the slabs per level after a Ready) and
        submit its next calls, or hand its result over."""
        try:
            step = next(d.plan) if answer is None else d.plan.send(answer)
            while isinstance(step, list) and not step:     # a step without tasks (none so far): its empty answer
                step = d.plan.send([])
        except StopIteration as stop:
            result = stop.value
        except Exception as exc:                       # noqa: BLE001  (a bug in a plan: a failed design)
            result = {"status": "failed", "reason": failure_reason(exc), "seconds": None}
        else:
            if isinstance(step, Ready):
                self.heads.discard(i)
                self.ready[i] = step.cost
                self._decide()
                return
            d.calls, d.results, d.left = step, [None] * len(step), len(step)
            for slot, c in enumerate(step):
                fut = self.client.submit(c.fn, d.values, d.job_future, *c.args, priority=c.priority,
                                         key=f"upu5dof-design-{self.token}-{i}-{c.name}")
                self.by_key[fut.key] = (i, slot)
                self.pending.add(fut)
            return
        del self.active[i]
        self.heads.discard(i)
        d.on_done(i, result)
        self._decide()


__all__: List[str] = ["session", "local_cluster", "Evaluations", "ClusterError", "CONNECT_TIMEOUT", "default_workers"]
