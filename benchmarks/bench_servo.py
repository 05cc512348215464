"""The jog's CPU per servo step (servo.enabled, docs/jogging.md), side by side with a streamed pose's solve.

nodes.inverse.servo.Jogger.step (core.jog's scaling, braking and ramp, the pose update, and the inverse solution of the
new pose) against what a streamed target/pose costs the node's core (targets.solve_target with a twist), both
in-process on the example mass model, with a twist that keeps the platform moving inside the workspace. The
difference is what jogging adds per set-point (goal: at most 20 us).

Run: .venv/bin/python benchmarks/bench_servo.py [--steps 5000] [--repeat 5]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from benchmarks._common import print_table, write_json  # noqa: E402
from upu5dof_ros.config import load_settings  # noqa: E402
from upu5dof_ros.core.pose import q_to_position_quaternion  # noqa: E402
from upu5dof_ros.nodes.inverse.servo import Jogger  # noqa: E402
from upu5dof_ros.nodes.common.targets import solve_target, solver_for  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    settings = load_settings(ROOT / "msg_config" / "upu5dof_dynamics_example.yaml")
    solver = solver_for(settings)
    twist = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.05])         # a slow turn about z: stays inside for 50 s
    wrench = np.zeros(6)

    def jog():
        j = Jogger()
        q = None
        for _ in range(args.steps):
            sol = j.step(settings, q, twist, wrench)
            q = sol.q

    qs = np.array(settings.home) + np.zeros((args.steps, 5))
    poses = [q_to_position_quaternion(settings.geometry, q) for q in qs]
    V = np.array([0.0, 0.0, 0.01, 0.0, 0.0, 0.0])

    def stream():
        for pos, quat in poses:
            solve_target(settings, pos, quat, V, None, wrench, solver=solver)

    rows, out = [], {}
    for name, fn in (("jog step (Jogger.step)", jog), ("streamed pose (solve_target)", stream)):
        fn()                                              # warm-up
        runs = []
        for _ in range(args.repeat):
            t0 = time.process_time()
            fn()
            runs.append((time.process_time() - t0) / args.steps * 1e6)
        out[name] = statistics.median(runs)
    extra = out["jog step (Jogger.step)"] - out["streamed pose (solve_target)"]
    for name, us in out.items():
        rows.append([name, us])
    rows.append(["jogging adds per set-point", extra])
    print_table(f"CPU per set-point (us), median of {args.repeat} x {args.steps}", ["path", "us"], rows)
    print(f"goal: at most 20 us added -> {'met' if extra <= 20.0 else 'not met'}")
    write_json("servo", {"steps": args.steps, "repeat": args.repeat, **out, "extra_us": extra})


if __name__ == "__main__":
    main()
