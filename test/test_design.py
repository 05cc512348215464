"""`upu5dof design` (upu5dof_ros.sweep) against independent checks: the Pareto set by brute force, `volume` by
`upu5dof workspace` and `peak_effort` by `upu5dof inverse` run for the design's own parameter file, the usable-cell
kernel by analysis.design.usable, identical results on 1 and 2 workers and on a `dask scheduler` plus `dask worker`
processes started here, a resume after SIGKILL, and one line with exit code 2 for every bad input.

Coarse grids keep it fast: resolution (0.16, 0.08) or (0.08, 0.04), 2 x 2 grids, NSGA-II with 4 designs x 2
generations; the task is three waypoints of trajectories.DEMO_PATH.
"""
import csv
import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import psutil
import pytest

from upu5dof_ros.analysis import design as adesign
from upu5dof_ros.analysis import workspace as ws
from upu5dof_ros.analysis.report import workspace_summary
from upu5dof_ros.cli import main
from upu5dof_ros.config import settings_from_values
from upu5dof_ros.sweep.evaluate import EvaluationJob, evaluate_design, usable_volume
from upu5dof_ros.core.trajectories import DEMO_PATH, PAPER_WRENCH

ROOT = Path(__file__).resolve().parent.parent
OBJECTIVES = {"volume": "max", "usable_volume": "max", "mean_condition": "min", "peak_effort": "min"}
CONSTRAINTS = {"min_leg_distance": 0.05, "angle_limit": 1.0472}
TASK = DEMO_PATH[:3]


def write_spec(folder: Path, name="spec.yaml", **over) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "task.yaml").write_text(json.dumps({"waypoints": TASK.tolist()}))
    spec = {"variables": {"geometry.base_side": [0.9, 1.1], "geometry.platform_side": [0.5, 0.7]},
            "objectives": OBJECTIVES, "constraints": CONSTRAINTS, "method": "grid", "grid": 2,
            "resolution": [0.16, 0.08], "task": "task.yaml", **over}
    path = folder / name
    path.write_text(json.dumps(spec))                  # JSON is YAML
    return path


def run_cli(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def sweep(capsys, spec, out, *extra):
    code, stdout, err = run_cli(capsys, "design", spec, "--out", out, "--json", *extra)
    assert code == 0, err
    return json.loads(stdout)


def read_csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def by_id(rows):
    return {r["id"]: r for r in rows}


def brute_force_front(rows, objectives):
    """ids of the ok rows that no other ok row dominates (double loop, every objective as min)."""
    ok = [r for r in rows if r["status"] == "ok"]
    sign = {k: -1.0 if s == "max" else 1.0 for k, s in objectives.items()}
    vec = [[sign[k] * float(r[k]) for k in objectives] for r in ok]
    front = set()
    for i, a in enumerate(vec):
        dominated = any(all(b[k] <= a[k] for k in range(len(a))) and any(b[k] < a[k] for k in range(len(a)))
                        for j, b in enumerate(vec) if j != i)
        if not dominated:
            front.add(ok[i]["id"])
    return front


def assert_same_results(a, b, columns):
    """The same designs with the same values (objectives to 1e-12), status and reason; `seconds` may differ."""
    assert set(a) == set(b)
    for i in a:
        for c in columns:
            x, y = a[i][c], b[i][c]
            if c == "seconds":
                continue
            if c in ("id", "status", "reason"):
                assert x == y, (i, c)
            elif x == "" or y == "":
                assert x == y, (i, c)
            else:
                assert float(x) == pytest.approx(float(y), rel=1e-12, abs=1e-12), (i, c)


def parameter_file(path: Path, values: dict) -> Path:
    tree = {}
    for name, v in values.items():
        node = tree
        *parents, leaf = name.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = float(v)
    path.write_text(json.dumps({"/**": {"ros__parameters": tree}}))
    return path


@pytest.fixture(scope="module")
def grid_run(tmp_path_factory):
    """The 2 x 2 grid with all four objectives at (0.16, 0.08), on one worker (in-process CLI)."""
    folder = tmp_path_factory.mktemp("grid")
    spec = write_spec(folder)
    out = folder / "out"
    assert main(["design", str(spec), "--out", str(out), "--json", "--workers", "1"]) == 0
    return folder, spec, out


def test_grid_sweep_files_and_pareto_set_against_brute_force(grid_run, capsys):
    folder, spec, out = grid_run
    rows = read_csv(out / "designs.csv")
    assert list(rows[0]) == ["id", "geometry.base_side", "geometry.platform_side", *OBJECTIVES, *CONSTRAINTS,
                             "status", "reason", "seconds"]
    assert len(rows) == 4 and len(by_id(rows)) == 4
    assert {(float(r["geometry.base_side"]), float(r["geometry.platform_side"])) for r in rows} == \
        {(0.9, 0.5), (0.9, 0.7), (1.1, 0.5), (1.1, 0.7)}
    assert all(r["status"] == "ok" and float(r["seconds"]) > 0 for r in rows)
    assert all(float(r["min_leg_distance"]) == 0.05 and float(r["angle_limit"]) == 1.0472 for r in rows)
    front = brute_force_front(rows, OBJECTIVES)
    assert 0 < len(front) < 4                         # some design is dominated: the check is not empty
    assert {r["id"] for r in read_csv(out / "pareto.csv")} == front
    # resume of a finished sweep: nothing evaluated again, the same summary (and the JSON's Pareto rows)
    r = sweep(capsys, spec, out, "--resume", "--workers", "1")
    assert r["designs"] == 4 and r["feasible"] == 4 and r["workers"] == 1 and r["seconds"] > 0
    assert {p["id"] for p in r["pareto"]} == front
    assert read_csv(out / "designs.csv") == rows
    proto = read_csv(out / "prototype.csv")
    assert len(proto) == 1 and proto[0]["id"] == "prototype" and proto[0]["status"] == "ok"
    assert float(proto[0]["geometry.base_side"]) == 1.0 and float(proto[0]["geometry.platform_side"]) == 0.6
    assert (out / "pareto.png").stat().st_size > 20_000
    assert json.loads((out / "spec.json").read_text())["spec"]["task_poses"] == TASK.tolist()


def test_volume_and_peak_effort_equal_workspace_and_inverse_for_the_designs_parameters(grid_run, capsys, tmp_path):
    folder, spec, out = grid_run
    row = next(r for r in read_csv(out / "designs.csv") if float(r["geometry.base_side"]) == 1.1
               and float(r["geometry.platform_side"]) == 0.5)
    cfg = parameter_file(tmp_path / "design.yaml", {k: row[k] for k in ("geometry.base_side",
                                                                       "geometry.platform_side")})
    code, stdout, err = run_cli(capsys, "workspace", "--config", cfg, "--resolution", 0.16, 0.08, "--angle-limit",
                                1.0472, "--min-leg-distance", 0.05, "--json")
    assert code == 0, err
    assert float(row["volume"]) == json.loads(stdout)["volume_m3"]
    assert float(row["usable_volume"]) <= float(row["volume"])
    peaks = []
    for q in TASK:
        code, stdout, err = run_cli(capsys, "inverse", "--config", cfg, "--q", *q, "--wrench", -20000, 30000, 60000,
                                    -300, -300, 1000, "--json")
        assert code == 0, err
        peaks.append(max(abs(x) for x in json.loads(stdout)["actuators"]["effort"][:3]))
    assert float(row["peak_effort"]) == pytest.approx(max(peaks), rel=1e-9)


def test_usable_volume_kernel_equals_design_usable():
    s = settings_from_values({"geometry.base_side": 1.1, "geometry.platform_side": 0.5})
    opts = ws.WorkspaceOptions(cone_limit=1.0472, min_leg_distance=0.05)
    study, _ = workspace_summary(s, opts, [0.16, 0.08])
    g = study.grids[-1]
    for threshold in (12.0, 20.0, 40.0, 1000.0):
        mask, cond = adesign.usable(s.geometry, s.limits, g, threshold, opts)
        assert usable_volume(s.geometry, s.limits, g, threshold, opts) == float(mask.sum()) * g.h**3
    assert 0 < mask.sum() <= g.inside.sum()


def test_a_design_that_raises_is_failed_with_the_reason_and_an_empty_workspace_is_infeasible():
    job = EvaluationJob(base={}, objectives=("volume", "peak_effort"), constraints=CONSTRAINTS,
                        resolution=(0.16, 0.08), task_poses=TASK.copy(), task_wrench=PAPER_WRENCH)
    r = evaluate_design({"limits.leg_min": 1.4}, job)
    assert r["status"] == "failed" and "GeometryError" in r["reason"] and "leg_min < leg_max" in r["reason"]
    assert r["volume"] is None and r["seconds"] >= 0
    r = evaluate_design({"limits.leg_max": 1.0001}, replace(job, objectives=("volume",)))
    assert r["status"] == "infeasible" and r["reason"] == "empty workspace under the constraints"
    r = evaluate_design({}, replace(job, objectives=()))
    assert r == {"status": "ok", "reason": "", "seconds": r["seconds"]}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def wait_for_port(port: int, timeout: float = 60.0) -> None:
    """Until something listens on 127.0.0.1:port (a scheduler started on a busy machine takes seconds)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1.0):
                return
        except OSError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def descendants(*procs):
    out = []
    for p in procs:
        try:
            out += [p.pid] + [c.pid for c in psutil.Process(p.pid).children(recursive=True)]
        except psutil.NoSuchProcess:
            pass
    return out


def stop(procs, pids, timeout=20.0):
    """SIGTERM the started processes one after the other (by pid; workers before their scheduler), SIGKILL one
    that does not end in time; then the pids of `pids` still alive (they are killed too)."""
    deadline = time.monotonic() + timeout
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=5)
    alive = [pid for pid in pids if psutil.pid_exists(pid) and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE]
    while alive and time.monotonic() < deadline:
        time.sleep(0.2)
        alive = [pid for pid in alive if psutil.pid_exists(pid)
                 and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE]
    left = list(alive)
    for pid in alive:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return left


NSGA = dict(method="nsga2", population=4, generations=2, seed=3, resolution=[0.16, 0.08],
            objectives={"volume": "max", "peak_effort": "min"},
            variables={"geometry.base_side": [0.8, 1.2], "limits.leg_min": [0.95, 1.45]})


def test_same_results_on_1_and_2_workers_and_on_a_separately_started_scheduler(grid_run, capsys, tmp_path):
    spec = write_spec(tmp_path / "nsga", **NSGA)
    one = sweep(capsys, spec, tmp_path / "one", "--workers", "1")
    two = sweep(capsys, spec, tmp_path / "two", "--workers", "2")
    assert one["workers"] == 1 and two["workers"] == 2
    rows = read_csv(tmp_path / "one" / "designs.csv")
    assert 4 < len(rows) <= 8                         # 2 generations of 4 (a repeated design is evaluated once)
    assert {r["status"] for r in rows} == {"ok", "infeasible"}
    assert all("task poses unreachable" in r["reason"] for r in rows if r["status"] == "infeasible")
    assert {p["id"] for p in one["pareto"]} == brute_force_front(rows, NSGA["objectives"])
    columns = list(rows[0])
    assert_same_results(by_id(rows), by_id(read_csv(tmp_path / "two" / "designs.csv")), columns)
    strip = lambda front: [{k: v for k, v in p.items() if k != "seconds"} for p in front]  # noqa: E731
    assert strip(one["pareto"]) == strip(two["pareto"])
    port = free_port()
    env = {**os.environ, "PYTHONPATH": str(ROOT), "NUMBA_NUM_THREADS": "1"}
    dask = [sys.executable, "-m", "dask"]
    sched = subprocess.Popen(dask + ["scheduler", "--host", "127.0.0.1", "--port", str(port), "--dashboard-address",
                                     "127.0.0.1:0", "--no-dashboard", "--idle-timeout", "120"], cwd=ROOT, env=env,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    workers = subprocess.Popen(dask + ["worker", f"tcp://127.0.0.1:{port}", "--nworkers", "2", "--nthreads", "1",
                                       "--host", "127.0.0.1", "--no-dashboard", "--death-timeout", "60"], cwd=ROOT,
                               env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    procs = [workers, sched]
    try:
        wait_for_port(port)                          # then the command's own 5 s connect timeout applies
        address = f"tcp://127.0.0.1:{port}"
        far = sweep(capsys, spec, tmp_path / "far", "--scheduler", address, "--workers", "2")
        assert far["workers"] == 2
        assert_same_results(by_id(rows), by_id(read_csv(tmp_path / "far" / "designs.csv")), columns)
        folder, grid_spec, grid_out = grid_run                 # the grid of the fixture too
        g = sweep(capsys, grid_spec, tmp_path / "far_grid", "--scheduler", address, "--workers", "2")
        assert g["workers"] == 2
        grid_rows = read_csv(grid_out / "designs.csv")
        assert_same_results(by_id(grid_rows), by_id(read_csv(tmp_path / "far_grid" / "designs.csv")),
                            list(grid_rows[0]))
        pids = descendants(*procs)
        assert len(pids) >= 4                           # scheduler, the worker command, its nannies' workers
    finally:
        pids = descendants(*procs)
        left = stop(procs, pids)
    assert left == [], f"processes left behind: {left}"


def test_resume_after_sigkill_loses_nothing_and_repeats_nothing(tmp_path):
    spec = write_spec(tmp_path, grid=3, objectives={"volume": "max", "usable_volume": "max"})
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "upu5dof_ros.cli", "design", str(spec), "--out", str(out), "--workers", "1",
           "--json"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    csv_path = out / "designs.csv"
    deadline = time.monotonic() + 60
    pids = []
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            pids = descendants(proc) or pids
            if csv_path.is_file() and csv_path.read_text().count("\n") >= 3:       # header + 2 rows
                break
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before it could be killed"
        pids = descendants(proc)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        left = stop([proc], pids)
    assert left == [], f"processes left behind after the kill: {left}"
    text = csv_path.read_text()
    lines = text.splitlines(keepends=True)
    finished = lines[1:] if text.endswith("\n") else lines[1:-1]
    assert len(finished) >= 2
    with open(csv_path, "a") as fh:                       # a last line cut short by the kill
        fh.write(finished[-1][:25])
    r = subprocess.run(cmd[:-1] + ["--resume", "--json"], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    after = csv_path.read_text().splitlines(keepends=True)
    assert after[1:1 + len(finished)] == finished           # kept byte for byte: not evaluated again
    rows = read_csv(csv_path)
    assert len(rows) == 9 and len(by_id(rows)) == 9         # every design once, none lost, none repeated
    assert json.loads(r.stdout)["designs"] == 9


@pytest.mark.parametrize("content, match", [
    ({"variables": {"geometry.base_sid": [0.8, 1.2]}, "objectives": {"volume": "max"}},
     "unknown variable 'geometry.base_sid'"),
    ({"variables": {"geometry.base_side": [0.8, 1.2]}, "objectives": {"speed": "max"}}, "unknown objective 'speed'"),
    ({"variables": {"geometry.base_side": [1.4, 0.8]}, "objectives": {"volume": "max"}},
     "geometry.base_side: min 1.4 must be below max 0.8"),
    ({"variables": {"joint_names": [0, 1]}, "objectives": {"volume": "max"}}, "unknown variable 'joint_names'"),
    ({"variables": {"geometry.base_side": [0.8, 1.2]}, "objectives": {"volume": "up"}}, "must be max or min"),
    ({"variables": {"geometry.base_side": [0.8, 1.2]}, "objectives": {}}, "nsga2 needs at least one objective"),
    ({"variables": {"geometry.base_side": [0.8, 1.2]}, "objectives": {"volume": "max"},
      "resolution": [0.02, 0.04]}, "coarse to fine"),
    ({"variables": {"geometry.base_side": [0.8, 1.2]}, "objectives": {"volume": "max"}, "constraints":
      {"min_leg_dist": 0.1}}, "unknown constraint 'min_leg_dist'"),
    ({"variables": {"geometry.base_side": [0.8, 1.2]}, "objectives": {"volume": "max"}, "grids": 3},
     r"unknown key\(s\) grids"),
    ({"variables": {"geometry.base_side": [0.8, 1.2]}, "objectives": {"volume": "max"}, "task": "missing.yaml"},
     "task: cannot read"),
    ({"variables": {"geometry.base_side": [0.8, 1.2]}}, "missing 'objectives'"),
    ("variables: [unclosed\n", "not a YAML file"),
    ("\x00\x01\xff\xfe", "not a YAML file"),
    ("just text\n", "must be a mapping"),
])
def test_bad_spec_gives_one_line_and_exit_2(tmp_path, capsys, content, match):
    spec = tmp_path / "spec.yaml"
    if isinstance(content, dict):
        spec.write_text(json.dumps(content))
    else:
        spec.write_bytes(content.encode("latin-1"))
    code, out, err = run_cli(capsys, "design", spec, "--out", tmp_path / "out")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and err.startswith("upu5dof: error:") and "Traceback" not in err
    assert re.search(match, err), err
    assert not (tmp_path / "out").exists()


def test_unreachable_scheduler_fails_within_10_s_with_one_line(tmp_path, capsys):
    t0 = time.monotonic()
    code, out, err = run_cli(capsys, "design", write_spec(tmp_path), "--out", tmp_path / "out", "--scheduler",
                             f"tcp://127.0.0.1:{free_port()}")
    assert time.monotonic() - t0 < 10.0
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    assert err.startswith("upu5dof: error: cannot reach the Dask scheduler at tcp://127.0.0.1:")
    assert not (tmp_path / "out").exists()


def test_existing_directory_and_resume_with_another_spec_are_refused(grid_run, capsys, tmp_path):
    folder, spec, out = grid_run
    code, _, err = run_cli(capsys, "design", spec, "--out", out)
    assert code == 2 and "exists: add --resume" in err and len(err.splitlines()) == 1
    other = write_spec(tmp_path, grid=3)
    code, _, err = run_cli(capsys, "design", other, "--out", out, "--resume")
    assert code == 2 and "--resume: the spec differs" in err and "spec.grid" in err and len(err.splitlines()) == 1
    cfg = parameter_file(tmp_path / "c.yaml", {"limits.leg_max": 1.35})
    code, _, err = run_cli(capsys, "design", spec, "--out", out, "--resume", "--config", cfg)
    assert code == 2 and "--config" in err and len(err.splitlines()) == 1
    (tmp_path / "empty").mkdir()
    code, _, err = run_cli(capsys, "design", spec, "--out", tmp_path / "empty", "--resume")
    assert code == 2 and "spec.json not found" in err
    code, _, err = run_cli(capsys, "design", spec, "--out", tmp_path / "x", "--workers", "0")
    assert code == 2 and "--workers must be >= 1" in err
