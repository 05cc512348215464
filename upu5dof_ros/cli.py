"""`upu5dof` command line: offline inverse and forward kinematics/statics with tables or JSON.

Exit status 0 on success, 2 on invalid input (one line on stderr). Non-finite numbers never reach the JSON:
what cannot be computed (efforts at a singular pose, ...) is null, with the reason in `warnings`. `inverse` and
`forward` give each pose's clearance (core.clearance: the closest pair of bodies, base frame); below
limits.min_clearance (with limits.check_clearance) it is a warning, like a pose outside the limits. `forward`
lists the modes upright with the platform above the base first (cli_modes), each with `above_base` (Zo > 0),
`floor_standing` the indices of those a floor-standing machine can reach, and a warning for an upright mode below
the base; on the calibrated machine (cli_calibrate) the same, at each mode's equivalent nominal pose.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

import yaml

from .cli_calibrate import (add_calibrate_parser, calibrate_command, calibrated_forward_report,
                            calibrated_inverse_report, print_calibrate_table, print_calibrated_table)
from .cli_design import add_design_parser, design_command, print_design_table
from .cli_machine import add_machine_parser, machine_command, print_machine_table
from .cli_stiffness import add_stiffness_parser, print_stiffness_table, stiffness_command
from .cli_modes import describe_clearance, floor_order, floor_standing, judge, pose_clearance, summary
from .cli_plan import add_plan_parser, plan_command, print_plan_table
from .cli_record import add_record_parsers, plot_command, print_plot_table, print_record_table, record_command
from .config import Settings, load_settings
from .core.clearance import ClearanceModel
from .core.errors import Upu5dofError
from .core.solve import solve_inverse, solve_pose
from .core.motion import forward_modes
from .core.pose import POLICY_PROJECT, POLICY_REJECT
from .core.validation import unit_quaternion


def jsonable(x: Any) -> Any:
    """Nested dicts/lists/arrays as plain JSON values; non-finite floats become None (JSON has no NaN/Inf)."""
    if isinstance(x, dict):
        return {k: jsonable(v) for k, v in x.items()}
    if isinstance(x, np.ndarray):
        x = x.tolist()
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _limit_warnings(settings: Settings, q: np.ndarray, legs: np.ndarray, cond: float) -> list[str]:
    return settings.limits.verdict(q, legs, cond)


def inverse_report(settings: Settings, q: Optional[Sequence[float]], twist=None, accel=None, wrench=None,
                   project: bool = False, pose: Optional[Sequence[float]] = None) -> dict:
    """The JSON-able result of `upu5dof inverse` (pose parameters q, or a 6-D pose: position + quaternion xyzw)."""
    dynamic = not settings.mass.is_static
    policy = POLICY_PROJECT if project else POLICY_REJECT
    mass = settings.mass if dynamic else None
    if pose is not None:
        pose = [*pose[:3], *unit_quaternion(pose[3:]).tolist()]       # refused unless unit (the nodes' rule)
        s = solve_pose(settings.geometry, pose[:3], pose[3:], twist, accel, wrench, policy=policy,
                       tolerance=settings.constraint_tolerance, mass=mass)
    else:
        s = solve_inverse(settings.geometry, q, twist, accel, wrench, policy=policy,
                          twist_tolerance=settings.constraint_tolerance,
                          accel_tolerance=settings.constraint_tolerance, mass=mass)
    clearance, clear_warnings = pose_clearance(ClearanceModel(settings.geometry, settings.bodies), settings,
                                               s.ik.q)
    warnings = list(s.notes) + _limit_warnings(settings, s.ik.q, s.ik.legs, s.condition) + clear_warnings
    if dynamic:
        warnings.append(MASSLESS_ROD_LOADS)
    effort = None if s.efforts is None else s.efforts[:5]
    extra = {"dynamics": None if s.dynamics is None else s.dynamics.as_dict()} if dynamic else {}
    return {
        "pose": {"q": s.ik.q, "position": s.ik.o, "quaternion_xyzw": s.quaternion},
        "twist": s.twist, "accel": s.accel, "wrench": s.wrench,
        "actuators": {"names": list(settings.joint_names), "position": s.ik.actuators, "velocity": s.velocity,
                      "acceleration": s.acceleration, "effort": effort},
        "constraint": {
            "force": None if s.efforts is None else float(s.efforts[5]),
            "direction": s.line.c, "point": s.line.Q, "Tc": s.Tc, "Tb": s.Tb,
            "rod_torsion": None if s.rod is None else float(s.rod.torsion),
            "bending_moment_platform": None if s.rod is None else float(s.rod.bending_platform_norm),
            "bending_moment_base": None if s.rod is None else float(s.rod.bending_base_norm),
        },
        "jacobian": s.J, "det_j": s.det, "condition_number": s.condition, "clearance": clearance,
        "warnings": warnings + ([] if math.isfinite(s.condition) else ["J is exactly singular"]),
        **extra,
    }


#: With a mass model, the rod loads still come from the efforts' rows of J (the UPU leg's wrench when legs are
#: massless): the inertia and weight of the legs themselves are not in them.
MASSLESS_ROD_LOADS = ("with a mass model, Tc, Tb and the rod loads treat the legs as massless (from the dynamic "
                      "efforts through the rows of J)")


def forward_report(settings: Settings, actuators: Sequence[float], rates=None, accels=None) -> dict:
    """The JSON-able result of `upu5dof forward`: the modes upright and above the base first (cli_modes)."""
    status, modes, outside = forward_modes(settings.geometry, actuators, rates, accels)
    warnings: list[str] = []
    if status == "continuum":
        warnings.append("alpha = lambda = 0 with r1 = r3: the platform has a self-motion (a continuum of poses)")
    if outside:
        warnings.append(f"{outside} real solution(s) with |beta| >= 90 deg: the platform flipped through R1 || R4 "
                        f"(listed with \"upright\": false)")
    sols = []
    legs = np.asarray(actuators[:3], dtype=float)    # every mode reproduces them (FK round trip, 1e-9 m)
    model = ClearanceModel(settings.geometry, settings.bodies)
    for k, i in enumerate(floor_order([m.upright for m in modes], [m.q[4] > 0.0 for m in modes])):
        m = modes[i]
        v = judge(settings, model, m.q, legs, m.condition, m.notes, m.upright)
        warnings += [f"solution {k}: {x}" for x in v.warnings]
        entry = {"q": m.q, "upright": m.upright, "above_base": v.above_base, "position": m.position,
                 "quaternion_xyzw": m.quaternion, "condition_number": m.condition, "within_limits": v.within_limits,
                 "clearance": v.clearance}
        if rates is not None:
            entry["twist"] = m.twist
        if accels is not None:
            entry["accel"] = m.accel
        sols.append(entry)
    return {"status": status, "actuators": {"names": list(settings.joint_names), "position": list(actuators)},
            "solutions": sols, "floor_standing": floor_standing(sols), "warnings": warnings}


def _fmt(v: Any, width: int = 12) -> str:
    if v is None:
        return "null".rjust(width)
    return " ".join(f"{x:>{width}.6g}" for x in np.atleast_1d(v))


def print_inverse_table(r: dict) -> None:
    p, a, c = r["pose"], r["actuators"], r["constraint"]
    print("pose q (alpha, beta, lambda [rad], Yo, Zo [m]):", _fmt(p["q"]))
    print("position o [m]:                              ", _fmt(p["position"]))
    print("quaternion (x, y, z, w):                     ", _fmt(p["quaternion_xyzw"]))
    units = ["m", "m", "m", "rad", "rad"]
    eff_units = ["N", "N", "N", "N m", "N m"]
    print(f"{'actuator':>9} {'position':>14} {'velocity':>14} {'accel':>14} {'effort':>14}")
    for k, name in enumerate(a["names"]):
        eff = "null" if a["effort"] is None else f"{a['effort'][k]:.6g} {eff_units[k]}"
        print(f"{name:>9} {a['position'][k]:>10.6g} {units[k]:<3} {a['velocity'][k]:>10.6g} {units[k] + '/s':<5}"
              f"{a['acceleration'][k]:>10.6g} {units[k] + '/s2':<6}{eff:>16}")
    print(f"constraint force Fc [N]: {c['force']}, direction c: {_fmt(c['direction'], 9)}, point Q [m]: "
          f"{_fmt(c['point'], 9)}")
    print(f"Tc (Eq. 12c) [N m]: {c['Tc']}   Tb = Fc r2 [N m]: {c['Tb']}   rod torsion [N m]: {c['rod_torsion']}")
    print(f"bending moment at a2 / A2 [N m]: {c['bending_moment_platform']} / {c['bending_moment_base']}")
    print(f"det J: {r['det_j']:.6g}   condition number (unit-free): {r['condition_number']:.6g}")
    print("clearance:", describe_clearance(r["clearance"]))
    if r.get("dynamics"):
        d = r["dynamics"]
        print(f"{'effort':>9} {'total':>12} {'static':>12} {'gravity':>12} {'inertial':>12}")
        for k, name in enumerate(a["names"] + ["Fc"]):
            parts = [d[p][k] for p in ("efforts", "static", "gravity", "inertial")] if k < 5 else \
                [d["constraint_force"][p] for p in ("total", "static", "gravity", "inertial")]
            print(f"{name:>9} " + " ".join(f"{x:>12.6g}" for x in parts))
    for w in r["warnings"]:
        print("warning:", w)


def print_forward_table(r: dict) -> None:
    print(f"status: {r['status']}, {len(r['solutions'])} assembly mode(s), upright above the base first")
    for k, s in enumerate(r["solutions"]):
        note = " (flipped: |beta| >= 90 deg)" if not s["upright"] else "" if s["above_base"] else " (below the base)"
        print(f"[{k}] q (alpha, beta, lambda [rad], Yo, Zo [m]):", _fmt(s["q"]) + note)
        print("    position [m]:", _fmt(s["position"]), "  quaternion xyzw:", _fmt(s["quaternion_xyzw"]))
        if "twist" in s:
            print("    twist [m/s, rad/s]:", _fmt(s["twist"]))
        if "accel" in s:
            print("    accel [m/s2, rad/s2]:", _fmt(s["accel"]))
        print("    clearance:", describe_clearance(s["clearance"]))
    if r["solutions"]:
        print(summary(r))
    for w in r["warnings"]:
        print("warning:", w)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="upu5dof", description="Kinematics and statics of the 2SPS+UPU manipulator "
                                "(Lu et al., Robotica 2012), SI units, base frame.")
    sub = p.add_subparsers(dest="command", required=True)
    inv = sub.add_parser("inverse", help="pose -> actuators, efforts, constraint loads")
    target = inv.add_mutually_exclusive_group(required=True)
    target.add_argument("--q", nargs=5, type=float, metavar=("ALPHA", "BETA", "LAMBDA", "YO", "ZO"))
    target.add_argument("--pose", nargs=7, type=float, metavar=("X", "Y", "Z", "QX", "QY", "QZ", "QW"),
                        help="a 6-D pose instead: position (m) and quaternion xyzw of the platform frame (of the "
                             "measured frame with calibration.*)")
    inv.add_argument("--twist", nargs=6, type=float, metavar="V", help="vx vy vz wx wy wz (m/s, rad/s)")
    inv.add_argument("--accel", nargs=6, type=float, metavar="A", help="ax ay az ex ey ez (m/s2, rad/s2)")
    inv.add_argument("--wrench", nargs=6, type=float, metavar="W",
                     help="Fx Fy Fz Tx Ty Tz on the platform at o (N, N m)")
    inv.add_argument("--project", action="store_true", help="project an inadmissible pose/twist/accel instead of "
                     "refusing (also with constraint_policy: project in --config)")
    fwd = sub.add_parser("forward", help="actuators -> every assembly mode")
    fwd.add_argument("--actuators", nargs=5, type=float, required=True, metavar=("R1", "R2", "R3", "ALPHA", "LAMBDA"))
    fwd.add_argument("--rates", nargs=5, type=float, metavar="RATE", help="actuator rates (m/s, rad/s)")
    fwd.add_argument("--accels", nargs=5, type=float, metavar="ACC", help="actuator accelerations (m/s2, rad/s2)")
    wsp = sub.add_parser("workspace", help="reachable workspace: volume, error, extents, symmetry (+ figures)")
    wsp.add_argument("--leg-min", type=float, help="override limits.leg_min (m)")
    wsp.add_argument("--leg-max", type=float, help="override limits.leg_max (m)")
    wsp.add_argument("--angle-limit", type=float,
                     help="joint-cone limit: largest angle of a leg from the base normal (rad)")
    wsp.add_argument("--max-tilt", type=float, help="largest platform tilt from the base normal (deg)")
    wsp.add_argument("--min-leg-distance", type=float, help="smallest distance between the leg axes (m): the "
                     "axes-only proxy of interference (the lines A_i a_i; no radii, plates or tool), certified")
    wsp.add_argument("--clearance", type=float, metavar="M",
                     help="the interference-free volume: also require a clearance >= M (m) of the body model "
                          "(bodies.*, tool.*, workpiece.*; docs/clearance.md) at each position's witness pose")
    wsp.add_argument("--resolution", type=float, nargs="+", default=[0.04, 0.02, 0.01],
                     help="grid steps (m), coarse to fine (default 0.04 0.02 0.01)")
    wsp.add_argument("--out", help="write workspace_3d.png and workspace_views.png here")
    rep = sub.add_parser("report", help="Markdown design report with figures")
    rep.add_argument("--out", required=True, help="output folder")
    urd = sub.add_parser("urdf", help="print a URDF of the mechanism (a tree; see upu5dof_ros.description)")
    urd.add_argument("--ros2-control", choices=("mock", "topic"),
                     help="add a <ros2_control> block: mock_components/GenericSystem, or joint_state_topic_hardware_"
                          "interface/JointStateTopicSystem on [/NS]/sim/joint_commands and [/NS]/sim/joint_states")
    ctl = sub.add_parser("controllers", help="print the ros2_control controllers file (msg_config/"
                         "ros2_controllers.yaml) for the URDF's joints")
    for s in (urd, ctl):
        s.add_argument("--prefix", default="", help="prefix every joint and link (and both frames, the robot's and "
                       "the ros2_control names; the hardware topics and controller nodes go in the namespace /NS: "
                       "the prefix without its trailing '_'): one of several machines in one TF tree")
    pln = add_plan_parser(sub)
    mch = add_machine_parser(sub)
    add_record_parsers(sub)          # record, plot: with their own --config and --json
    dsg = add_design_parser(sub)
    cal = add_calibrate_parser(sub)
    add_stiffness_parser(sub)        # stiffness: with its own --config and --json
    for s in (inv, fwd, wsp, rep, urd, ctl, pln, dsg, cal, mch):
        s.add_argument("--config", help="ROS 2 parameter file (default: built-in = msg_config/upu5dof.yaml)")
    for s in (inv, fwd, wsp, rep, pln, dsg, cal, mch):
        s.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def _progress(enabled: bool):
    """A one-line progress bar on stderr (None when stderr is not a terminal or under --json)."""
    if not enabled:
        return None

    def show(level: int, k: int, n: int) -> None:
        width = 30
        done = int(width * k / n)
        sys.stderr.write(f"\r  grid {level + 1}: [{'#' * done}{'.' * (width - done)}] {k}/{n} slices")
        if k == n:
            sys.stderr.write("\n")
        sys.stderr.flush()
    return show


def workspace_command(args, settings: Settings) -> dict:
    from dataclasses import replace
    from .analysis import plots
    from .analysis import workspace as ws
    from .analysis.report import workspace_summary
    lim = settings.limits
    lim = replace(lim, leg_min=args.leg_min if args.leg_min is not None else lim.leg_min,
                  leg_max=args.leg_max if args.leg_max is not None else lim.leg_max)
    settings = replace(settings, limits=lim)
    options = ws.WorkspaceOptions(cone_limit=args.angle_limit,
                                  max_tilt=None if args.max_tilt is None else math.radians(args.max_tilt),
                                  min_leg_distance=args.min_leg_distance, min_clearance=args.clearance,
                                  bodies=settings.bodies)
    study, summary = workspace_summary(settings, options, args.resolution,
                                       _progress(sys.stderr.isatty() and not args.json))
    if args.out:
        summary["figures"] = [str(plots.workspace_3d(study.grids[-1], Path(args.out))),
                              str(plots.workspace_views(study.grids[-1], Path(args.out)))]
    return summary


def print_workspace_table(r: dict) -> None:
    clear = "" if r.get("min_clearance_m") is None else \
        f" (interference-free: clearance >= {r['min_clearance_m'] * 1e3:g} mm at the witness poses)"
    err = "n/a" if r["volume_error_m3"] is None else f"{r['volume_error_m3']:.5f} m^3"
    print(f"volume: {r['volume_m3']:.5f} m^3 +- {err}{clear}")
    for c in r["convergence"]:
        print(f"  grid {c['h_m'] * 100:5.1f} cm: {c['volume_m3']:.5f} m^3")
    for axis, (lo, hi) in r["extents"].items():
        print(f"extent {axis}: {lo:.3f} .. {hi:.3f} m")
    print(f"symmetry mismatch about O-YZ: {r['symmetry_mismatch']:.3g}")
    for f in r.get("figures", []):
        print("wrote", f)


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        settings = load_settings(args.config, node_names=("upu5dof_inverse", "upu5dof_forward"))
        if args.command in ("urdf", "controllers"):
            from .controllers import controllers_yaml
            from .description import prefixed, urdf
            if args.prefix and not all(c.isalnum() or c in "_/" for c in args.prefix):
                raise ValueError(f"--prefix must be letters, digits, '_' or '/', got {args.prefix!r}")
            machine = prefixed(settings, args.prefix) if args.prefix else settings
            sys.stdout.write(controllers_yaml(machine) if args.command == "controllers"
                             else urdf(machine, args.ros2_control))
            return 0
        # --project, or constraint_policy: project in --config (the nodes' parameter), projects off-constraint input
        project = getattr(args, "project", False) or settings.constraint_policy == POLICY_PROJECT
        if args.command == "inverse" and args.pose is not None and settings.calibration is not None:
            if args.accel is not None:
                raise ValueError("--accel is not modelled on the calibrated machine (twist and wrench are)")
            report = calibrated_inverse_report(settings, args.pose, args.twist, args.wrench, project)
            printer = print_calibrated_table
        elif args.command == "inverse":
            report = inverse_report(settings, args.q, args.twist, args.accel, args.wrench, project, args.pose)
            printer = print_inverse_table
        elif args.command == "forward" and settings.calibration is not None:
            if args.accels is not None:
                raise ValueError("--accels is not modelled on the calibrated machine (--rates is)")
            report = calibrated_forward_report(settings, args.actuators, args.rates)
            printer = print_calibrated_table
        elif args.command == "forward":
            report = forward_report(settings, args.actuators, args.rates, args.accels)
            printer = print_forward_table
        elif args.command == "calibrate":
            report = calibrate_command(args, settings)
            printer = print_calibrate_table
        elif args.command == "stiffness":
            report = stiffness_command(args, settings)
            printer = print_stiffness_table
        elif args.command == "workspace":
            report = workspace_command(args, settings)
            printer = print_workspace_table
        elif args.command == "machine":
            report = machine_command(args, settings)
            printer = print_machine_table
        elif args.command == "plan":
            report = plan_command(args, settings)
            printer = lambda r: print_plan_table(r, settings, args.plot)  # noqa: E731
        elif args.command == "design":
            report = design_command(args, settings)
            printer = lambda r: print_design_table(r, args.out)  # noqa: E731
        elif args.command == "record":
            report = record_command(args, settings)
            printer = print_record_table
        elif args.command == "plot":
            report = plot_command(args, settings)
            printer = print_plot_table
        else:
            from .analysis.report import write_report
            report = write_report(settings, Path(args.out), _progress(sys.stderr.isatty() and not args.json))
            printer = lambda r: print(f"wrote {Path(args.out) / 'report.md'} in {r['run_time_s']:.0f} s")  # noqa: E731
    except (Upu5dofError, ValueError, OSError, yaml.YAMLError) as exc:
        print(f"upu5dof: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(jsonable(report), allow_nan=False))
    else:
        printer(report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
