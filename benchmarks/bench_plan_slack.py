"""The planner's slack: how much of a planned motion is at a limit, before and after the re-timing.

For N seeded random paths (2..6 waypoints around home) on the default machine (msg_config defaults) and on the example
mass model under drives where velocity, acceleration and effort all bind (bench_planning.LIMITS), each path is
planned twice in this process: toppra's profile as it was (plan_path(..., retime=False): s_ddot constant per grid
interval) and the re-timed one (the default: s_ddot linear in s per interval, core/planning/retime.py). From the
1 kHz samples: the share of samples with some drive's velocity, acceleration or effort within 1 % of its limit
(min / median over the paths; the goal: >= 95 %), the largest sample over its limit, the duration ratio
new / old, and the planning time of both (one call each, median over the paths: rough, the shared machine's noise
included; the goal is bench_planning.py's 100 ms). Then bench_planning's 6-waypoint example path, timed old and new
side by side (median of 5 alternating calls).

Run: .venv/bin/python benchmarks/bench_plan_slack.py [--paths 20]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from benchmarks._common import print_table, write_json  # noqa: E402
from benchmarks.bench_planning import EXAMPLE, LIMITS, WAYPOINTS  # noqa: E402
from upu5dof_ros.config import load_settings  # noqa: E402
from upu5dof_ros.core.errors import PathRefusedError  # noqa: E402
from upu5dof_ros.core.planning.plan import plan_path  # noqa: E402

HOME = np.array([0.15, 0.0, 0.2, 0.0, 1.1])
NEAR = 0.01


def ratios(smp, limits) -> np.ndarray:
    """(k, 15): |velocity|, |acceleration|, |effort[:5]| over their limits."""
    return np.hstack([np.abs(smp.velocity) / limits.array("velocity"),
                      np.abs(smp.acceleration) / limits.array("acceleration"),
                      np.abs(smp.effort[:, :5]) / limits.array("effort")])


def timed_plan(settings, limits, waypoints, retime: bool):
    t0 = time.perf_counter()
    plan = plan_path(settings.geometry, settings.limits, limits, settings.mass, waypoints, retime=retime)
    return plan, time.perf_counter() - t0


def run_case(settings, limits, count: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    rows = []
    while len(rows) < count:
        w = HOME + rng.uniform(-1.0, 1.0, (int(rng.integers(2, 7)), 5)) * [0.15, 0.15, 0.15, 0.06, 0.06]
        try:
            old, t_old = timed_plan(settings, limits, w, retime=False)
        except PathRefusedError:
            continue
        new, t_new = timed_plan(settings, limits, w, retime=True)
        r_old, r_new = ratios(old.sample(1000.0), limits), ratios(new.sample(1000.0), limits)
        rows.append([np.mean(r_old.max(axis=1) >= 1 - NEAR), np.mean(r_new.max(axis=1) >= 1 - NEAR),
                     r_old.max(), r_new.max(), new.duration / old.duration, t_old, t_new])
    a = np.array(rows)
    return {"paths": count, "share_old_min": a[:, 0].min(), "share_old_median": float(np.median(a[:, 0])),
            "share_new_min": a[:, 1].min(), "share_new_median": float(np.median(a[:, 1])),
            "worst_old": a[:, 2].max(), "worst_new": a[:, 3].max(),
            "duration_ratio_min": a[:, 4].min(), "duration_ratio_median": float(np.median(a[:, 4])),
            "duration_ratio_max": a[:, 4].max(),
            "plan_ms_old_median": 1e3 * float(np.median(a[:, 5])),
            "plan_ms_new_median": 1e3 * float(np.median(a[:, 6]))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--paths", type=int, default=20, help="random paths per machine")
    args = ap.parse_args()
    default, example = load_settings(ROOT / "msg_config" / "upu5dof.yaml"), load_settings(EXAMPLE)
    plan_path(default.geometry, default.limits, default.actuator_limits, default.mass, WAYPOINTS)   # warm
    cases = {"defaults": run_case(default, default.actuator_limits, args.paths, 28),
             "example mass, mixed drives": run_case(example, LIMITS, args.paths, 28)}
    print_table(f"Samples within 1 % of a limit, {args.paths} random paths per machine, 1 kHz (before -> after)",
                ["machine", "share min", "share median", "largest sample / limit", "duration after / before",
                 "plan ms (median)"],
                [[k, f"{c['share_old_min']:.3f} -> {c['share_new_min']:.3f}",
                  f"{c['share_old_median']:.3f} -> {c['share_new_median']:.3f}",
                  f"{c['worst_old']:.5f} -> {c['worst_new']:.5f}",
                  f"{c['duration_ratio_min']:.4f} .. {c['duration_ratio_median']:.4f} .. "
                  f"{c['duration_ratio_max']:.4f}",
                  f"{c['plan_ms_old_median']:.1f} -> {c['plan_ms_new_median']:.1f}"] for k, c in cases.items()])
    times = {False: [], True: []}
    for k in range(10):                             # alternating, so that both see the same machine
        times[bool(k % 2)].append(timed_plan(example, LIMITS, WAYPOINTS, retime=bool(k % 2))[1])
    old, new = (1e3 * float(np.median(times[r])) for r in (False, True))
    print_table("bench_planning's 6-waypoint path (velocity, acceleration, effort), median of 5 calls each",
                ["profile", "plan ms"], [["toppra's (before)", old], ["re-timed (now)", new],
                                         ["ratio", new / old]])
    write_json("plan_slack", {"cases": cases, "example_plan_ms_old": old, "example_plan_ms_new": new})


if __name__ == "__main__":
    main()
