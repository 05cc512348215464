"""Jacobian: analytic J (Eq. 12a, corrected) vs central finite differences of the inverse kinematics.

FD: perturb the platform by +-h along each twist direction (translation of o; rotation exp(h w^) R about o) and
differentiate the actuator functions r_i = |R a_i^m + o - A_i|, alpha(R), lambda(R) (Z-X-Y decomposition) and the
constraint g = Xo - (E - Yo) tan(alpha), whose gradient is row 6 / cos(alpha).
Run: .venv/bin/python benchmarks/bench_jacobian.py
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from benchmarks._common import median_time, print_table, write_json  # noqa: E402
from benchmarks.bench_core import poses  # noqa: E402
from upu5dof_ros.core.geometry import Geometry  # noqa: E402
from upu5dof_ros.core.inverse import inverse_displacement  # noqa: E402
from upu5dof_ros.core.jacobian import jacobian  # noqa: E402
from upu5dof_ros.core.pose import euler_zxy_from_matrix, pose_from_q  # noqa: E402

GEOM = Geometry()


def actuator_functions(o, R):
    """(r1, r2, r3, alpha, lambda, g) of general poses (..., 3), (..., 3, 3)."""
    a = np.einsum("...jk,ik->...ij", R, GEOM.platform_joints) + o[..., None, :]
    legs = np.linalg.norm(a - GEOM.base_joints, axis=-1)
    ang = euler_zxy_from_matrix(R)
    g = o[..., 0] - (GEOM.E - o[..., 1]) * np.tan(ang[..., 0])
    return np.concatenate([legs, ang[..., 0:1], ang[..., 2:3], g[..., None]], -1)


def rotation(w):
    """exp(hat(w)) for rotation vectors (..., 3) (Rodrigues)."""
    th = np.linalg.norm(w, axis=-1)[..., None, None]
    K = np.zeros(w.shape[:-1] + (3, 3))
    K[..., 0, 1], K[..., 0, 2], K[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    K = K - np.swapaxes(K, -1, -2)
    s = np.where(th > 0, np.sin(th) / np.where(th > 0, th, 1), 1.0)
    c = np.where(th > 0, (1 - np.cos(th)) / np.where(th > 0, th, 1) ** 2, 0.5)
    return np.eye(3) + s * K + c * K @ K


def fd_jacobian(q, h=1e-6):
    """(N, 6, 6) by central differences along the six twist directions (12 IK evaluations per pose)."""
    o, R = pose_from_q(GEOM, q)
    J = np.empty(q.shape[:-1] + (6, 6))
    for k in range(6):
        e = np.zeros(3)
        e[k % 3] = h
        if k < 3:
            fp, fm = actuator_functions(o + e, R), actuator_functions(o - e, R)
        else:
            fp, fm = actuator_functions(o, rotation(np.broadcast_to(e, o.shape)) @ R), \
                actuator_functions(o, rotation(np.broadcast_to(-e, o.shape)) @ R)
        J[..., :, k] = (fp - fm) / (2 * h)
    J[..., 5, :] *= np.cos(q[..., 0])[..., None]         # gradient of g = row 6 / cos(alpha)
    return J


def main() -> None:
    n = 10_000
    q = poses(n, 7)
    Ja = jacobian(inverse_displacement(GEOM, q))
    Jf = fd_jacobian(q)
    err = np.abs(Jf - Ja).max(axis=(-1, -2))
    t_an_batch = median_time(lambda: jacobian(inverse_displacement(GEOM, q)), repeat=3) / n
    t_fd_batch = median_time(lambda: fd_jacobian(q), repeat=3) / n
    m = 300
    t_an_one = median_time(lambda: [jacobian(inverse_displacement(GEOM, x)) for x in q[:m]], repeat=3) / m
    t_fd_one = median_time(lambda: [fd_jacobian(x) for x in q[:m]], repeat=3) / m
    rows = [["analytic, batch", t_an_batch * 1e6, "-"], ["central FD (h = 1e-6), batch", t_fd_batch * 1e6,
                                                        f"{np.median(err):.1e} median, {err.max():.1e} max"],
            ["analytic, one pose (batch call on one pose)", t_an_one * 1e6, "-"],
            ["central FD, one pose", t_fd_one * 1e6, "as above"]]
    print_table(f"Jacobian ({n} random poses)", ["method", "us per pose", "max |J_fd - J| per pose"], rows)
    print(f"\nFD / analytic time: batch {t_fd_batch / t_an_batch:.1f}x, one pose {t_fd_one / t_an_one:.1f}x")
    write_json("jacobian", {"n": n, "analytic_batch_us": t_an_batch * 1e6, "fd_batch_us": t_fd_batch * 1e6,
                            "analytic_one_us": t_an_one * 1e6, "fd_one_us": t_fd_one * 1e6,
                            "fd_error_median": float(np.median(err)), "fd_error_max": float(err.max())})


if __name__ == "__main__":
    main()
