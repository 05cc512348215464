"""`upu5dof machine PROGRAM`: a CAM program (APT CL, or a CSV of x y z i j k feed) to drive trajectories within the
tolerance, the feed and every drive limit (docs/machining.md). The machine, the tool, the part frame, the limits and
the mass model come from --config; the rate from --rate (default plan.rate). With calibration.* set the plan is the
calibrated machine's (its tool IK: its readings put its tip on the program; q: their equivalent nominal pose).
"""
from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import numpy as np

from .config import Settings
from .core.machining.program import ProgramError


def add_machine_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("machine", help="a CAM program (APT CL or CSV) to drive trajectories within the tolerance, "
                       "the feed and the drive limits")
    p.add_argument("program", metavar="PROGRAM", help="APT CL (GOTO, FEDRAT, RAPID, ...) or .csv (x y z i j k feed "
                   "in m and m/s), in the part frame (workpiece.*)")
    p.add_argument("--tolerance", type=float, default=1e-5, metavar="M",
                   help="largest distance of the tip from the programmed polyline (m; default 1e-5)")
    p.add_argument("--angle-tolerance", type=float, default=1e-3, metavar="RAD",
                   help="largest angle of the tool axis from the programmed axis (rad; default 1e-3)")
    p.add_argument("--exact-stop", action="store_true", help="no corner blends: stop at every point")
    p.add_argument("--rate", type=float, help="samples per second (Hz; default plan.rate)")
    p.add_argument("--no-jerk-limit", action="store_true",
                   help="the acceleration-limited (TOPP-RA) plan, for comparison")
    p.add_argument("--wrench", type=float, nargs=6, metavar=("FX", "FY", "FZ", "TX", "TY", "TZ"),
                   help="a constant process load at the tool tip, in the part frame (N, N m)")
    p.add_argument("--plot", metavar="FILE.png", help="draw the tip path coloured by feed, the drives' use of "
                   "their limits and the contour error")
    return p


def machine_command(args: argparse.Namespace, settings: Settings) -> dict:
    """The JSON-able result of `upu5dof machine` (ProgramError, with the line, when it cannot be run)."""
    from .core.clearance import check_for
    from .core.machining.plan import plan_program
    from .core.machining.program import read_program
    rate = settings.plan_rate if args.rate is None else float(args.rate)
    if not (np.isfinite(rate) and rate > 0.0):
        raise ProgramError(f"--rate must be a positive number of samples per second, got {args.rate}")
    program = read_program(args.program)
    plan = plan_program(settings.geometry, settings.limits, settings.actuator_limits, settings.mass,
                        settings.bodies.tool, settings.bodies.workpiece, program, rate, tolerance=args.tolerance,
                        angle_tolerance=args.angle_tolerance, exact_stop=args.exact_stop,
                        jerk_limit=not args.no_jerk_limit, wrench=args.wrench, clearance=check_for(settings),
                        calibration=settings.calibration)
    smp = plan.samples
    report = {"duration": plan.duration, "rate": rate, "points": len(program), "length": program.length,
              "solve_time_s": plan.solve_time_s, "max_contour_error": float(np.max(smp.contour_error)),
              "max_axis_error": float(np.max(smp.axis_error)), "peak_jerk": plan.peak_jerk,
              "warnings": list(program.warnings),
              "samples": {"t": smp.t, "q": smp.q, "actuators": smp.actuators, "velocity": smp.velocity,
                          "acceleration": smp.acceleration, "effort": smp.effort,
                          "tool_position": smp.tool_position, "tool_axis": smp.tool_axis, "feed": smp.feed,
                          "limit": smp.limit, "contour_error": smp.contour_error}}
    report["feed_bound_s"] = _feed_bound(program)
    report["time_at_feed_s"] = plan.time_at_feed
    report.update(tip_deflection(settings, smp.q, args.wrench))
    if report["max_deflection"] is not None and report["max_deflection"] > args.tolerance:
        report["warnings"].append(f"the tip deflects up to {report['max_deflection'] * 1e6:.3g} um under --wrench "
                                  f"(stiffness.*, docs/stiffness.md), beyond the contour tolerance "
                                  f"{args.tolerance * 1e6:.3g} um")
    if args.plot:
        machine_figure(report, settings, Path(args.plot))
    return report


#: The tip's deflection is evaluated on at most this many samples, evenly spaced (it varies with the pose only).
DEFLECTION_SAMPLES = 20000


def tip_deflection(settings: Settings, q: np.ndarray, wrench) -> dict:
    """{"max_deflection": m, "max_deflection_rotation": rad} of the tip along the samples' poses q (N, 5) under the
    process load `wrench` (F, T at the tip, part frame; core.stiffness with the mass model's preload), both None
    without a wrench."""
    if wrench is None:
        return {"max_deflection": None, "max_deflection_rotation": None}
    from .core.stiffness import stiffness_batch
    R = np.asarray(settings.bodies.workpiece.rotation)
    W = np.concatenate([R @ np.asarray(wrench[:3], float), R @ np.asarray(wrench[3:], float)])   # base frame
    pick = np.unique(np.linspace(0, len(q) - 1, min(len(q), DEFLECTION_SAMPLES)).round().astype(int))
    batch = stiffness_batch(settings.geometry, settings.stiffness, settings.bodies.tool, np.asarray(q)[pick], W,
                            mass=settings.mass)
    d = batch.deflection
    return {"max_deflection": float(np.nanmax(np.linalg.norm(d[:, :3], axis=1))),
            "max_deflection_rotation": float(np.nanmax(np.linalg.norm(d[:, 3:], axis=1)))}


def _feed_bound(program) -> float:
    """length / F summed over the feed moves (rapids excluded): no machine is faster."""
    d = np.linalg.norm(np.diff(program.points, axis=0), axis=1)
    f = program.feed[1:]
    return float(np.sum(np.where(np.isfinite(f), d / np.where(np.isfinite(f), f, 1.0), 0.0)))


def print_machine_table(report: dict) -> None:
    """The cycle time, the feed statistics and what limited the feed, for how long."""
    smp = report["samples"]
    feed, t = np.asarray(smp["feed"], dtype=float), np.asarray(smp["t"], dtype=float)
    dt = np.diff(t, append=t[-1])
    print(f"cycle time: {report['duration']:.3f} s ({report['points']} points, {report['length'] * 1e3:.1f} mm; "
          f"the feed alone: {report['feed_bound_s']:.3f} s)")
    print(f"tip speed: mean {np.sum(feed * dt) / max(report['duration'], 1e-300) * 6e4:.0f} mm/min, "
          f"peak {np.max(feed) * 6e4:.0f} mm/min")
    if "time_at_feed_s" in report:
        print(f"at the programmed feed (99 % or more): {report['time_at_feed_s']:.3f} s, "
              f"{100 * report['time_at_feed_s'] / max(report['duration'], 1e-300):.1f} % of the cycle")
    print(f"contour error: {report['max_contour_error'] * 1e6:.2f} um, axis error: "
          f"{report['max_axis_error'] * 1e3:.3f} mrad")
    if report.get("max_deflection") is not None:
        print(f"tip deflection under --wrench: up to {report['max_deflection'] * 1e6:.3g} um, "
              f"{report['max_deflection_rotation'] * 1e3:.3g} mrad")
    print("limited by:")
    share = Counter()
    for name, d in zip(smp["limit"], dt):
        share[name] += d
    for name, d in share.most_common(8):
        print(f"  {name:<22} {d:9.3f} s  {100 * d / max(report['duration'], 1e-300):5.1f} %")
    print("peak jerk (from the samples): " + ", ".join(f"{x:.3g}" for x in report["peak_jerk"]))
    for w in report.get("warnings", []):
        print("warning:", w)
    print(f"solve time: {report['solve_time_s']:.2f} s, {len(t)} samples at {report['rate']:g} Hz")


def machine_figure(report: dict, settings: Settings, out: Path) -> None:
    """The tip path in 3-D coloured by feed, each drive's peak use of its limits, the contour error along t."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    smp = report["samples"]
    p, feed, t = (np.asarray(smp[k], dtype=float) for k in ("tool_position", "feed", "t"))
    fig = plt.figure(figsize=(12, 8))
    ax = fig.add_subplot(2, 2, 1, projection="3d")
    sc = ax.scatter(p[:, 0] * 1e3, p[:, 1] * 1e3, p[:, 2] * 1e3, c=feed * 6e4, s=1, cmap="viridis")
    fig.colorbar(sc, ax=ax, label="tip speed (mm/min)")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    lim = settings.actuator_limits
    names = ("r1", "r2", "r3", "alpha", "lambda")
    for k, (key, title) in enumerate((("velocity", "velocity"), ("acceleration", "acceleration"))):
        a = fig.add_subplot(2, 2, 2 + k)
        x = np.abs(np.asarray(smp[key], dtype=float)) / lim.array(key)
        for j in range(5):
            a.plot(t, x[:, j], lw=0.6, label=names[j])
        a.set_ylabel(f"|{title}| / limit")
        a.set_xlabel("t (s)")
        a.legend(fontsize=7)
    a = fig.add_subplot(2, 2, 4)
    a.plot(t, np.asarray(smp["contour_error"], dtype=float) * 1e6, lw=0.6)
    a.set_ylabel("contour error (um)")
    a.set_xlabel("t (s)")
    a.set_title(f"max {report['max_contour_error'] * 1e6:.2f} um; peak jerk / limit "
                + ", ".join(f"{x:.2f}" for x in np.asarray(report["peak_jerk"]) / lim.array("jerk")), fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
