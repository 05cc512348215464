"""`upu5dof design` on Dask (issue 21), side by side in one run:

* the 27-design grid of docs/design_example.yaml at (0.08, 0.04) on `--workers 1` (one process, numba on both
  cores), on `--workers 2` (two processes, one numba thread each), and, to show how threads and processes share
  the cores, on one process with one thread and on two processes with two threads each (oversubscribed);
* beside it, this machine's own 2-process scaling: two single-threaded `upu5dof workspace` runs one after the other,
  then together (measured in every round: it moves from minute to minute);
* Dask's overhead per design: sweeps with no objective (the parameters are only validated), the slope between a
  400- and a 1600-design grid;
* one design with all four objectives at (0.04, 0.02), with its parts;
* the same 27-design sweep through a `dask scheduler` and 2 `dask worker` processes over TCP on localhost;
* the same 27-design sweep on `--workers 2` with one task per design (split off: the tail the split removes);
* four heavy designs (the worked example's Pareto set) on 1 worker x 1 numba thread and on `--workers 2`, each
  design split into tasks (the default) and as one task: the wall time at 1 and 2 workers and its ratio.

Every sweep also evaluates the paper's prototype (one more task). Sweep times run from the call to the last
design's row, on a cluster started beforehand with cold workers (a new LocalCluster, or new `dask worker`
processes, per sweep); the whole command (`--scheduler local`, cluster start and figure included) is timed too.
Every sweep runs --rounds times (default 3), interleaved with the machine's scaling: the tables give the best
and the median, and the speed-up against the scaling of its own round.
Run: .venv/bin/python benchmarks/bench_design.py [--rounds 3] [--quick]   (about 3 minutes a round; --quick 1.5)
"""
from __future__ import annotations

import os
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks._common import print_table, write_json  # noqa: E402

SPEC = ROOT / "docs" / "design_example.yaml"
WORKSPACE = ["workspace", "--resolution", "0.04", "0.02", "--angle-limit", "1.0472", "--min-leg-distance", "0.05",
             "--json"]


def sweep(spec, out: Path, workers=None, scheduler="local", threads=None, split=True) -> dict:
    """run_sweep's summary plus `evaluation_s`: from the call to the last design's row (no figure, no Pareto)."""
    from upu5dof_ros.sweep.driver import run_sweep
    from upu5dof_ros.sweep.evaluate import THREADS_ENV
    from upu5dof_ros.sweep.spec import parse_spec, read_spec
    spec = read_spec(spec) if isinstance(spec, Path) else parse_spec(spec, ROOT)
    saved = os.environ.pop(THREADS_ENV, None)
    if threads is not None:
        os.environ[THREADS_ENV] = str(threads)
    last = []
    try:
        shutil.rmtree(out, ignore_errors=True)
        t0 = time.perf_counter()
        r = run_sweep(spec, {}, out, scheduler=scheduler, workers=workers,
                      on_row=lambda row: last.append(time.perf_counter()), split=split)
        r["evaluation_s"] = max(last) - t0
        return r
    finally:
        os.environ.pop(THREADS_ENV, None)
        if saved is not None:
            os.environ[THREADS_ENV] = saved


def started_cluster(workers, threads):
    """(runner.local_cluster with `threads` numba threads per worker, or the default; its start time, s)."""
    from upu5dof_ros.sweep.evaluate import THREADS_ENV
    from upu5dof_ros.sweep.runner import local_cluster
    saved = os.environ.pop(THREADS_ENV, None)
    if threads is not None:
        os.environ[THREADS_ENV] = str(threads)
    t0 = time.perf_counter()
    try:
        cluster = local_cluster(workers)
    finally:
        os.environ.pop(THREADS_ENV, None)
        if saved is not None:
            os.environ[THREADS_ENV] = saved
    return cluster, time.perf_counter() - t0


def on_local_cluster(workers, threads, out: Path, split=True) -> dict:
    """The sweep on a LocalCluster started beforehand (runner.local_cluster, cold workers): start and sweep times."""
    cluster, start = started_cluster(workers, threads)
    try:
        r = sweep(SPEC, out, workers=workers, scheduler=cluster.scheduler_address, split=split)
    finally:
        cluster.close()
    r["start_s"] = start
    return r


#: The four designs of four_designs: the worked example's Pareto set (docs/design.md), all feasible and heavy.
FOUR = [{"geometry.base_side": L, "geometry.platform_side": s, "limits.leg_max": r}
        for L, s, r in ((1.0, 0.6, 1.30), (1.0, 0.6, 1.35), (1.1, 0.5, 1.35), (1.1, 0.6, 1.35))]


def four_designs(workers, threads, split) -> float:
    """Wall time (s) of the 4 designs of FOUR (the example's objectives, constraints, task and resolution) through
    runner.Evaluations on a LocalCluster started beforehand (cold workers), from the submission to the last result;
    the prototype and the files left out: the sweep's evaluations alone."""
    from distributed import Client
    from upu5dof_ros.sweep.evaluate import EvaluationJob
    from upu5dof_ros.sweep.runner import Evaluations
    from upu5dof_ros.sweep.spec import read_spec
    spec = read_spec(SPEC)
    job = EvaluationJob(base={}, objectives=spec.objective_names, constraints=dict(spec.constraints),
                        resolution=spec.resolution, task_poses=spec.task_poses, task_wrench=spec.task_wrench)
    cluster, _ = started_cluster(workers, threads)
    try:
        with Client(cluster) as client:
            client.wait_for_workers(workers)
            t0 = time.perf_counter()
            ev = Evaluations(client, job, f"four{workers}{split:d}", lambda i, r: None, split=split)
            out = ev.run([(f"d{k}", v) for k, v in enumerate(FOUR)])
            wall = time.perf_counter() - t0
    finally:
        cluster.close()
    assert all(r["status"] == "ok" for r in out.values()), out
    return wall


def machine_scaling() -> dict:
    """Two single-threaded `upu5dof workspace` runs one after the other, then together: (t1 + t2) / t_together."""
    env = {**os.environ, "NUMBA_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}
    cmd = [sys.executable, "-m", "upu5dof_ros.cli", *WORKSPACE]
    seq = []
    for _ in range(2):
        t0 = time.perf_counter()
        subprocess.run(cmd, cwd=ROOT, env=env, check=True, capture_output=True, timeout=300)
        seq.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    procs = [subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for _ in range(2)]
    for p in procs:
        p.wait(timeout=300)
    together = time.perf_counter() - t0
    return {"sequential_s": seq, "together_s": together, "scaling": sum(seq) / together}


def one_design() -> dict:
    """The prototype with all four objectives at (0.04, 0.02) on 2 and on 1 numba thread, and its parts."""
    from upu5dof_ros.analysis.report import workspace_summary
    from upu5dof_ros.config import settings_from_values
    from upu5dof_ros.core.kernels.jit import JIT, numba
    from upu5dof_ros.sweep import evaluate as ev
    from upu5dof_ros.sweep.spec import read_spec
    spec = read_spec(SPEC)
    job = ev.EvaluationJob(base={}, objectives=spec.objective_names, constraints=dict(spec.constraints),
                           resolution=(0.04, 0.02), task_poses=spec.task_poses, task_wrench=spec.task_wrench)
    out = {}
    for threads in (2, 1):
        os.environ[ev.THREADS_ENV] = str(threads)
        ev.evaluate_design({}, job)                                  # warm-up (kernel cache)
        r = ev.evaluate_design({}, job)
        s = settings_from_values({})
        opts = job.options()
        t0 = time.perf_counter()
        study, _ = workspace_summary(s, opts, [0.04, 0.02])
        t1 = time.perf_counter()
        ev.usable_volume(s.geometry, s.limits, study.grids[-1], s.limits.max_condition, opts)
        t2 = time.perf_counter()
        ev.mean_condition(s.geometry, s.limits, study.grids[0], opts)
        t3 = time.perf_counter()
        ev.task_effort(s, opts, job.task_poses, job.task_wrench)
        t4 = time.perf_counter()
        out[threads] = {"seconds": r["seconds"], "workspace_s": t1 - t0, "usable_s": t2 - t1, "mean_s": t3 - t2,
                        "peak_effort_s": t4 - t3, "row": {k: r[k] for k in spec.objective_names}}
    os.environ.pop(ev.THREADS_ENV, None)
    if JIT:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return out


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class ExternalCluster:
    """`dask scheduler` + `dask worker --nworkers 2 --nthreads 1` (NUMBA_NUM_THREADS=1) on localhost."""

    def __init__(self) -> None:
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_NUM_THREADS": "1"}
        dask = [sys.executable, "-m", "dask"]
        self.sched = subprocess.Popen(dask + ["scheduler", "--host", "127.0.0.1", "--port", str(self.port),
                                              "--dashboard-address", "127.0.0.1:0", "--no-dashboard",
                                              "--idle-timeout", "900"], cwd=ROOT, env=env,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self.workers = subprocess.Popen(dask + ["worker", self.address, "--nworkers", "2", "--nthreads", "1",
                                                "--host", "127.0.0.1", "--no-dashboard", "--death-timeout", "60"],
                                        cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        from upu5dof_ros.sweep.runner import session
        try:
            with session(self.address, 2):                     # both workers connected before any clock
                pass
        except BaseException:
            self.stop()
            raise

    def stop(self) -> None:
        for p in (self.workers, self.sched):                    # workers first, then their scheduler
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=5)


CONFIGS = [("--workers 1 (1 process x 2 numba threads)", 1, None),
           ("--workers 2 (2 processes x 1 numba thread)", 2, None),
           ("1 process x 1 numba thread", 1, 1),
           ("2 processes x 2 numba threads (oversubscribed)", 2, 2)]
UNSPLIT = "--workers 2, one task per design (split off)"
EXTERNAL = "dask scheduler + 2 dask workers (TCP)"
CLI = "the whole command, --workers 2 (LocalCluster start included)"


def fmt(xs) -> str:
    return " / ".join(f"{x:.2f}" for x in xs)


def main() -> None:
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3, help="rounds of every sweep, interleaved (default 3): a busy "
                    "neighbour skews single runs; the tables give the best and the median")
    ap.add_argument("--quick", action="store_true", help="only the figures of the cores' use (the machine's "
                    "scaling, 1 x 1 thread, --workers 2 split and not, the four designs): no --workers 1, no "
                    "oversubscription, TCP, whole command, overhead or single design")
    args = ap.parse_args()
    configs = [c for c in CONFIGS if not args.quick or c[0] in (CONFIGS[1][0], CONFIGS[2][0])]
    tmp = Path(tempfile.mkdtemp(prefix="bench-design-"))
    times = {label: [] for label, _, _ in configs}
    times[UNSPLIT] = []
    if not args.quick:
        times[EXTERNAL], times[CLI] = [], []
    starts = {label: [] for label in times}
    scaling, rounds = [], []
    four = {(w, split): [] for w in (1, 2) for split in (True, False)}
    overhead, single, designs = {}, None, None
    try:
        for k in range(args.rounds):
            scaling.append(machine_scaling())
            row = {"machine_scaling": scaling[-1]["scaling"]}
            for label, workers, threads, split in [(*c, True) for c in configs] + [(UNSPLIT, 2, None, False)]:
                r = on_local_cluster(workers, threads, tmp / f"w{workers}t{threads}{split:d}", split=split)
                times[label].append(r["evaluation_s"])
                starts[label].append(r["start_s"])
                row[label] = r["evaluation_s"]
            designs = r["designs"] + 1                               # + the prototype
            for (w, split), runs in four.items():              # 1 worker x 1 thread, --workers 2 (1 thread each)
                runs.append(four_designs(w, 1, split))
                row[f"4 designs, {w} worker(s), {'split' if split else 'one task each'}"] = runs[-1]
            if not args.quick:
                t0 = time.perf_counter()
                cluster = ExternalCluster()                      # fresh (cold) workers, like a new LocalCluster
                starts[EXTERNAL].append(time.perf_counter() - t0)
                try:
                    r = sweep(SPEC, tmp / "external", workers=2, scheduler=cluster.address)
                finally:
                    cluster.stop()
                assert r["workers"] == 2
                times[EXTERNAL].append(r["evaluation_s"])
                row[EXTERNAL] = r["evaluation_s"]
                r = sweep(SPEC, tmp / "cli", workers=2)
                times[CLI].append(r["seconds"])
                row[CLI] = r["seconds"]
            rounds.append(row)
            print(f"round {k + 1}: " + ", ".join(f"{key.split(' (')[0]} {v:.2f}" for key, v in row.items()),
                  flush=True)
        if not args.quick:
            for grid in (20, 40):
                spec = {"variables": {"geometry.base_side": [0.9, 1.1], "geometry.platform_side": [0.5, 0.7]},
                        "objectives": {}, "method": "grid", "grid": grid}
                overhead[grid * grid] = min(sweep(spec, tmp / f"empty{grid}", workers=2)["evaluation_s"]
                                            for _ in range(2))
            single = one_design()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)

    best = {k: min(v) for k, v in times.items()}
    med = {k: statistics.median(v) for k, v in times.items()}
    w2, serial = best[CONFIGS[1][0]], best[CONFIGS[2][0]]
    sc = [x["scaling"] for x in scaling]
    ratio = [r_[CONFIGS[2][0]] / r_[CONFIGS[1][0]] / r_["machine_scaling"] for r_ in rounds]
    ratio_unsplit = [r_[CONFIGS[2][0]] / r_[UNSPLIT] / r_["machine_scaling"] for r_ in rounds]
    four_ratio = {split: [a / b for a, b in zip(four[1, split], four[2, split])] for split in (True, False)}
    print_table("Four heavy designs (the worked example's Pareto set, (0.08, 0.04)): wall time from the submission "
                "to the last result, 1 worker x 1 numba thread and --workers 2 (1 thread each); best of "
                f"{args.rounds} rounds; the machine's scaling per round {fmt(sc)}",
                ["each design as", "1 worker s", "2 workers s", "ratio 1 -> 2 workers (best times)",
                 "ratio per round", "ratio / machine scaling, per round"],
                [[label, min(four[1, split]), min(four[2, split]), f"{min(four[1, split]) / min(four[2, split]):.2f}x",
                  fmt(four_ratio[split]), fmt(x / m for x, m in zip(four_ratio[split], sc))]
                 for label, split in (("tasks (split, the default)", True), ("one task (split off)", False))])
    print_table(f"Throughput: the 27-design grid of docs/design_example.yaml at (0.08, 0.04) (+ the prototype), "
                f"{args.rounds} rounds; seconds from the call to the last design (cluster started beforehand)",
                ["configuration", "best s", "median s", "designs per minute (best)", "cluster start s"],
                [[k, best[k], med[k], 60.0 * designs / best[k],
                  statistics.median(starts[k]) if starts[k] else "-"] for k in times])
    figures = [
        ["speed-up 1 process x 1 numba thread -> --workers 2 (best times)", f"{serial / w2:.2f}x", ""],
        ["machine's 2-process scaling, per round", fmt(sc), "(1.5-1.95)"],
        ["(1 x 1 thread -> --workers 2) / machine scaling, per round", fmt(ratio), ">= 0.9"],
        ["  the same with one task per design (split off)", fmt(ratio_unsplit), ""],
        ["4 heavy designs, 1 -> 2 workers (split; one task each), best times",
         f"{min(four[1, True]) / min(four[2, True]):.2f}x; {min(four[1, False]) / min(four[2, False]):.2f}x",
         "close to the machine's scaling"]]
    if not args.quick:
        (n1, t1), (n2, t2) = sorted(overhead.items())
        w1 = best[CONFIGS[0][0]]
        figures = [["speed-up --workers 1 -> --workers 2 (best times)", f"{w1 / w2:.2f}x", ">= 0.9 x machine scaling"],
                   *figures,
                   ["Dask overhead per design (no objective; 400 -> 1600 designs, 2 workers)",
                    f"{1e3 * (t2 - t1) / (n2 - n1):.2f} ms ({1e3 * t2 / n2:.2f} ms with the start)", "<= 20 ms"],
                   ["one design, four objectives, (0.04, 0.02): 2 threads / 1 thread",
                    f"{single[2]['seconds']:.2f} / {single[1]['seconds']:.2f} s", "<= 10 s"],
                   ["  its parts (2 threads): workspace / usable / mean condition / peak effort",
                    f"{single[2]['workspace_s']:.2f} / {single[2]['usable_s']:.2f} / {single[2]['mean_s']:.2f} / "
                    f"{single[2]['peak_effort_s']:.3f} s", ""],
                   ["dask scheduler + 2 workers over TCP vs LocalCluster --workers 2 (best; median)",
                    f"{best[EXTERNAL]:.2f} vs {w2:.2f} s ({best[EXTERNAL] / w2 - 1:+.1%}; "
                    f"{med[EXTERNAL] / med[CONFIGS[1][0]] - 1:+.1%})", "within 10 %"]]
    print_table("Figures of issues 21 and 30", ["figure", "measured", "goal"], figures)
    write_json("design_quick" if args.quick else "design",
               {"rounds": rounds, "machine_scaling": scaling, "times": times, "starts": starts,
                "overhead_s": overhead, "one_design": single,
                "four_designs_s": {f"{w} worker(s), {'split' if sp else 'one task each'}": v
                                   for (w, sp), v in four.items()}})


if __name__ == "__main__":                      # the LocalCluster's worker processes are spawned: import-safe
    main()
