"""Core throughput: IK + J + statics + accelerations, and FK, per pose: one call per pose vs batch calls.

"one pose" is solve_inverse (what the inverse node calls: one kernel call with the policy checks, the
acceleration and the condition number); "batch" is the chain of batch functions (inverse_displacement, jacobian,
actuator_efforts, velocity_bias_direct, inverse_acceleration), which loop the same kernels over the poses in
parallel. The compiled reference (benchmarks/compiled_reference.py) is one hand-fused numba loop of the same math.

Run: .venv/bin/python benchmarks/bench_core.py [--quick]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "test")]          # test/reference_model.py: the numpy J A + b
from benchmarks._common import median_time, print_table, write_json  # noqa: E402
from upu5dof_ros.core.acceleration import velocity_bias_direct  # noqa: E402
from upu5dof_ros.core.forward import forward_displacement
from upu5dof_ros.core.motion import track_motion  # noqa: E402
from upu5dof_ros.core.geometry import Geometry  # noqa: E402
from upu5dof_ros.core.inverse import actuator_positions, inverse_displacement  # noqa: E402
from upu5dof_ros.core.jacobian import constraint_line, jacobian  # noqa: E402
from upu5dof_ros.core.kernels import backend  # noqa: E402
from upu5dof_ros.core.rates import twist_from_rates  # noqa: E402
from upu5dof_ros.core.solve import solve_inverse, solve_inverse_batch  # noqa: E402
from reference_model import inverse_acceleration  # noqa: E402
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
    line = constraint_line(ik)
    J = jacobian(ik)
    f = actuator_efforts(J, WRENCH)
    a_in = inverse_acceleration(J, velocity_bias_direct(GEOM, ik, line, V), A)
    return f + a_in


def set_threads(n: int) -> int:
    try:
        import numba
        numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
        return numba.get_num_threads()
    except ImportError:
        return 1


def compiled_reference(n: int) -> dict:
    """Batch chain vs the hand-fused numba loop, N poses, on 1 thread and on every core (checked equal first)."""
    try:
        from benchmarks import compiled_reference as cr
    except ImportError as exc:
        print(f"\n(numba reference skipped: {exc})")
        return {}
    q, V = poses(n), np.full((n, 6), 0.1)
    A = np.full((n, 6), 0.05)
    W = np.broadcast_to(WRENCH, (n, 6)).copy()
    legs, J, f, bias = cr.run(GEOM, q, V, W)                       # also compiles
    ik = inverse_displacement(GEOM, q)
    Jc = jacobian(ik)
    fc = actuator_efforts(Jc, WRENCH)
    assert np.abs(legs - ik.legs).max() < 1e-12 and np.abs(J - Jc).max() < 1e-12
    assert (np.abs(f - fc) / np.abs(fc).max(1, keepdims=True)).max() < 1e-9
    assert np.abs(bias - velocity_bias_direct(GEOM, ik, constraint_line(ik), V)).max() < 1e-12
    t_ref = median_time(lambda: cr.run(GEOM, q, V, W), repeat=3)
    rows, out = ([["numba reference (one fused loop, 1 thread)", t_ref, t_ref / n * 1e6, 1.0]],
                 {"reference_s": t_ref})
    fused = solve_inverse_batch(GEOM, q, V, A, WRENCH)
    assert (np.abs(fused.J - Jc).max() < 1e-12
            and (np.abs(fused.efforts - fc) / np.abs(fc).max(1, keepdims=True)).max() < 1e-9)
    for threads in (1, 2):
        used = set_threads(threads)
        s = "s" if used > 1 else ""
        t = median_time(lambda: full_chain(q, V, A), repeat=3)
        rows.append([f"package batch chain, 5 calls ({used} thread{s})", t, t / n * 1e6, t / t_ref])
        out[f"batch_{used}_threads_s"], out[f"ratio_{used}_threads"] = t, t / t_ref
        t = median_time(lambda: solve_inverse_batch(GEOM, q, V, A, WRENCH), repeat=3)
        rows.append([f"solve_inverse_batch, fused ({used} thread{s})", t, t / n * 1e6, t / t_ref])
        out[f"fused_{used}_threads_s"], out[f"fused_ratio_{used}_threads"] = t, t / t_ref
    set_threads(64)
    print_table(f"Batch chain vs compiled reference, N = {n}", ["implementation", "total s", "us/pose",
                                                                "ratio to reference"], rows)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="smaller sizes")
    args = ap.parse_args()
    print(f"kernels: {backend()}")
    t0 = time.perf_counter()
    solve_inverse(GEOM, poses(1)[0])
    forward_displacement(GEOM, actuator_positions(GEOM, poses(2)))
    print(f"first calls (kernel load or compile): {time.perf_counter() - t0:.2f} s")
    sizes = [1, 1000, 100_000] if args.quick else [1, 1000, 100_000, 1_000_000]
    rows, out = [], {"backend": backend()}
    for n in sizes:
        q = poses(n)
        V, A = np.full((n, 6), 0.1), np.full((n, 6), 0.05)
        t_batch = median_time(lambda: full_chain(q, V, A), repeat=3, number=max(1, 2000 // n))
        rows.append([n, t_batch / n * 1e6, n / t_batch, t_batch])
        out[str(n)] = {"batch_us_per_pose": t_batch / n * 1e6, "batch_total_s": t_batch}
    print_table("IK + J + statics + accelerations, batch", ["N", "batch us/pose", "poses/s", "total s"], rows)
    m = 2000
    q = poses(m)
    Vs = twist_from_rates(GEOM, q, np.full((m, 5), 0.1))
    t_one = median_time(lambda: [solve_inverse(GEOM, q[k], Vs[k], None, WRENCH) for k in range(m)], repeat=5) / m
    t_ratio = median_time(lambda: [solve_inverse(GEOM, q[k], Vs[k], None, WRENCH).condition for k in range(m)],
                          repeat=5) / m
    print_table("One pose: solve_inverse (IK + J + policy + statics + accelerations + condition number)",
                ["call", "us per pose"],
                [["solve_inverse", t_one * 1e6], ["solve_inverse + .condition", t_ratio * 1e6]])
    out["solve_inverse_us"] = t_one * 1e6
    out["compiled"] = compiled_reference(100_000 if args.quick else 1_000_000)
    fk_rows, fk = [], {}
    for n in ([1000, 20_000] if args.quick else [1000, 100_000]):
        act = actuator_positions(GEOM, poses(n, 1))
        t_batch = median_time(lambda: forward_displacement(GEOM, act), repeat=3, number=max(1, 20_000 // n))
        fk_rows.append([f"batch, N = {n}", t_batch / n * 1e6])
        fk[f"batch_{n}_us_per_solve"] = t_batch / n * 1e6
    act = actuator_positions(GEOM, poses(500, 2))
    t_one = median_time(lambda: [forward_displacement(GEOM, a) for a in act], repeat=5) / len(act)
    q0 = poses(500, 2)
    t_track = median_time(lambda: [track_motion(GEOM, a, q0[k]) for k, a in enumerate(act)], repeat=5) / len(act)
    fk_rows += [["one call (forward_displacement on one vector)", t_one * 1e6],
                ["track_motion (the tracking node's call)", t_track * 1e6]]
    fk.update(one_call_us=t_one * 1e6, track_motion_us=t_track * 1e6)
    print_table("Forward displacement (all assembly modes)", ["call", "us per solve"], fk_rows)
    write_json("core", {"chain": out, "forward": fk})


if __name__ == "__main__":
    main()
