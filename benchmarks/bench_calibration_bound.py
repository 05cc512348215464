"""Calibration: how far the held-out forward error of bench_calibration.py's 60-pose calibrations is from what the
measurements can give at all. For the same machines, held-out poses and measurements as bench_calibration.py (the
same seeds and draws), the calibration in process (core.calibration.identify, what `upu5dof calibrate` runs), and
for each held-out pose the Cramer-Rao expectation of its squared position error, trace(J_p Cov J_p^T) (J_p: the
measured frame's origin per parameter there, core.calibration.jacobian.pose_jacobian; Cov: the identification's
covariance under the stated noise). No unbiased estimator does better than that expectation on average.

Run: .venv/bin/python benchmarks/bench_calibration_bound.py [--seeds 3] [--heldout 200]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "test")]
from calibration_campaign import SIGMA_P, Campaign  # noqa: E402

from upu5dof_ros.core.calibration.identify import identify  # noqa: E402
from upu5dof_ros.core.calibration.jacobian import joint_values, pose_jacobian  # noqa: E402
from upu5dof_ros.core.calibration.measurements import parse_measurements  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--heldout", type=int, default=200)
    args = ap.parse_args()
    print(f"{'seed':>4} {'achieved RMS':>13} {'expected RMS':>13} {'achieved max':>13} {'expected max':>13}"
          f" {'worst pose: achieved / expected std':>37}   (sigma_p)")
    for seed in range(args.seeds):
        camp = Campaign.new(100 + seed)                  # the draws of bench_calibration.py, in its order
        held = camp.random_q(args.heldout)
        doc, _, _ = camp.measure(camp.random_q(60))
        result = identify(camp.geometry, parse_measurements(doc, camp.limits))
        model = result.model
        errors, passive = [], []
        acts = camp.readings_of(held)
        for act, x in zip(acts, held):
            T = camp.true_pose(act, x)
            modes = model.forward(act)
            k = modes.nearest(T[:3, 3])
            errors.append(np.linalg.norm(modes.position[k] - T[:3, 3]))
            passive.append(modes.passive[k])
        errors = np.array(errors)
        J = pose_jacobian(camp.geometry, model.errors, model.packed, joint_values(model.packed, acts,
                                                                                  np.array(passive)))[:, :3]
        expected = np.sqrt(np.einsum("nip,pq,niq->n", J, result.covariance, J))   # per pose: sqrt(E |dp|^2)
        # the expected maximum over the poses: each error is a 3-D Gaussian; sampled (seeded) from its covariance
        rng = np.random.default_rng(seed)
        cov_p = np.einsum("nip,pq,njq->nij", J, result.covariance, J)
        L = np.linalg.cholesky(cov_p + 1e-30 * np.eye(3))
        draws = np.linalg.norm(np.einsum("nij,snj->sni", L, rng.standard_normal((400, len(held), 3))), axis=-1)
        worst = int(np.argmax(errors))
        print(f"{seed:>4} {np.sqrt(np.mean(errors ** 2)) / SIGMA_P:>13.2f} "
              f"{np.sqrt(np.mean(expected ** 2)) / SIGMA_P:>13.2f} {errors.max() / SIGMA_P:>13.2f} "
              f"{np.median(draws.max(axis=1)) / SIGMA_P:>13.2f} "
              f"{errors[worst] / SIGMA_P:>18.2f} / {expected[worst] / SIGMA_P:<16.2f}", flush=True)


if __name__ == "__main__":
    main()
