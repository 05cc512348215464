"""Forward kinematics: our all-solutions solver (batch and one call), our tracking solver, and what a typical user
writes instead: scipy.optimize.least_squares / fsolve multi-start from a fixed set of seeds.

Reference: our all-solutions result, every solution verified by an IK round trip (1e-9 m).
Run: .venv/bin/python benchmarks/bench_fk.py [--n 100]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from scipy.optimize import fsolve, least_squares  # noqa: E402

from benchmarks._common import median_time, print_table, write_json  # noqa: E402
from benchmarks.bench_core import poses  # noqa: E402
from upu5dof_ros.core.forward import forward_displacement
from upu5dof_ros.core.motion import track_motion  # noqa: E402
from upu5dof_ros.core.geometry import Geometry  # noqa: E402
from upu5dof_ros.core.inverse import actuator_positions  # noqa: E402

GEOM = Geometry()
#: 18 fixed seeds (beta, Yo, Zo) over the region a user would guess: above and below the base.
SEEDS = np.array([[b, y, z] for b in (-0.8, 0.0, 0.8) for y in (-0.4, 0.3) for z in (-1.1, 0.9, 1.2)])


def residual(x, act):
    q = np.array([act[3], np.clip(x[0], -1.5, 1.5), act[4], x[1], x[2]])
    return actuator_positions(GEOM, q)[:3] - act[:3]


def multistart(act, method):
    found = []
    for s in SEEDS:
        if method == "least_squares":
            x = least_squares(residual, s, args=(act,), xtol=1e-14, ftol=1e-14, gtol=1e-14).x
        else:
            x = fsolve(residual, s, args=(act,), xtol=1e-13)
        if abs(x[0]) < np.pi / 2 - 1e-6 and np.max(np.abs(residual(x, act))) < 1e-9:
            if not any(np.max(np.abs(x - f)) < 1e-7 for f in found):
                found.append(x)
    return found


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=100, help="actuator vectors (from random poses)")
    args = ap.parse_args()
    q = poses(args.n, 5)
    act = actuator_positions(GEOM, q)
    ref = forward_displacement(GEOM, act)
    counts = ref.count
    t_batch = median_time(lambda: forward_displacement(GEOM, act), repeat=3) / args.n
    t_one = median_time(lambda: [forward_displacement(GEOM, a) for a in act], repeat=3) / args.n
    t_track = median_time(lambda: [track_motion(GEOM, a, qq) for a, qq in zip(act, q)], repeat=3) / args.n
    rows = [["ours, all modes, batch", t_batch * 1e6, 1.0, 100.0],
            ["ours, all modes, one call", t_one * 1e6, 1.0, 100.0],
            ["ours, tracking (nearest mode)", t_track * 1e6, "1 (the tracked)", "-"]]
    out = {"n": args.n, "reference_modes_mean": float(counts.mean()),
           "ours": {"batch_us": t_batch * 1e6, "one_call_us": t_one * 1e6, "tracking_us": t_track * 1e6}}
    for method in ("least_squares", "fsolve"):
        t0 = time.perf_counter()
        found = [multistart(a, method) for a in act]
        t = (time.perf_counter() - t0) / args.n
        nfound = np.array([len(f) for f in found])
        share = float(np.mean(nfound / np.maximum(counts, 1)))
        complete = float(100 * np.mean(nfound >= counts))
        # every multi-start solution must be one of ours (completeness of the reference)
        for k, f in enumerate(found):
            for x in f:
                assert np.min(np.max(np.abs(ref.solutions(k)[:, [1, 3, 4]] - x), axis=1)) < 1e-6
        rows.append([f"scipy {method}, {len(SEEDS)} seeds", t * 1e6, round(share, 3), complete])
        out[method] = {"us_per_solve": t * 1e6, "share_of_modes_found": share, "complete_pct": complete}
    print_table(f"Forward kinematics ({args.n} actuator vectors; {counts.mean():.2f} real modes on average)",
                ["solver", "us per solve", "share of real modes found", "% solves complete"], rows)
    r = out["least_squares"]["us_per_solve"] / out["ours"]["one_call_us"]
    print(f"\nscipy least_squares multi-start / ours (one call): {r:.1f}x slower")
    write_json("fk", out)


if __name__ == "__main__":
    main()
