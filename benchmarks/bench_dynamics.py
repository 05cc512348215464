"""Inverse dynamics cost per pose beside the statics-only path, measured side by side in one run.

Rows: the inverse chain kernel alone (k.inverse_chain), PoseSolver.solve (what the inverse node calls per
message) and PoseSolver.solve_batch (a plan's points, parallel), each without and with the example mass model
(msg_config/upu5dof_dynamics_example.yaml); and actuator_dynamics (M, h, gravity) per pose.

Run: .venv/bin/python benchmarks/bench_dynamics.py [--quick]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from benchmarks._common import median_time, print_table, write_json  # noqa: E402
from upu5dof_ros.config import load_settings  # noqa: E402
from upu5dof_ros.core.dynamics import actuator_dynamics  # noqa: E402
from upu5dof_ros.core.kernels import backend  # noqa: E402
from upu5dof_ros.core.kernels import layout
from upu5dof_ros.core.kernels import chains as k  # noqa: E402
from upu5dof_ros.core.pose import q_to_position_quaternion  # noqa: E402
from upu5dof_ros.core.rates import twist_from_rates  # noqa: E402
from upu5dof_ros.core.solve import PoseSolver, solve_inverse  # noqa: E402

EXAMPLE = ROOT / "msg_config" / "upu5dof_dynamics_example.yaml"
WRENCH = np.array([30.0, -20.0, 50.0, 4.0, -3.0, 2.0])


def targets(geom, n: int, seed: int = 0):
    """n reachable poses near home with admissible twists and accelerations (from actuator rates)."""
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(0.05, 0.3, n), rng.uniform(-0.2, 0.2, n), rng.uniform(0.05, 0.3, n),
                         rng.uniform(-0.05, 0.05, n), rng.uniform(1.05, 1.2, n)])
    pos, quat = q_to_position_quaternion(geom, q)
    V = twist_from_rates(geom, q, rng.normal(scale=0.1, size=(n, 5)))
    A = np.array([solve_inverse(geom, q[i], V[i]).accel for i in range(n)])   # admissible, epsilon = 0
    return q, pos, quat, V, A


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = ap.parse_args()
    settings = load_settings(EXAMPLE)
    geom, mass = settings.geometry, settings.mass
    print(f"kernels: {backend()}; mass model: {mass.summary()}")
    n_one, n_batch = (2000, 10_000) if args.quick else (20_000, 100_000)
    q, pos, quat, V, A = targets(geom, n_one)
    static, dynamic = PoseSolver(geom, tolerance=1e-6), PoseSolver(geom, tolerance=1e-6, mass=mass)
    sol_s = static.solve(pos[0], quat[0], V[0], A[0], WRENCH)
    sol_d = dynamic.solve(pos[0], quat[0], V[0], A[0], WRENCH)
    assert np.array_equal(sol_s.efforts, sol_d.dynamics.static) and np.abs(sol_d.dynamics.inertial).max() > 0
    rows, out = [], {"backend": backend()}

    def kernel_inputs(solver):
        inp = np.repeat(solver._template[None, :], n_one, axis=0)
        inp[:, layout.CI_POS:layout.CI_POS + 3], inp[:, layout.CI_QUAT:layout.CI_QUAT + 4] = pos, quat
        (inp[:, layout.CI_V:layout.CI_V + 6], inp[:, layout.CI_A:layout.CI_A + 6],
         inp[:, layout.CI_W:layout.CI_W + 6]) = V, A, WRENCH
        inp[:, layout.CI_ACCEL_GIVEN] = 1.0
        return inp

    G = geom.packed
    for name, solver in (("statics", static), ("dynamics", dynamic)):
        inp = kernel_inputs(solver)
        buf = np.empty(layout.CX_SIZE)
        t_kernel = median_time(lambda: [k.inverse_chain(G, inp[i], buf) for i in range(n_one)], repeat=5) / n_one
        t_solve = median_time(lambda: [solver.solve(pos[i], quat[i], V[i], A[i], WRENCH) for i in range(n_one)],
                              repeat=5) / n_one
        qb, pb, ub, Vb, Ab = (np.resize(x, (n_batch,) + x.shape[1:]) for x in (q, pos, quat, V, A))
        t_batch = median_time(lambda: solver.solve_batch(pb, ub, Vb, Ab, WRENCH), repeat=3) / n_batch
        out[name] = {"kernel_us": t_kernel * 1e6, "solve_us": t_solve * 1e6, "batch_us": t_batch * 1e6}
        rows.append([name, t_kernel * 1e6, t_solve * 1e6, t_batch * 1e6])
    extra = [out["dynamics"][c] - out["statics"][c] for c in ("kernel_us", "solve_us", "batch_us")]
    rows.append(["extra for dynamics", *extra])
    out["extra_us"] = dict(zip(("kernel", "solve", "batch"), extra))
    print_table(f"us per pose: one kernel call, PoseSolver.solve (node path), solve_batch (N = {n_batch}, "
                f"parallel)", ["efforts", "kernel", "solve", "batch"], rows)
    n_m = n_one // 10
    t_m = median_time(lambda: [actuator_dynamics(geom, mass, q[i], V[i], tolerance=1e-6) for i in range(n_m)],
                      repeat=5) / n_m
    out["actuator_dynamics_us"] = t_m * 1e6
    print_table("Actuator-space terms", ["call", "us per pose"],
                [["actuator_dynamics (M 5x5, h, gravity; validates the pose first)", t_m * 1e6]])
    write_json("dynamics", out)


if __name__ == "__main__":
    main()
