"""Calibration: the cost per pose of the calibrated machine against the nominal one, side by side in one run.

- FK, one reading vector, every mode: core.forward.forward_displacement vs CalibratedModel.forward;
- the forward node's per-message work: nodes.forward.tracking.BranchTracker.update (nominal tracking; with calibration
also
  the measured frame and twist of the calibrated machine);
- the inverse node's per-target work: nodes.common.targets.solve_target (with calibration: calibrated IK, the equivalent
  nominal pose, then the nominal solver);
- IK of one 6-D pose alone: core.solve.solve_pose (IK, J, efforts) vs CalibratedModel.inverse (readings only).

Run: .venv/bin/python benchmarks/bench_calibrated.py [--repeat 2000]   (timed side by side: see side_by_side)
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from upu5dof_ros.config import settings_from_values  # noqa: E402
from upu5dof_ros.core.calibration import parameters as table  # noqa: E402
from upu5dof_ros.core.forward import forward_displacement  # noqa: E402
from upu5dof_ros.core.kernels import backend  # noqa: E402
from upu5dof_ros.core.pose import q_to_position_quaternion  # noqa: E402
from upu5dof_ros.core.solve import solve_inverse, solve_pose  # noqa: E402
from upu5dof_ros.nodes.common.targets import solve_target, solver_for  # noqa: E402
from upu5dof_ros.nodes.forward.tracking import BranchTracker  # noqa: E402


def block(fn, args_list, repeat: int) -> float:
    """Mean seconds per call over `repeat` calls, cycling through args_list."""
    n = len(args_list)
    t0 = time.perf_counter()
    for i in range(repeat):
        fn(*args_list[i % n])
    return (time.perf_counter() - t0) / repeat


def side_by_side(nominal, calibrated, args_nominal, args_calibrated, repeat: int, rounds: int = 9) -> tuple:
    """(nominal s, calibrated s, ratio): the medians over rounds, each round timing the two one after the other
    (the VM's speed drifts between rounds; a ratio within one round does not see it)."""
    a, b = [], []
    for _ in range(rounds):
        a.append(block(nominal, args_nominal, repeat))
        b.append(block(calibrated, args_calibrated, repeat))
    a, b = np.array(a), np.array(b)
    return float(np.median(a)), float(np.median(b)), float(np.median(b / a))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=2000)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    p = np.where(np.array([u == "rad" for u in table.UNITS]), np.radians(0.1), 1e-3) * rng.standard_normal(table.SIZE)
    nominal = settings_from_values({})
    calibrated = settings_from_values({f"calibration.{k}": v for k, v in table.values_from_vector(p).items()})
    model = calibrated.calibration
    g = nominal.geometry
    home = np.array(nominal.home)
    qs = home + rng.uniform(-0.05, 0.05, (50, 5)) * [1, 1, 1, 0.5, 0.5]
    acts = np.array([solve_inverse(g, q).actuators for q in qs])
    pos_n, quat_n = q_to_position_quaternion(g, qs)
    cal_targets = []
    for a, p0 in zip(acts, pos_n):
        modes = model.forward(a)
        k = modes.nearest(p0)
        cal_targets.append((modes.position[k], modes.quaternion[k]))
    rates = np.array([0.01, 0.0, -0.01, 0.02, 0.0])
    trackers = {"nominal": BranchTracker(nominal), "calibrated": BranchTracker(calibrated)}
    solvers = {"nominal": solver_for(nominal), "calibrated": solver_for(calibrated)}
    one = [(a,) for a in acts]
    nominal_targets, rows = list(zip(pos_n, quat_n)), []
    rows.append(("FK, every mode", *side_by_side(lambda a: forward_displacement(g, a), model.forward, one, one,
                                                 args.repeat)))
    rows.append(("forward node: track + twist", *side_by_side(lambda a: trackers["nominal"].update(a, rates),
                                                              lambda a: trackers["calibrated"].update(a, rates),
                                                              one, one, args.repeat)))
    rows.append(("inverse node: one target", *side_by_side(
        lambda p, u: solve_target(nominal, p, u, solver=solvers["nominal"]),
        lambda p, u: solve_target(calibrated, p, u, solver=solvers["calibrated"]), nominal_targets, cal_targets,
        args.repeat)))
    rows.append(("IK of a 6-D pose alone", *side_by_side(lambda p, u: solve_pose(g, p, u), model.inverse,
                                                         nominal_targets, cal_targets, args.repeat)))
    print(f"kernels: {backend()}; {args.repeat} calls per block, 9 rounds of nominal then calibrated; medians "
          "(ratio: the median of the rounds' ratios)")
    print(f"{'per pose':<32}{'nominal us':>12}{'calibrated us':>15}{'ratio':>8}")
    for name, a, b, ratio in rows:
        print(f"{name:<32}{a * 1e6:>12.1f}{b * 1e6:>15.1f}{ratio:>8.2f}")


if __name__ == "__main__":
    main()
