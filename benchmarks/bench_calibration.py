"""The calibration accuracy table: calibrate simulated machines (test/machine_truth.py: independent of the package's
model; errors of ~1 mm and 0.1 deg) from noisy measured poses with `upu5dof calibrate`, then judge the result on
held-out poses against the noise-free truth. Also: suggested (D-optimal) against random pose sets.

Run: .venv/bin/python benchmarks/bench_calibration.py [--seeds 3] [--heldout 200]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT), str(ROOT / "test")]
from calibration_campaign import SIGMA_O, SIGMA_P, Campaign, errors_against, pose_matrix  # noqa: E402

from upu5dof_ros.config import load_settings  # noqa: E402
from upu5dof_ros.core.solve import solve_inverse  # noqa: E402


def calibrate(doc: dict, work: Path, tag: str) -> tuple:
    """(settings of CALIBRATED.yaml, the --json report, wall seconds) of `upu5dof calibrate` on a document."""
    meas, out = work / f"{tag}.yaml", work / f"{tag}_calibrated.yaml"
    meas.write_text(yaml.safe_dump(doc))
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "upu5dof_ros.cli", "calibrate", str(meas), "--out", str(out), "--json"],
                       cwd=ROOT, capture_output=True, text=True, timeout=600)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise RuntimeError(r.stderr)
    return load_settings(out), json.loads(r.stdout), wall


def forward_errors(camp: Campaign, settings, q: np.ndarray) -> tuple:
    """Position and orientation errors of the calibrated FK (mode nearest the truth) on held-out poses q."""
    model = settings.calibration
    pred, true = [], []
    for act, x in zip(camp.readings_of(q), q):
        T = camp.true_pose(act, x)
        modes = model.forward(act)
        k = modes.nearest(T[:3, 3])
        pred.append(pose_matrix(modes.position[k], modes.quaternion[k]))
        true.append(T)
    return errors_against(pred, true)


def inverse_errors(camp: Campaign, settings, q: np.ndarray) -> np.ndarray:
    """3-D position error of the true machine driven to the calibrated IK's readings for true (reachable) poses."""
    from scipy.spatial.transform import Rotation
    model = settings.calibration
    out = []
    for act, x in zip(camp.readings_of(q), q):
        target = camp.true_pose(act, x)              # a pose the machine really reaches
        sol = model.inverse(target[:3, 3], Rotation.from_matrix(target[:3, :3]).as_quat())
        reached = camp.true_pose(sol.actuators, x)
        out.append(np.linalg.norm(reached[:3, 3] - target[:3, 3]))
    return np.array(out)


def nominal_errors(camp: Campaign, q: np.ndarray) -> np.ndarray:
    return np.array([np.linalg.norm(camp.true_pose(a, x)[:3, 3] - solve_inverse(camp.geometry, x).ik.o)
                     for a, x in zip(camp.readings_of(q), q)])


def rms(x) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--heldout", type=int, default=200)
    ap.add_argument("--design-sizes", type=int, nargs="*", default=[15, 25, 40])
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        for seed in range(args.seeds):
            camp = Campaign.new(100 + seed)
            held = camp.random_q(args.heldout)
            nominal = rms(nominal_errors(camp, held))
            # full pose, 60 random poses
            doc, _, _ = camp.measure(camp.random_q(60))
            s, rep, wall = calibrate(doc, work, f"full{seed}")
            dp, do = forward_errors(camp, s, held)
            di = inverse_errors(camp, s, held)
            row = {"seed": seed, "nominal_rms_mm": nominal * 1e3, "calibrate_s": wall, "rank": rep["rank"],
                   "fwd_rms": rms(dp) / SIGMA_P, "fwd_max": dp.max() / SIGMA_P, "fwd_orient": rms(do) / SIGMA_O,
                   "inv_rms": rms(di) / SIGMA_P, "inv_max": di.max() / SIGMA_P,
                   "rms_after": rep["rms_after"]["position"] / SIGMA_P}
            # position-only tracker, 80 poses
            doc, _, _ = camp.measure(camp.random_q(80), orientation=False)
            s, rep, _ = calibrate(doc, work, f"pos{seed}")
            row["posonly_rms"] = rms(forward_errors(camp, s, held)[0]) / SIGMA_P
            row["posonly_rank"] = rep["rank"]
            # 5 % gross outliers of 1 mm
            doc, _, bad = camp.measure(camp.random_q(60), outliers=0.05)
            s, rep, _ = calibrate(doc, work, f"out{seed}")
            row["outliers_rms"] = rms(forward_errors(camp, s, held)[0]) / SIGMA_P
            found = set(rep["outliers"])
            row["outliers_found"] = f"{len(found & set(bad))}/{len(bad)} (+{len(found - set(bad))})"
            # suggested against random, same sizes
            for n in args.design_sizes:
                plan = work / f"plan{seed}_{n}.yaml"
                r = subprocess.run([sys.executable, "-m", "upu5dof_ros.cli", "calibrate", "--suggest", str(n),
                                    "--out", str(plan), "--seed", str(seed), "--json"], cwd=ROOT, check=True,
                                   capture_output=True, text=True, timeout=600)
                q_plan = np.array(json.loads(r.stdout)["poses"]["q"])
                doc, _, _ = camp.measure(q_plan)
                s, _, _ = calibrate(doc, work, f"sug{seed}_{n}")
                row[f"suggested_{n}"] = rms(forward_errors(camp, s, held)[0]) / SIGMA_P
                doc, _, _ = camp.measure(camp.random_q(n))
                s, _, _ = calibrate(doc, work, f"rnd{seed}_{n}")
                row[f"random_{n}"] = rms(forward_errors(camp, s, held)[0]) / SIGMA_P
            rows.append(row)
            print(json.dumps(row), flush=True)
    keys = [k for k in rows[0] if k != "seed"]
    print("\nfigure                          " + "  ".join(f"seed {r['seed']:>2}" for r in rows))
    for k in keys:
        print(f"{k:<32}" + "  ".join(f"{r[k]:>7.3g}" if isinstance(r[k], float) else f"{str(r[k]):>7}" for r in rows))


if __name__ == "__main__":
    main()
