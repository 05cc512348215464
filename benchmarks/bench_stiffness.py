"""Stiffness (core.stiffness): one pose's K and tip figures per call, and the batch map per pose.

Rows: solve_inverse alone (the chain every path starts from), stiffness_at on a solved pose (the stiffness part:
K at o and at the tip, C_tool, the weakest direction; goal <= 10 us), stiffness() in one call (chain + figures),
the same with the paper's load at the tip (the load term, the deflection), and stiffness_batch per pose (a map).

Run: .venv/bin/python benchmarks/bench_stiffness.py [--repeat 5] [--number 2000] [--n 20000]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from benchmarks._common import median_time, print_table, write_json  # noqa: E402
from upu5dof_ros.config import load_settings  # noqa: E402
from upu5dof_ros.core.backend import backend  # noqa: E402
from upu5dof_ros.core.solve import solve_inverse  # noqa: E402
from upu5dof_ros.core.stiffness import N_PER_UM, stiffness, stiffness_at, stiffness_batch  # noqa: E402
from upu5dof_ros.core.trajectories import PAPER_WRENCH  # noqa: E402

GOAL_US = 10.0


def map_poses(n: int, seed: int = 0) -> np.ndarray:
    """n poses around home (regular: alpha and lambda kept off the singular slice)."""
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.05, 0.4, n), rng.uniform(-0.3, 0.3, n), rng.uniform(0.05, 0.4, n),
                            rng.uniform(-0.1, 0.1, n), rng.uniform(1.0, 1.2, n)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=5, help="timing runs; the median is reported")
    ap.add_argument("--number", type=int, default=2000, help="calls per timing run (one-pose rows)")
    ap.add_argument("--n", type=int, default=20_000, help="poses of the batch map")
    args = ap.parse_args()
    settings = load_settings(None)
    geom, model, tool = settings.geometry, settings.stiffness, settings.bodies.tool
    q = np.array(settings.home)
    sol = solve_inverse(geom, q)
    r = sol.ik.R @ np.asarray(tool.offset)
    tip_load = np.r_[PAPER_WRENCH[:3], PAPER_WRENCH[3:] - np.cross(r, PAPER_WRENCH[:3])]   # the paper's, at the tip
    Q = map_poses(args.n)
    single = stiffness(geom, model, tool, q)
    batch = stiffness_batch(geom, model, tool, Q[:3])
    assert np.isclose(batch.min_translational_stiffness[0], stiffness(geom, model, tool, Q[0])
                      .min_translational_stiffness, rtol=1e-10)

    def one(fn):
        return median_time(fn, repeat=args.repeat, number=args.number) * 1e6

    rows = [["solve_inverse (the chain alone)", one(lambda: solve_inverse(geom, q))],
            ["stiffness_at(solution): K_o, K_tool, C_tool, weakest", one(lambda: stiffness_at(sol, model, tool))],
            ["stiffness(q)", one(lambda: stiffness(geom, model, tool, q))],
            ["stiffness(q, wrench at the tip): + load term, deflection",
             one(lambda: stiffness(geom, model, tool, q, tip_load))]]
    t_map = median_time(lambda: stiffness_batch(geom, model, tool, Q), repeat=args.repeat) / len(Q) * 1e6
    t_map_w = median_time(lambda: stiffness_batch(geom, model, tool, Q, tip_load), repeat=args.repeat) / len(Q) * 1e6
    rows += [[f"stiffness_batch, {len(Q)} poses, per pose", t_map],
             [f"stiffness_batch with the wrench, {len(Q)} poses, per pose", t_map_w]]
    print(f"kernels: {backend()}; home: weakest tip stiffness {single.min_translational_stiffness / N_PER_UM:.4g} "
          f"N/um")
    print_table("Stiffness", ["what", "us per pose"], rows)
    met = rows[1][1] <= GOAL_US
    print(f"\nstiffness part (stiffness_at) {rows[1][1]:.3g} us: goal <= {GOAL_US:g} us {'met' if met else 'not met'}")
    write_json("stiffness", {"backend": backend(), "rows": {w: t for w, t in rows}, "goal_us": GOAL_US,
                             "goal_met": met, "repeat": args.repeat, "number": args.number, "n": len(Q)})


if __name__ == "__main__":
    main()
