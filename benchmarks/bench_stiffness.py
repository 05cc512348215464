"""Stiffness (core.stiffness): one pose's figures per call and the report's workspace map, the kernel path
(core.kernels.stiffness) side by side with the previous numpy implementation (test/stiffness_numpy.py) in one run.

1. One pose, CPU time per call (the best of --repeat runs of --number calls each, the two paths' runs
   interleaved): stiffness_at on a solved pose (the stiffness part: K at o and at the tip, C_tool, the weakest
   direction; with the paper's load at the tip also the load term and the deflection), stiffness(q) in one call,
   and solve_inverse alone (the chain the numpy path starts from). Goal: the stiffness part <= 10 us.
2. stiffness_batch per pose (20 000 poses around home; CPU time over both cores, and wall time).
3. The report's map (analysis.stiffness_map over the usable cells of the 2 cm grid, no load) against the workspace
   volume it is drawn on (analysis.design.volume_study at (0.04, 0.02): `upu5dof workspace --resolution 0.04 0.02`,
   the report's first two levels); wall and CPU time, the best of --map-repeat runs. Goal: the map <= 2x the
   volume.

The machine's load is printed and saved with the figures (other processes share the cores: compare the ratios).
Run: .venv/bin/python benchmarks/bench_stiffness.py [--repeat 40] [--number 250] [--n 20000] [--map-repeat 2]
"""
from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "test")]
from benchmarks._common import print_table, write_json  # noqa: E402
from stiffness_numpy import numpy_stiffness, numpy_stiffness_at, numpy_stiffness_batch  # noqa: E402
from upu5dof_ros.analysis import design  # noqa: E402
from upu5dof_ros.analysis import workspace as ws  # noqa: E402
from upu5dof_ros.analysis.stiffness_map import stiffness_map  # noqa: E402
from upu5dof_ros.config import load_settings  # noqa: E402
from upu5dof_ros.core.backend import backend  # noqa: E402
from upu5dof_ros.core.solve import solve_inverse  # noqa: E402
from upu5dof_ros.core.stiffness import N_PER_UM, stiffness, stiffness_at, stiffness_batch  # noqa: E402
from upu5dof_ros.core.trajectories import PAPER_WRENCH  # noqa: E402

GOAL_US = 10.0
GOAL_MAP_RATIO = 2.0


def map_poses(n: int, seed: int = 0) -> np.ndarray:
    """n poses around home (regular: alpha and lambda kept off the singular slice)."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.05, 0.4, n), rng.uniform(-0.3, 0.3, n), rng.uniform(0.05, 0.4, n),
                            rng.uniform(-0.1, 0.1, n), rng.uniform(1.0, 1.2, n)])


def best_cpu_us(fns, repeat: int, number: int) -> list:
    """The smallest CPU time per call (us) of each function over `repeat` runs of `number` calls, the functions'
    runs interleaved (so that a busy spell of the machine falls on both sides of a comparison), after a warm-up."""
    best = [math.inf] * len(fns)
    for fn in fns:
        fn()
    for _ in range(repeat):
        for k, fn in enumerate(fns):
            t0 = time.process_time()
            for _ in range(number):
                fn()
            best[k] = min(best[k], (time.process_time() - t0) / number)
    return [b * 1e6 for b in best]


def best_s(fn, repeat: int) -> tuple[float, float]:
    """The smallest wall and the smallest CPU time (s, over every thread: the parallel kernels use both cores) of
    `repeat` calls. On a busy machine the wall time includes the waits for a core; the CPU time does not."""
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return min(wall), min(cpu)


def machine_load() -> dict:
    """The load average and the busiest processes (`ps aux --sort=-%cpu | head -6`) at this moment."""
    try:
        top = subprocess.run(["ps", "aux", "--sort=-%cpu"], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        top = ""
    return {"loadavg": list(os.getloadavg()), "cpus": os.cpu_count(),
            "top": [line[:160] for line in top.splitlines()[:6]]}


def one_pose_rows(settings, args) -> list:
    geom, model, tool = settings.geometry, settings.stiffness, settings.bodies.tool
    q = np.array(settings.home)
    sol = solve_inverse(geom, q)
    r = sol.ik.R @ np.asarray(tool.offset)
    tip_load = np.r_[PAPER_WRENCH[:3], PAPER_WRENCH[3:] - np.cross(r, PAPER_WRENCH[:3])]   # the paper's, at the tip
    for W in (None, tip_load):                       # the two paths agree before they are timed
        a, b = stiffness(geom, model, tool, q, W), numpy_stiffness(geom, model, tool, q, W)
        assert np.allclose(a.C_tool, b.C_tool, rtol=1e-9, atol=1e-9 * np.abs(b.C_tool).max())

    def one(*fns):
        return best_cpu_us(fns, args.repeat, args.number)
    cases = [("stiffness_at(solution): K_o, K_tool, C_tool, weakest", lambda f: lambda: f(sol, model, tool),
              numpy_stiffness_at, stiffness_at),
             ("stiffness_at(solution, wrench at the tip): + load term, deflection",
              lambda f: lambda: f(sol, model, tool, tip_load), numpy_stiffness_at, stiffness_at),
             ("stiffness(q)", lambda f: lambda: f(geom, model, tool, q), numpy_stiffness, stiffness),
             ("stiffness(q, wrench at the tip)", lambda f: lambda: f(geom, model, tool, q, tip_load),
              numpy_stiffness, stiffness)]
    rows = []
    for name, call, old, new in cases:
        t_old, t_new = one(call(old), call(new))
        rows.append([name, t_old, t_new, t_old / t_new])
    t, = one(lambda: solve_inverse(geom, q))
    rows.append(["solve_inverse (the chain the numpy path starts from)", t, float("nan"), float("nan")])
    return rows


def batch_rows(settings, args) -> list:
    geom, model, tool = settings.geometry, settings.stiffness, settings.bodies.tool
    Q = map_poses(args.n)
    load = np.array(PAPER_WRENCH)
    rows = []
    for name, W in (("stiffness_batch", None), ("stiffness_batch with the wrench", load)):
        new = np.array(best_s(lambda: stiffness_batch(geom, model, tool, Q, W), args.repeat)) / len(Q) * 1e6
        old = np.array(best_s(lambda: numpy_stiffness_batch(geom, model, tool, Q, W), args.repeat)) / len(Q) * 1e6
        for k, clock in ((1, "CPU"), (0, "wall")):
            rows.append([f"{name}, {len(Q)} poses, per pose ({clock})", old[k], new[k], old[k] / new[k]])
    return rows


def map_rows(settings, args) -> tuple[list, dict]:
    """The workspace volume at (0.04, 0.02) and the stiffness map over its usable 2 cm cells (as the report)."""
    geom, lim, model, tool = settings.geometry, settings.limits, settings.stiffness, settings.bodies.tool
    opts = ws.WorkspaceOptions()
    design.volume_study(geom, lim, (0.08,), opts)                   # warm-up (kernel cache) on a coarse grid
    out = {}
    t_vol = best_s(lambda: out.__setitem__("study", design.volume_study(geom, lim, (0.04, 0.02), opts)),
                   args.map_repeat)
    grid = out["study"].grids[-1]
    t_use = best_s(lambda: out.__setitem__("usable", design.usable(geom, lim, grid, lim.max_condition)), 1)
    cells = out["usable"][0]
    witnesses = grid.witness[cells]
    stiffness_map(geom, model, tool, grid, cells)                   # warm-up
    t_new = best_s(lambda: out.__setitem__("map", stiffness_map(geom, model, tool, grid, cells)), args.map_repeat)
    t_old = best_s(lambda: numpy_stiffness_batch(geom, model, tool, witnesses), args.map_repeat)
    smap = out["map"]
    rows = [[name, t[0], t[0] / t_vol[0], t[1], t[1] / t_vol[1]] for name, t in (
        ("workspace volume, volume_study (0.04, 0.02)", t_vol),
        (f"usable cells (design.usable at condition {lim.max_condition:g}; shared with the clearance map)", t_use),
        (f"stiffness map, {int(cells.sum())} usable cells (kernel batch)", t_new),
        ("the same witnesses through the numpy batch (the previous map)", t_old))]
    info = {"cells": int(cells.sum()), "volume_m3": out["study"].volume,
            "min_N_per_um": smap.worst / N_PER_UM, "median_N_per_um": smap.median / N_PER_UM}
    return rows, info


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=40, help="timing runs; the best is reported")
    ap.add_argument("--number", type=int, default=250, help="calls per timing run (one-pose rows)")
    ap.add_argument("--n", type=int, default=20_000, help="poses of the batch rows")
    ap.add_argument("--map-repeat", type=int, default=2, help="runs of the volume and of the map; the best")
    ap.add_argument("--skip-map", action="store_true", help="leave out the workspace map (part 3)")
    args = ap.parse_args()
    settings = load_settings(None)
    load_before = machine_load()
    single = one_pose_rows(settings, args)
    batch = batch_rows(settings, args)
    maps, info = ([], {}) if args.skip_map else map_rows(settings, args)
    load_after = machine_load()
    home = stiffness(settings.geometry, settings.stiffness, settings.bodies.tool, settings.home)
    print(f"kernels: {backend()}; home: weakest tip stiffness {home.min_translational_stiffness / N_PER_UM:.4g} N/um")
    print(f"load average {load_before['loadavg'][0]:.2f} before, {load_after['loadavg'][0]:.2f} after, "
          f"{load_before['cpus']} CPUs; busiest processes at the start:")
    print("\n".join("    " + line for line in load_before["top"]))
    print_table("Stiffness, one pose and per pose of a batch (us)", ["what", "numpy", "kernel", "numpy / kernel"],
                single + batch)
    met = max(single[0][2], single[1][2]) <= GOAL_US
    print(f"\nstiffness part (stiffness_at, with and without the load) {single[0][2]:.3g} / {single[1][2]:.3g} us: "
          f"goal <= {GOAL_US:g} us {'met' if met else 'not met'}")
    payload = {"backend": backend(), "goal_us": GOAL_US, "goal_met": met, "repeat": args.repeat,
               "number": args.number, "n": args.n, "load_before": load_before, "load_after": load_after,
               "rows_us": {r[0]: {"numpy": r[1], "kernel": r[2]} for r in single + batch}}
    if maps:
        print_table(f"The report's stiffness map against the workspace volume ({info['cells']} cells)",
                    ["what", "wall s", "/ volume", "CPU s", "/ volume"], maps)
        ratio = max(maps[2][2], maps[2][4])
        verdict = "met" if ratio <= GOAL_MAP_RATIO else "not met"
        print(f"\nmap / volume {ratio:.3g} (the larger of wall and CPU): goal <= {GOAL_MAP_RATIO:g} {verdict} (the "
              f"previous map {max(maps[3][2], maps[3][4]):.3g}); smallest {info['min_N_per_um']:.3g} N/um, median "
              f"{info['median_N_per_um']:.3g} N/um")
        payload["map"] = {**info, "rows_s": {r[0]: {"wall": r[1], "cpu": r[3]} for r in maps}, "ratio": ratio,
                          "goal_ratio": GOAL_MAP_RATIO, "goal_met": ratio <= GOAL_MAP_RATIO}
    write_json("stiffness", payload)


if __name__ == "__main__":
    main()
