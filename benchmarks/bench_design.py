"""`upu5dof design` on Dask, side by side in one run.

The goal's figures (printed first, every --rounds N round interleaved, with the per-round values and their median):

* the 27-design grid of docs/design_example.yaml at (0.08, 0.04) (+ the prototype: 28 designs, 9 of which go on past
  their heads) on 1 process x 1 numba thread and on the default `--workers 2` (2 processes x 1 numba thread), each
  design scheduled by sweep.schedule.tail_split (the default), and their speed-up;
* beside it, in every round, this machine's own 2-process scaling: two single-threaded `upu5dof workspace` runs one
  after the other, then together; and the ratio speed-up / scaling of each round (goal >= 0.9);
* four heavy designs (the worked example's Pareto set) through runner.Evaluations on 1 worker x 1 numba thread and
  on 2 workers (1 thread each): the wall time at 1 and 2 workers, its ratio, and how many the rule split.

Without --quick, also: `--workers 1` (1 process, numba on both cores), 2 processes x 2 threads (oversubscribed),
`--workers 2` with one task per design (split off), the same sweep through a `dask scheduler` and 2 `dask worker`
processes over TCP, the whole command, the four designs with one task each, Dask's overhead per design (sweeps
with no objective, the slope between 400 and 1600 designs) and one design with all four objectives at (0.04, 0.02).

Sweep times run from the call to the last design's row, on a cluster started beforehand with cold workers (a new
LocalCluster, or new `dask worker` processes, per sweep); the whole command (cluster start and figure included)
is timed too.
Run: .venv/bin/python benchmarks/bench_design.py [--rounds 3] [--quick]
     (--quick: about 75 s a round on a quiet machine, 145 s on a busy one; without: about 2.5 minutes a round
     and 1 minute more at the end)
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


def four_designs(workers, threads, split):
    """(wall time s, the schedule's decisions {id: slabs per level}) of the 4 designs of FOUR (the example's
    objectives, constraints, task and resolution) through runner.Evaluations on a LocalCluster started beforehand
    (cold workers), from the submission to the last result; the prototype and the files left out: the sweep's
    evaluations alone."""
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
    return wall, ev.pieces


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


SERIAL = "1 process x 1 numba thread"
DEFAULT = "--workers 2 (2 processes x 1 numba thread), the default"
EXTRA = [("--workers 1 (1 process x 2 numba threads)", 1, None, True),
         ("2 processes x 2 numba threads (oversubscribed)", 2, 2, True),
         ("--workers 2, one task per design (split off)", 2, None, False)]
EXTERNAL = "dask scheduler + 2 dask workers (TCP)"
CLI = "the whole command, --workers 2 (LocalCluster start included)"
DESIGNS = 28                                    # the example's 27 and the prototype


def fmt(xs) -> str:
    return " / ".join(f"{x:.2f}" for x in xs)


def med(xs) -> float:
    return statistics.median(xs)


def one_round(tmp: Path, quick: bool) -> dict:
    """One round, interleaved: the machine's scaling, the sweeps, the four designs. {figure: seconds or value}."""
    row = {"machine_scaling": machine_scaling()["scaling"]}
    runs = [(SERIAL, 1, 1, True), (DEFAULT, 2, None, True)] + ([] if quick else EXTRA)
    for label, workers, threads, split in runs:
        r = on_local_cluster(workers, threads, tmp / f"w{workers}t{threads}{split:d}", split=split)
        row[label], row[f"{label} start_s"] = r["evaluation_s"], r["start_s"]
    for w in (1, 2):                                # 1 worker x 1 thread, --workers 2 (1 thread each)
        for split in (True,) if quick else (True, False):
            wall, pieces = four_designs(w, 1, split)
            row[f"four {w} {split:d}"] = wall
            if split:
                row[f"four {w} split"] = sum(n > 1 for n in pieces.values())
    if not quick:
        t0 = time.perf_counter()
        cluster = ExternalCluster()                 # fresh (cold) workers, like a new LocalCluster
        row[f"{EXTERNAL} start_s"] = time.perf_counter() - t0
        try:
            r = sweep(SPEC, tmp / "external", workers=2, scheduler=cluster.address)
        finally:
            cluster.stop()
        assert r["workers"] == 2
        row[EXTERNAL] = r["evaluation_s"]
        row[CLI] = sweep(SPEC, tmp / "cli", workers=2)["seconds"]
    return row


def goal_table(rounds) -> list:
    """The rows of the goal's figures: [figure, per round, median, goal]."""
    col = {k: [r[k] for r in rounds] for k in rounds[0]}
    sc = col["machine_scaling"]
    speed = [a / b for a, b in zip(col[SERIAL], col[DEFAULT])]
    four = [a / b for a, b in zip(col["four 1 1"], col["four 2 1"])]
    return [
        [f"27-design sweep (+ the prototype), {SERIAL}, s", fmt(col[SERIAL]), f"{med(col[SERIAL]):.2f}", ""],
        [f"the same on {DEFAULT}, s", fmt(col[DEFAULT]), f"{med(col[DEFAULT]):.2f}", ""],
        ["speed-up 1 x 1 thread -> --workers 2", fmt(speed), f"{med(speed):.2f}x", ""],
        ["the machine's 2-process scaling (two `upu5dof workspace`, same rounds)", fmt(sc), f"{med(sc):.2f}", ""],
        ["speed-up / the machine's scaling (each round's)", fmt(a / b for a, b in zip(speed, sc)),
         f"{med([a / b for a, b in zip(speed, sc)]):.2f}", ">= 0.9"],
        ["4 heavy designs, 1 worker x 1 numba thread, s", fmt(col["four 1 1"]), f"{med(col['four 1 1']):.2f}", ""],
        ["4 heavy designs, 2 workers (1 thread each), s", fmt(col["four 2 1"]), f"{med(col['four 2 1']):.2f}",
         "falls"],
        ["  ratio 1 -> 2 workers; / the machine's scaling", fmt(four),
         f"{med(four):.2f}x; {med([a / b for a, b in zip(four, sc)]):.2f}", ""],
        ["  designs the rule split (of 4) on 1; 2 workers",
         "; ".join(" / ".join(str(x) for x in col[f"four {w} split"]) for w in (1, 2)), "", ""]]


def main() -> None:
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3, help="rounds, each with the machine's scaling beside the "
                    "sweeps (default 3): a busy neighbour skews single runs; the tables give the median")
    ap.add_argument("--quick", action="store_true", help="only the goal's figures (the machine's scaling, the sweep "
                    "on 1 x 1 thread and on --workers 2, the four designs on 1 and 2 workers)")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench-design-"))
    rounds, overhead, single = [], {}, None
    t_start = time.perf_counter()
    try:
        for k in range(args.rounds):
            rounds.append(one_round(tmp, args.quick))
            print(f"round {k + 1}: " + ", ".join(f"{key.split(' (')[0]} {v:.2f}" if isinstance(v, float) else
                                                 f"{key} {v}" for key, v in rounds[-1].items()
                                                 if not key.endswith("start_s")), flush=True)
        if not args.quick:
            for grid in (20, 40):
                spec = {"variables": {"geometry.base_side": [0.9, 1.1], "geometry.platform_side": [0.5, 0.7]},
                        "objectives": {}, "method": "grid", "grid": grid}
                overhead[grid * grid] = min(sweep(spec, tmp / f"empty{grid}", workers=2)["evaluation_s"]
                                            for _ in range(2))
            single = one_design()
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print_table(f"The cores' use, the goal's figures ({args.rounds} interleaved rounds: per round and median; "
                "sweep seconds from the call to the last design's row, cold workers)",
                ["figure", "per round", "median", "goal"], goal_table(rounds))
    if not args.quick:
        col = {k: [r[k] for r in rounds] for k in rounds[0]}
        labels = [SERIAL, DEFAULT] + [e[0] for e in EXTRA] + [EXTERNAL, CLI]
        print_table("All configurations: the 27-design grid at (0.08, 0.04) (+ the prototype), seconds",
                    ["configuration", "best s", "median s", "designs per minute (median)", "cluster start s"],
                    [[k, min(col[k]), med(col[k]), 60.0 * DESIGNS / med(col[k]),
                      f"{med(col[k + ' start_s']):.2f}" if k + " start_s" in col else "-"] for k in labels])
        (n1, t1), (n2, t2) = sorted(overhead.items())
        w1, w2, ext = med(col[EXTRA[0][0]]), med(col[DEFAULT]), med(col[EXTERNAL])
        unsplit = [a / b for a, b in zip(col["four 1 0"], col["four 2 0"])]
        print_table("Other figures (medians)", ["figure", "measured", "goal"], [
            ["speed-up --workers 1 -> --workers 2", f"{w1 / w2:.2f}x", ""],
            ["4 heavy designs with one task each: 1 -> 2 workers, s",
             f"{med(col['four 1 0']):.2f} -> {med(col['four 2 0']):.2f} ({med(unsplit):.2f}x)", ""],
            ["Dask overhead per design (no objective; 400 -> 1600 designs, 2 workers)",
             f"{1e3 * (t2 - t1) / (n2 - n1):.2f} ms ({1e3 * t2 / n2:.2f} ms with the start)", "<= 20 ms"],
            ["one design, four objectives, (0.04, 0.02): 2 threads / 1 thread",
             f"{single[2]['seconds']:.2f} / {single[1]['seconds']:.2f} s", "<= 10 s"],
            ["  its parts (2 threads): workspace / usable / mean condition / peak effort",
             f"{single[2]['workspace_s']:.2f} / {single[2]['usable_s']:.2f} / {single[2]['mean_s']:.2f} / "
             f"{single[2]['peak_effort_s']:.3f} s", ""],
            ["dask scheduler + 2 workers over TCP vs LocalCluster --workers 2", f"{ext:.2f} vs {w2:.2f} s "
             f"({ext / w2 - 1:+.1%})", "within 10 %"]])
    print(f"\n(the benchmark took {time.perf_counter() - t_start:.0f} s)")
    write_json("design_quick" if args.quick else "design",
               {"rounds": rounds, "overhead_s": overhead, "one_design": single})


if __name__ == "__main__":                      # the LocalCluster's worker processes are spawned: import-safe
    main()
