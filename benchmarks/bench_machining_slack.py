"""Machining plans on straight runs the feed does not cap: how much of each is at a limit, double-S against refined.

Programs on the default machine (msg_config defaults), planned twice side by side in this process: the double-S
alone (plan.REFINE = False) and refined to the time-optimal jerk-limited timing (the default; core/machining/
refine.py). From the 1 kHz samples, judged here as the issue judges them (not with the planner's own function):
each sample's most used limit, over the reported velocities and accelerations, the finite differences at the output
rate of the actuators, velocities and accelerations (the jerk) on either side, and the efforts. Printed: the share of
samples with a limit within 1 % of its bound (the goal: >= 95 %), the median sample's use, the largest (must stay
<= 1), the cycle time, and the planning time of each (one call each after a warm-up: rough, the shared machine's
noise included).

The programs: the docs' rapids (a 240 mm rapid along y, back, two diagonal rapids) with --exact-stop, the same at
FEDRAT/100000, one 240 mm rapid, a diagonal feed move with the tool axis turning, and seeded random straight moves
(3-4 moves each, --exact-stop, axes tilted up to 0.15 rad).

Run: .venv/bin/python benchmarks/bench_machining_slack.py [--random 6]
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
from upu5dof_ros.config import load_settings  # noqa: E402
from upu5dof_ros.core.machining import plan as machining_plan  # noqa: E402
from upu5dof_ros.core.machining.plan import MachiningRefusedError, plan_program  # noqa: E402
from upu5dof_ros.core.machining.program import read_apt  # noqa: E402

RAPIDS = ("UNITS/MM\nRAPID\nGOTO/100,-120,0,0,0,1\nRAPID\nGOTO/100,120,0,0,0,1\nRAPID\nGOTO/100,-120,0,0,0,1\n"
          "RAPID\nGOTO/40,0,-30,0,0,1\nRAPID\nGOTO/160,0,30,0,0,1\n")
PROGRAMS = {
    "rapids, exact stop": (RAPIDS, True),
    "rapids at FEDRAT/100000, exact stop": (RAPIDS.replace("RAPID", "FEDRAT/100000"), True),
    "one 240 mm rapid": ("UNITS/MM\nRAPID\nGOTO/100,-120,0,0,0,1\nRAPID\nGOTO/100,120,0,0,0,1\n", False),
    "diagonal, the axis turning": ("UNITS/MM\nFEDRAT/50000\nGOTO/60,-100,-20,0,0,1\n"
                                   "GOTO/150,90,25,0.1,0,0.995\n", False),
}


def uses(smp, limits) -> np.ndarray:
    """Each sample's most used limit (the issue's judgement, written here)."""
    vel, acc, jerk, eff = (limits.array(k) for k in ("velocity", "acceleration", "jerk", "effort"))
    u = np.maximum(np.max(np.abs(smp.velocity) / vel, axis=1), np.max(np.abs(smp.acceleration) / acc, axis=1))
    u = np.maximum(u, np.max(np.abs(smp.effort[:, :5]) / eff, axis=1))
    dt = np.diff(smp.t)[:, None]
    for x, lim in ((smp.actuators, vel), (smp.velocity, acc), (smp.acceleration, jerk)):
        d = np.max(np.abs(np.diff(x, axis=0)) / dt / lim, axis=1)
        u[:-1] = np.maximum(u[:-1], d)                  # the interval after the sample ...
        u[1:] = np.maximum(u[1:], d)                    # ... and the one before it
    return u


def random_programs(count: int, seed: int):
    rng = np.random.default_rng(seed)
    out = {}
    while len(out) < count:
        rapid = rng.random() < 0.5
        lines = ["UNITS/MM"] + ([] if rapid else ["FEDRAT/100000"])
        for _ in range(int(rng.integers(4, 6))):
            if rapid:
                lines.append("RAPID")
            p = [rng.uniform(40, 170), rng.uniform(-120, 120), rng.uniform(-30, 30)]
            t = rng.uniform(-0.15, 0.15, 2)
            n = np.array([t[0], t[1], 1.0]) / np.linalg.norm([t[0], t[1], 1.0])
            lines.append("GOTO/" + ",".join(f"{v:.4f}" for v in [*p, *n]))
        out[f"random {len(out)}"] = ("\n".join(lines) + "\n", True)
    return out


def plan(settings, text: str, exact: bool, refine: bool):
    machining_plan.REFINE = refine
    t0 = time.perf_counter()
    p = plan_program(settings.geometry, settings.limits, settings.actuator_limits, settings.mass,
                     settings.bodies.tool, settings.bodies.workpiece, read_apt(text, "bench.apt"), 1000.0,
                     exact_stop=exact)
    return p, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", type=int, default=6, help="seeded random straight programs")
    args = ap.parse_args()
    settings = load_settings(ROOT / "msg_config" / "upu5dof.yaml")
    programs = {**PROGRAMS, **random_programs(args.random, 11)}
    plan(settings, *PROGRAMS["one 240 mm rapid"], True)                         # warm-up
    rows, cases = [], {}
    for name, (text, exact) in programs.items():
        try:
            old, t_old = plan(settings, text, exact, False)
            new, t_new = plan(settings, text, exact, True)
        except MachiningRefusedError as exc:                                   # a random point out of reach
            print(f"{name}: refused ({exc})")
            continue
        u_old, u_new = uses(old.samples, settings.actuator_limits), uses(new.samples, settings.actuator_limits)
        c = {"share_old": float(np.mean(u_old >= 0.99)), "share_new": float(np.mean(u_new >= 0.99)),
             "median_old": float(np.median(u_old)), "median_new": float(np.median(u_new)),
             "max_old": float(u_old.max()), "max_new": float(u_new.max()),
             "duration_old": old.duration, "duration_new": new.duration, "plan_s_old": t_old, "plan_s_new": t_new}
        cases[name] = c
        rows.append([name, f"{c['share_old']:.3f} -> {c['share_new']:.3f}",
                     f"{c['median_old']:.3f} -> {c['median_new']:.4f}", f"{c['max_old']:.4f} -> {c['max_new']:.4f}",
                     f"{old.duration:.3f} -> {new.duration:.3f} ({new.duration / old.duration:.3f})",
                     f"{t_old:.2f} -> {t_new:.2f}"])
    machining_plan.REFINE = True
    print_table("Straight runs the feed does not cap, 1 kHz samples (double-S -> refined)",
                ["program", "within 1 % of a limit", "median use", "largest use", "cycle s (ratio)", "plan s"], rows)
    shares = [c["share_new"] for c in cases.values()]
    print(f"\nrefined: share within 1 % min {min(shares):.3f}, median {float(np.median(shares)):.3f} "
          f"(goal >= 0.95); largest use {max(c['max_new'] for c in cases.values()):.5f}")
    write_json("machining_slack", {"cases": cases})


if __name__ == "__main__":
    main()
