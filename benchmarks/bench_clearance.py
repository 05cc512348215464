"""The clearance model's cost: our compiled model per pose against coal (hpp-fcl's successor) on the
same pairs and the same poses, and the workspace with clearance against the axes-only proxy.

1. Per pose, every checked pair of the default bodies with a part box, on random poses inside the limits:
   - ours: ClearanceModel.distance in a loop (the node's per-set-point call) and clearance_batch of all the poses
     on one thread (numba.set_num_threads(1)), per pose;
   - coal: the shapes built once (test/clearance_oracles.CoalScene: capsules, the plates as coal.Convex with a
     swept sphere, the part as coal.Box), per pose the precomputed transforms set and one coal.distance per pair
     (gjk_tolerance 1e-13, the tests' setting, and coal's default request); and the same with the transforms
     computed per pose in numpy (what a coal user writes: the bodies placed from q).
   Each round times every row on the same poses side by side; the table shows the median over --repeat rounds and
   the ratio to our loop. The largest |ours - coal| over the separated pairs is printed as a check.
2. The workspace volume on one grid (analysis.workspace.compute_grid, step --h): without interference, with the
   axes-only proxy (WorkspaceOptions.min_leg_distance, certified in the membership kernel) and with the body model
   (the grid's inside cells whose witness pose has clearance_batch >= --clearance: WorkspaceOptions.min_clearance
   where core.membership has it, else the same filter here): time and volume of each.

Run: .venv/bin/python benchmarks/bench_clearance.py [--poses 2000] [--repeat 5] [--h 0.04]
(single-thread rows: numba.set_num_threads(1) inside; or run the whole script with NUMBA_NUM_THREADS=1)
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "test")]
import coal  # noqa: E402
from clearance_oracles import CoalScene, distance_request  # noqa: E402

from benchmarks._common import print_table, write_json  # noqa: E402
from upu5dof_ros.analysis import workspace as ws  # noqa: E402
from upu5dof_ros.config import default_params_file, load_settings  # noqa: E402
from upu5dof_ros.core.clearance import ClearanceModel, clearance_batch  # noqa: E402
from upu5dof_ros.core.inverse import inverse_displacement  # noqa: E402
from upu5dof_ros.core.kernels import backend, jit  # noqa: E402
from upu5dof_ros.core.tool import Workpiece  # noqa: E402

#: The part of row 1: a 0.3 x 0.3 x 0.1 m box 0.1 m above the tool tip at home, its frame's z toward the spindle.
PART = Workpiece(position=(0.0, 0.0, 1.3), orientation=(1.0, 0.0, 0.0, 0.0), size=(0.3, 0.3, 0.1))


def inside_poses(settings, n: int, seed: int = 0) -> np.ndarray:
    """n random poses within the angle limits whose legs are within the stroke."""
    rng, lim, out = np.random.default_rng(seed), settings.limits, []
    while sum(len(x) for x in out) < n:
        q = np.column_stack([rng.uniform(*lim.alpha, 4 * n), rng.uniform(*lim.beta, 4 * n),
                             rng.uniform(*lim.lambda_, 4 * n), rng.uniform(-0.2, 0.2, 4 * n),
                             rng.uniform(0.9, 1.3, 4 * n)])
        legs = inverse_displacement(settings.geometry, q, check_legs=False).legs
        out.append(q[np.all((legs >= lim.leg_min) & (legs <= lim.leg_max), axis=1)])
    return np.concatenate(out)[:n]


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def per_pose_rows(settings, n: int, repeat: int) -> dict:
    geom, bodies = settings.geometry, replace(settings.bodies, workpiece=PART)
    Q = inside_poses(settings, n)
    pairs = bodies.pair_names
    model, scene = ClearanceModel(geom, bodies), CoalScene(geom, bodies)
    transforms, worst = [], 0.0
    for q in Q:                                         # the coal transforms of every pose, and the check
        scene.update(q)
        transforms.append(dict(scene.tf))
        every = model.pair_distances(q)
        for k, (i, j) in enumerate(pairs):
            d = scene.distance(i, j)[0]
            if d > 0.0:
                worst = max(worst, abs(d - every[k]))
    shapes, res = scene.shapes, coal.DistanceResult()
    tight, default = distance_request(), coal.DistanceRequest()
    sink = np.empty(n)

    def ours_loop():
        for k in range(n):
            sink[k] = model.distance(Q[k])

    def ours_batch():
        clearance_batch(geom, bodies, Q)

    def coal_with(req):
        def run():
            for k in range(n):
                tf, best = transforms[k], np.inf
                for i, j in pairs:
                    best = min(best, coal.distance(shapes[i], tf[i], shapes[j], tf[j], req, res))
                sink[k] = best
        return run

    def coal_placing():
        for k in range(n):
            scene.update(Q[k])
            tf, best = scene.tf, np.inf
            for i, j in pairs:
                best = min(best, coal.distance(shapes[i], tf[i], shapes[j], tf[j], tight, res))
            sink[k] = best
    rows = {"ours: ClearanceModel.distance loop": ours_loop,
            "ours: clearance_batch, 1 thread": ours_batch,
            "coal: coal.distance per pair (gjk_tolerance 1e-13)": coal_with(tight),
            "coal: coal.distance per pair (default request)": coal_with(default),
            "coal: + the transforms from q in numpy (1e-13)": coal_placing}
    threads = jit.numba.get_num_threads() if jit.JIT else None
    times = {name: [] for name in rows}
    try:
        if jit.JIT:
            jit.numba.set_num_threads(1)
        for fn in rows.values():                        # warm-up: compilation, caches
            fn()
        for _ in range(repeat):
            for name, fn in rows.items():
                times[name].append(timed(fn) / n)
    finally:
        if jit.JIT:
            jit.numba.set_num_threads(threads)
    median = {name: statistics.median(t) * 1e6 for name, t in times.items()}
    base = median["ours: ClearanceModel.distance loop"]
    print_table(f"Clearance per pose ({n} poses inside the limits, {len(pairs)} pairs each; median of {repeat} "
                f"rounds; kernels: {backend()})", ["call", "us per pose", "x ours (loop)"],
                [[name, us, us / base] for name, us in median.items()])
    print(f"\nlargest |ours - coal| over the separated pairs: {worst:.3g} m")
    return {"poses": n, "pairs": len(pairs), "us_per_pose": median, "max_abs_difference_m": worst}


def clearance_options(options, settings, threshold: float):
    """WorkspaceOptions with core.membership's clearance filter, or None where it has none (filtered here)."""
    try:
        return replace(options, min_clearance=threshold, bodies=settings.bodies)
    except TypeError:
        return None


def workspace_rows(settings, h: float, proxy: float, threshold: float) -> dict:
    geom, lim = settings.geometry, settings.limits
    box = ws.bounding_box(geom, lim)
    plain = ws.WorkspaceOptions()
    ws.compute_grid(geom, lim, box, 4 * h, plain)       # warm-up (compilation) on a coarse grid
    out, rows = {}, []
    t = timed(lambda: out.setdefault("none", ws.compute_grid(geom, lim, box, h, plain)))
    rows.append(["no interference", t, out["none"].volume])
    t = timed(lambda: out.setdefault("proxy", ws.compute_grid(geom, lim, box, h, replace(
        plain, min_leg_distance=proxy))))
    rows.append([f"axes-only proxy: leg axes >= {proxy * 1e3:g} mm apart (certified)", t, out["proxy"].volume])
    with_clearance = clearance_options(plain, settings, threshold)
    if with_clearance is not None:
        t = timed(lambda: out.setdefault("clearance", ws.compute_grid(geom, lim, box, h, with_clearance)))
        volume, how = out["clearance"].volume, "WorkspaceOptions.min_clearance"
    else:
        def filtered():
            grid = ws.compute_grid(geom, lim, box, h, plain)
            inside = grid.inside.copy()
            inside[inside] = clearance_batch(geom, settings.bodies, grid.witness[inside]).distance >= threshold
            return replace(grid, inside=inside)
        t = timed(lambda: out.setdefault("clearance", filtered()))
        volume, how = out["clearance"].volume, "grid + clearance_batch here"
    rows.append([f"body model: clearance >= {threshold * 1e3:g} mm at the witnesses ({how})", t, volume])
    print_table(f"Workspace on one {h * 100:g} cm grid ({out['none'].inside.size} cells)",
                ["variant", "s", "volume m^3"], rows)
    return {"h_m": h, "rows": [{"variant": r[0], "s": r[1], "volume_m3": r[2]} for r in rows]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--poses", type=int, default=2000, help="poses per round (row 1)")
    ap.add_argument("--repeat", type=int, default=5, help="rounds; the median is reported")
    ap.add_argument("--h", type=float, default=0.04, help="workspace grid step (m)")
    ap.add_argument("--min-leg-distance", type=float, default=None,
                    help="the proxy's threshold (m; default: twice bodies.cylinder_radius)")
    ap.add_argument("--clearance", type=float, default=None, help="the body model's threshold (m; default: "
                                                                   "limits.min_clearance)")
    args = ap.parse_args()
    settings = load_settings(default_params_file())
    proxy = 2.0 * settings.bodies.cylinder_radius if args.min_leg_distance is None else args.min_leg_distance
    threshold = settings.limits_min_clearance if args.clearance is None else args.clearance
    out = {"backend": backend(), "per_pose": per_pose_rows(settings, args.poses, args.repeat),
           "workspace": workspace_rows(settings, args.h, proxy, threshold)}
    write_json("clearance", out)


if __name__ == "__main__":
    main()
