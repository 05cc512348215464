"""Core throughput: IK + J + statics + accelerations, and FK, per pose: one call per pose vs batch calls.

"per-pose, generic" calls the batch functions with one pose; "per-pose, fast path" calls solve_inverse (the float
path of core.scalar that the nodes use, which also does the policy checks and the condition number).

Run: .venv/bin/python benchmarks/bench_core.py [--quick]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from benchmarks._common import median_time, print_table, write_json  # noqa: E402
from upu5dof_ros.core.acceleration import inverse_acceleration, velocity_bias_direct  # noqa: E402
from upu5dof_ros.core.forward import forward_displacement, track_forward  # noqa: E402
from upu5dof_ros.core.geometry import Geometry  # noqa: E402
from upu5dof_ros.core.inverse import actuator_positions, inverse_displacement  # noqa: E402
from upu5dof_ros.core.jacobian import constraint_line, jacobian  # noqa: E402
from upu5dof_ros.core.rates import twist_from_rates  # noqa: E402
from upu5dof_ros.core.solve import solve_inverse  # noqa: E402
from upu5dof_ros.core.statics import actuator_efforts  # noqa: E402

GEOM = Geometry()
WRENCH = np.array([-20e3, 30e3, 60e3, -300.0, -300.0, 1000.0])


def poses(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n),
                            rng.uniform(-0.25, 0.25, n), rng.uniform(0.9, 1.35, n)])


def full_chain(q: np.ndarray, V: np.ndarray, A: np.ndarray) -> np.ndarray:
    """IK + J + statics + V^T H V (vector form) + inverse acceleration: the work behind one inverse-node output."""
    ik = inverse_displacement(GEOM, q)
    line = constraint_line(GEOM, ik)
    J = jacobian(GEOM, ik)
    f = actuator_efforts(J, WRENCH)
    a_in = inverse_acceleration(J, velocity_bias_direct(GEOM, ik, line, V), A)
    return f + a_in


def compiled_reference(rows) -> dict:
    """The same chain compiled with numba (benchmarks/compiled_reference.py), checked against the core first."""
    try:
        from benchmarks import compiled_reference as cr
    except ImportError as exc:
        print(f"\n(numba reference skipped: {exc}; pip install -r requirements-bench.txt)")
        return {}
    n = 100_000
    q, V = poses(n), np.full((n, 6), 0.1)
    W = np.broadcast_to(WRENCH, (n, 6)).copy()
    legs, J, f, bias = cr.run(GEOM, q, V, W)                       # also compiles
    ik = inverse_displacement(GEOM, q)
    Jc = jacobian(GEOM, ik)
    fc = actuator_efforts(Jc, WRENCH)
    assert np.abs(legs - ik.legs).max() < 1e-12 and np.abs(J - Jc).max() < 1e-12
    assert (np.abs(f - fc) / np.abs(fc).max(1, keepdims=True)).max() < 1e-9
    assert np.abs(bias - velocity_bias_direct(GEOM, ik, constraint_line(GEOM, ik), V)).max() < 1e-12
    t_numba = median_time(lambda: cr.run(GEOM, q, V, W), repeat=3)
    t_batch = next(r[5] for r in rows if r[0] == 100_000)
    print_table("Compiled reference (numba, one core) vs numpy batch, N = 100 000",
                ["implementation", "total s", "us/pose", "ratio batch / compiled"],
                [["numpy batch (this package)", t_batch, t_batch / n * 1e6, t_batch / t_numba],
                 ["numba loop", t_numba, t_numba / n * 1e6, 1.0]])
    return {"numba_total_s": t_numba, "batch_total_s": t_batch, "ratio_batch_over_compiled": t_batch / t_numba}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="smaller sizes")
    args = ap.parse_args()
    sizes = [1, 1000, 100_000] if args.quick else [1, 1000, 100_000, 1_000_000]
    rows, out = [], {}
    for n in sizes:
        q = poses(n)
        V, A = np.full((n, 6), 0.1), np.full((n, 6), 0.05)
        t_batch = median_time(lambda: full_chain(q, V, A), repeat=3, number=max(1, 200 // n))
        m = min(n, 300)
        t_loop = median_time(lambda: [full_chain(q[k], V[k], A[k]) for k in range(m)], repeat=3) / m
        Vs = twist_from_rates(GEOM, q[:m], np.full((m, 5), 0.1))
        t_fast = median_time(lambda: [solve_inverse(GEOM, q[k], Vs[k], None, WRENCH) for k in range(m)], repeat=3) / m
        rows.append([n, t_loop * 1e6, t_fast * 1e6, t_batch / n * 1e6, n / t_batch, t_batch])
        out[str(n)] = {"per_pose_generic_us": t_loop * 1e6, "per_pose_fast_path_us": t_fast * 1e6,
                       "batch_us_per_pose": t_batch / n * 1e6, "batch_total_s": t_batch}
    print_table("IK + J + statics + accelerations", ["N", "per-pose generic us", "per-pose fast path us",
                                                     "batch us/pose", "batch poses/s", "batch total s"], rows)
    out["compiled"] = compiled_reference(rows)
    fk_rows, fk = [], {}
    for n in ([1, 1000, 20_000] if args.quick else [1, 1000, 100_000]):
        act = actuator_positions(GEOM, poses(n, 1))
        t_batch = median_time(lambda: forward_displacement(GEOM, act), repeat=3, number=max(1, 50 // n))
        m = min(n, 200)
        t_loop = median_time(lambda: [forward_displacement(GEOM, act[k]) for k in range(m)], repeat=3) / m
        fk_rows.append([n, t_loop * 1e6, t_batch / n * 1e6])
        fk[str(n)] = {"scalar_loop_us_per_solve": t_loop * 1e6, "batch_us_per_solve": t_batch / n * 1e6}
    q0 = poses(1, 2)[0]
    a0 = actuator_positions(GEOM, q0)
    t_track = median_time(lambda: track_forward(GEOM, a0, q0), repeat=5, number=200)
    fk_rows.append(["track_forward (1)", t_track * 1e6, "-"])
    fk["track_forward_us"] = t_track * 1e6
    print_table("Forward displacement (all assembly modes)", ["N", "one call per solve (fast path) us",
                                                              "batch us/solve"], fk_rows)
    write_json("core", {"chain": out, "forward": fk})


if __name__ == "__main__":
    main()
