"""`upu5dof calibrate` (identify a built machine from measured poses, or suggest the poses to measure) and the
calibrated forms of `upu5dof forward` and `upu5dof inverse --pose` (docs/calibration.md)."""
from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import yaml

from .cli_modes import (NO_EQUIVALENT, Verdict, below_base, describe_clearance, equivalent_modes, floor_order,
                        floor_standing, judge, summary)
from .config import Settings, read_yaml_file
from .core.calibration import parameters as table
from .core.calibration.measurements import measurements_document, read_measurements, reading_violations
from .core.calibration.model import CLOSURE_SINGULAR, CalibratedModel, CalibrationError
from .core.clearance import ClearanceModel
from .core.errors import ConfigError
from .core.pose import POLICY_PROJECT, POLICY_REJECT


def add_calibrate_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("calibrate", help="identify the built machine's geometric errors from measured poses "
                       "(or --suggest the poses to measure)")
    p.add_argument("measurements", nargs="?", metavar="MEASUREMENTS.yaml",
                   help="measured poses: measurements: [{actuators, position, orientation (optional)}], noise")
    p.add_argument("--out", help="write CALIBRATED.yaml (a ROS 2 parameter file: --config's values plus the "
                   "identified calibration.*) or, with --suggest, PLAN.yaml")
    p.add_argument("--suggest", type=int, metavar="N", help="write N poses to measure (D-optimal) instead")
    p.add_argument("--position-only", action="store_true", help="--suggest for a tracker that measures no "
                   "orientation")
    p.add_argument("--seed", type=int, default=0, help="--suggest: seed of the random candidates (default 0)")
    p.add_argument("--no-robust", action="store_true", help="plain least squares only (no outlier-robust stage)")
    return p


def _say(message: str) -> None:
    print(f"calibrate: {message}", file=sys.stderr, flush=True)


def _nested(flat: dict) -> dict:
    out: dict = {}
    for name, value in flat.items():
        node = out
        parts = name.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return out


def calibrated_file(base: Optional[str], model: CalibratedModel) -> dict:
    """The ROS 2 parameter file of the base configuration (its text's structure kept) with calibration.* set."""
    data = copy.deepcopy(read_yaml_file(base, ConfigError)) if base else None
    if not isinstance(data, dict):
        data = {}
    section = data.setdefault("/**", {}).setdefault("ros__parameters", {})
    for name, body in data.items():            # a node's own calibration would override the identified one
        if name != "/**" and isinstance(body, dict) and isinstance(body.get("ros__parameters"), dict):
            params = body["ros__parameters"]
            for key in [k for k in params if str(k) == "calibration" or str(k).startswith("calibration.")]:
                del params[key]
    for key in [k for k in section if str(k).startswith("calibration.")]:
        del section[key]                       # dotted spellings in the base file's own section
    section["calibration"] = _nested(model.values())
    return data


def calibrate_command(args: argparse.Namespace, settings: Settings) -> dict:
    """The JSON-able result of `upu5dof calibrate`."""
    base_model = settings.calibration or CalibratedModel(settings.geometry, np.zeros(table.SIZE))
    if args.suggest is not None:
        from .core.calibration.suggest import suggest_poses
        t0 = time.perf_counter()
        s = suggest_poses(base_model, settings.limits, args.suggest, args.position_only, seed=args.seed,
                          progress=_say)
        doc = measurements_document(s["readings"])
        if args.out:
            Path(args.out).write_text(yaml.safe_dump(doc, sort_keys=False))
        return {"suggested": len(s["readings"]), "candidates": s["candidates"], "rank": s["rank"],
                "log_det": s["log_det"], "out": args.out, "run_time_s": time.perf_counter() - t0,
                "poses": {"q": s["q"], "actuators": s["readings"]}}
    if not args.measurements:
        raise ValueError("calibrate needs MEASUREMENTS.yaml (or --suggest N)")
    if not args.out:
        raise ValueError("calibrate needs --out CALIBRATED.yaml")
    from .core.calibration.identify import identify
    data = read_measurements(args.measurements, settings.limits)
    t0 = time.perf_counter()
    result = identify(settings.geometry, data, robust=not args.no_robust, progress=_say)
    report = result.report()
    report["run_time_s"] = time.perf_counter() - t0
    report["poses"] = data.count
    Path(args.out).write_text(yaml.safe_dump(calibrated_file(args.config, result.model), sort_keys=False))
    report["out"] = args.out
    return report


def print_calibrate_table(r: dict) -> None:
    if "suggested" in r:
        print(f"suggested {r['suggested']} poses of {r['candidates']} candidates (D- then I-optimal, {r['rank']} "
              f"identifiable parameters, log det {r['log_det']:.4g})" + (f"; wrote {r['out']}" if r["out"] else ""))
        if not r["out"]:
            for act in r["poses"]["actuators"]:
                print("  actuators:", " ".join(f"{x:.6f}" for x in act))
        return
    b, a = r["rms_before"], r["rms_after"]
    print(f"{r['poses']} poses; {r['rank']} of {r['parameter_count']} parameters identified in {r['run_time_s']:.1f} s")
    for key in ("position", "orientation"):
        if key in b:
            unit, f = ("mm", 1e3) if key == "position" else ("mrad", 1e3)
            print(f"RMS {key} error: nominal model {b[key] * f:.4g} {unit}, calibrated {a[key] * f:.4g} {unit}")
    if r["outliers"]:
        print(f"outliers (left out of the RMS): measurements {r['outliers']}")
    std = r["std"]
    for name, values in r["parameters"].items():
        if any(values):
            print(f"  calibration.{name}: " + ", ".join(f"{v:.4g} +- {s:.2g}" for v, s in zip(values, std[name])))
    for combo in r["unidentifiable"]:
        print(f"  unidentifiable (held at zero): {combo}")
    for w in r.get("warnings", []):
        print("warning:", w)
    print(f"wrote {r['out']}")


def calibrated_forward_report(settings: Settings, actuators: Sequence[float], rates=None) -> dict:
    """`upu5dof forward` on the calibrated machine: every mode's measured frame, listed and judged as on the nominal
    machine (cli_modes: upright above the base first; the limits, condition and clearance at the mode's equivalent
    nominal pose, `equivalent_q`; the readings' limits only where it has none)."""
    model = settings.calibration
    modes = model.forward(actuators)
    equivalents = equivalent_modes(settings, actuators, modes.passive)
    above = [bool((eq.q[4] if eq is not None else modes.position[k][2]) > 0.0) for k, eq in enumerate(equivalents)]
    legs = np.asarray(actuators[:3], dtype=float)
    clearance_model = ClearanceModel(settings.geometry, settings.bodies)
    sols, warnings = [], []
    for n, k in enumerate(floor_order([bool(u) for u in modes.upright], above)):
        eq, upright = equivalents[k], bool(modes.upright[k])
        if eq is None:
            reasons = [f"outside limits: {v}" for v in reading_violations(settings.limits, actuators)]
            base = [] if above[k] or not upright else [below_base(float(modes.position[k][2]))]
            v = Verdict(not reasons, above[k], None, reasons + [NO_EQUIVALENT] + base)
        else:
            v = judge(settings, clearance_model, eq.q, legs, eq.condition, (), upright)
        warnings += [f"solution {n}: {x}" for x in v.warnings]
        entry = {"position": modes.position[k], "quaternion_xyzw": modes.quaternion[k], "passive": modes.passive[k],
                 "upright": upright, "above_base": v.above_base, "within_limits": v.within_limits,
                 "clearance": v.clearance, "equivalent_q": None if eq is None else eq.q}
        if rates is not None:
            entry["twist"] = model.actuator_jacobian(actuators, modes.passive[k]) @ np.asarray(rates, float)
        sols.append(entry)
    return {"status": modes.status if modes.count else "no_solution", "calibrated": True,
            "actuators": {"names": list(settings.joint_names), "position": list(actuators)},
            "solutions": sols, "floor_standing": floor_standing(sols), "warnings": warnings}


def calibrated_inverse_report(settings: Settings, pose: Sequence[float], twist=None, wrench=None,
                              project: bool = False) -> dict:
    """`upu5dof inverse --pose` on the calibrated machine: the readings that put the measured frame at the pose (or,
    with --project, at its projection onto the calibrated 5-D pose set), through the inverse node's solver
    (core.calibration.solver: rates by the calibrated J, static efforts -J^T W, a mass model's on top)."""
    from .core.calibration.solver import CalibratedPoseSolver
    mass = None if settings.mass.is_static else settings.mass
    solver = CalibratedPoseSolver(settings.calibration, POLICY_PROJECT if project else POLICY_REJECT,
                                  settings.constraint_tolerance, None, mass)
    eq = solver.equivalent(pose[:3], pose[3:], twist)                  # raises what the policy refuses
    sol = solver.solve_equivalent(eq, None, wrench)
    if eq.jacobian is None:                                            # the IK's own J there (Equivalent)
        raise CalibrationError(CLOSURE_SINGULAR)
    J = eq.jacobian
    warnings = [f"outside limits: {v}" for v in reading_violations(settings.limits, sol.actuators)]
    warnings += list(sol.notes)
    if mass is not None:
        warnings.append("with a mass model the gravity and inertial efforts are the nominal model's at the same "
                        "readings (docs/calibration.md)")
    return {"calibrated": True,
            "pose": {"position": eq.reached_position, "quaternion_xyzw": eq.reached_quaternion,
                     "target": {"position": list(pose[:3]), "quaternion_xyzw": list(pose[3:])},
                     "residual": {"position": eq.residuals[0], "orientation": eq.residuals[1]}},
            "actuators": {"names": list(settings.joint_names), "position": sol.actuators,
                          "velocity": None if twist is None else sol.velocity,
                          "effort": None if wrench is None or sol.efforts is None else sol.efforts[:5]},
            "jacobian": J, "warnings": warnings}


def print_calibrated_table(r: dict) -> None:
    if "solutions" in r:
        print(f"status: {r['status']}, {len(r['solutions'])} assembly mode(s) of the calibrated machine")
        for k, s in enumerate(r["solutions"]):
            note = " (flipped: from a nominal mode with |beta| >= 90 deg)" if not s["upright"] else \
                "" if s["above_base"] else " (below the base)"
            print(f"[{k}] measured frame position [m]:", " ".join(f"{x:.9g}" for x in s["position"]),
                  "  quaternion xyzw:", " ".join(f"{x:.9g}" for x in s["quaternion_xyzw"]) + note)
            print("    clearance (at the equivalent nominal pose):", describe_clearance(s["clearance"]))
        if r["solutions"]:
            print(summary(r))
    else:
        p, a = r["pose"], r["actuators"]
        print("calibrated IK: measured frame at", " ".join(f"{x:.9g}" for x in p["position"]), "quaternion xyzw",
              " ".join(f"{x:.9g}" for x in p["quaternion_xyzw"]))
        for k, name in enumerate(a["names"]):
            print(f"{name:>9} {a['position'][k]:.9g}")
    for w in r["warnings"]:
        print("warning:", w)
