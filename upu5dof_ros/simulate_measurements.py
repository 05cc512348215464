"""`python -m upu5dof_ros.simulate_measurements PLAN.yaml --out MEASUREMENTS.yaml`: measure a plan's poses on a
simulated built machine (docs/calibration.md, the worked example): a machine with random geometric errors of
about --error mm and --angle deg (seeded), its FK at each planned reading (the mode nearest the nominal one), plus
Gaussian tracker noise. It writes the true errors beside the output (<MEASUREMENTS>_truth.yaml) to compare a
calibration with.

Stand-in for a laser tracker, for trying the workflow: the package's tests judge the calibration against an
independent model of a built machine (test/machine_truth.py), not this one.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import yaml

from .config import load_settings
from .core.calibration import parameters as table
from .core.calibration.measurements import MeasurementError, measurements_document
from .core.calibration.model import CalibratedModel
from .core.errors import Upu5dofError
from .core.files import read_yaml_file
from .core.forward import forward_displacement
from .core.pose import q_to_position_quaternion
from .core.rotations import quaternion_from_rotvec, quaternion_product


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m upu5dof_ros.simulate_measurements",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("plan", metavar="PLAN.yaml", help="`upu5dof calibrate --suggest N --out PLAN.yaml`")
    ap.add_argument("--out", required=True, help="MEASUREMENTS.yaml to write")
    ap.add_argument("--config", help="ROS 2 parameter file (default: built-in)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--error", type=float, default=1.0, help="size of the joint position errors (mm)")
    ap.add_argument("--angle", type=float, default=0.1, help="size of the axis tilts and angle offsets (deg)")
    ap.add_argument("--noise", type=float, nargs=2, default=[1e-5, 2e-5], metavar=("SIGMA_P", "SIGMA_O"),
                    help="tracker noise: m per coordinate, rad per rotation-vector component")
    ap.add_argument("--position-only", action="store_true", help="a tracker that measures no orientation")
    args = ap.parse_args(argv)
    try:
        settings = load_settings(args.config)
        plan = read_yaml_file(args.plan, MeasurementError, keys=("measurements", "noise"), required=("measurements",))
        readings = np.array([row["actuators"] for row in plan["measurements"]], dtype=float)
        rng = np.random.default_rng(args.seed)
        scale = np.where(np.array([u == "rad" for u in table.UNITS]), np.radians(args.angle), args.error * 1e-3)
        truth = CalibratedModel(settings.geometry, scale * rng.standard_normal(table.SIZE))
        positions, quats = [], []
        for act in readings:
            nominal = forward_displacement(settings.geometry, act).solutions()
            modes = truth.forward(act)
            if len(nominal) == 0 or modes.count == 0:
                raise MeasurementError(f"the simulated machine does not assemble at readings {act.tolist()}")
            p0, _ = q_to_position_quaternion(settings.geometry, nominal[np.argmin(np.abs(nominal[:, 1]))])
            k = modes.nearest(p0)
            positions.append(modes.position[k] + args.noise[0] * rng.standard_normal(3))
            quats.append(quaternion_product(quaternion_from_rotvec(args.noise[1] * rng.standard_normal(3)),
                                            modes.quaternion[k]))     # turned by the noise, base frame
        doc = measurements_document(readings, np.array(positions), None if args.position_only else np.array(quats),
                                    {"position": args.noise[0], "orientation": args.noise[1]})
        Path(args.out).write_text(yaml.safe_dump(doc, sort_keys=False))
        truth_path = Path(args.out).with_name(Path(args.out).stem + "_truth.yaml")
        truth_path.write_text(yaml.safe_dump({"calibration": truth.values()}, sort_keys=False))
    except (Upu5dofError, ValueError, OSError, KeyError, TypeError) as exc:
        print(f"simulate_measurements: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    print(f"wrote {args.out} ({len(readings)} poses) and {truth_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
