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
from dataclasses import dataclass
from typing import Any, Callable, Dict, Iterator, List, Optional, Sequence, Tuple

from ..core.errors import Upu5dofError
from .evaluate import THREADS_ENV, EvaluationJob, evaluate_design

#: Seconds to reach a scheduler given by address, and to wait for its workers.
CONNECT_TIMEOUT = 5.0
WORKER_TIMEOUT = 30.0
#: Tasks in flight at once (more are submitted as these finish).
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


class Evaluations:
    """Submits designs as tasks and hands each result to `on_row` as it arrives (the job is sent once)."""

    def __init__(self, client, job: EvaluationJob, token: str, on_row: Callable[[str, Dict], None]) -> None:
        self.client, self.token, self.on_row = client, token, on_row
        self.job = client.scatter(job, broadcast=True, hash=False)

    def submit(self, design_id: str, values: Dict[str, float], job=None):
        """One task; its key names the spec's token and the design (equal keys are equal inputs)."""
        return self.client.submit(evaluate_design, values, self.job if job is None else job,
                                  key=f"upu5dof-design-{self.token}-{design_id}")

    def run(self, designs: Sequence[Tuple[str, Dict[str, float]]]) -> Dict[str, Dict]:
        """Evaluate designs [(id, values)], at most WINDOW in flight; {id: result} (on_row called for each)."""
        from distributed import as_completed
        out: Dict[str, Dict] = {}
        queue = deque(designs)
        ids = {}
        pending = as_completed(with_results=True, raise_errors=False)
        for _ in range(min(WINDOW, len(queue))):
            i, values = queue.popleft()
            fut = self.submit(i, values)
            ids[fut.key] = i
            pending.add(fut)
        for fut, result in pending:
            i = ids.pop(fut.key)
            if fut.status == "error":                   # the worker died, or the task could not run
                exc = result[1] if isinstance(result, tuple) and len(result) > 1 else result
                result = {"status": "failed", "reason": " ".join(f"{type(exc).__name__}: {exc}".split()),
                          "seconds": None}
            elif not isinstance(result, dict):          # cancelled
                result = {"status": "failed", "reason": f"task {fut.status}", "seconds": None}
            fut.release()
            out[i] = result
            self.on_row(i, result)
            if queue:
                j, values = queue.popleft()
                nxt = self.submit(j, values)
                ids[nxt.key] = j
                pending.add(nxt)
        return out


__all__: List[str] = ["session", "local_cluster", "Evaluations", "ClusterError", "CONNECT_TIMEOUT", "default_workers"]
