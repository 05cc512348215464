"""`upu5dof plan PATH.yaml`: the time-optimal motion along a path of waypoints in q (docs/planning.md).

PATH.yaml holds `waypoints` (a list of [alpha, beta, lambda, Yo, Zo]) and optionally `wrench` (Fx Fy Fz Tx Ty Tz,
a constant load at o). The limits, the mass model and plan.rate come from --config.
"""
from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

import numpy as np

from .config import Settings, read_yaml_file
from .core.errors import Upu5dofError


class PathFileError(Upu5dofError):
    """PATH.yaml is not YAML, or not a mapping with `waypoints` (and an optional `wrench`)."""


def add_plan_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("plan", help="time-optimal motion along waypoints in q, within the actuator limits")
    p.add_argument("path", metavar="PATH.yaml", help="waypoints: [[alpha, beta, lambda, Yo, Zo], ...]; "
                   "optional wrench: [Fx, Fy, Fz, Tx, Ty, Tz] (N, N m at o)")
    p.add_argument("--rate", type=float, help="samples per second (Hz; default plan.rate, 1000): resampling only")
    p.add_argument("--plot", metavar="FILE.png", help="draw velocity, acceleration and effort against the limits")
    return p


def read_path_file(path: str | Path) -> tuple[Any, Any]:
    """(waypoints, wrench or None) of a PATH.yaml (PathFileError when it is not one)."""
    data = read_yaml_file(path, PathFileError, keys=("waypoints", "wrench"), required=("waypoints",))
    return data["waypoints"], data.get("wrench")


def plan_command(args: argparse.Namespace, settings: Settings) -> dict:
    """The JSON-able result of `upu5dof plan`."""
    from .core.clearance import check_for
    from .core.planning.plan import plan_path
    rate = settings.plan_rate if args.rate is None else float(args.rate)
    if not (np.isfinite(rate) and rate > 0.0):
        raise PathFileError(f"--rate must be a positive number of samples per second, got {args.rate}")
    waypoints, wrench = read_path_file(args.path)
    plan = plan_path(settings.geometry, settings.limits, settings.actuator_limits, settings.mass, waypoints, wrench,
                     clearance=check_for(settings))
    samples = plan.sample(rate)
    report = {"duration": plan.duration, "rate": rate, "grid_points": plan.grid_points,
              "solve_time_s": plan.solve_time_s,
              "samples": {"t": samples.t, "q": samples.q, "actuators": samples.actuators,
                          "velocity": samples.velocity, "acceleration": samples.acceleration,
                          "effort": samples.effort}}
    if args.plot:
        from .analysis.plan_plots import plan_figure
        plan_figure(samples, settings.actuator_limits, Path(args.plot))
    return report


def print_plan_table(report: dict, settings: Settings, plot: str | None = None) -> None:
    """Each actuator's peak velocity, acceleration and effort against its limit, then the duration."""
    from .core.planning.plan import ACTUATOR_NAMES
    smp, lim = report["samples"], settings.actuator_limits
    print(f"{'actuator':>9} {'peak |vel| / limit':>19} {'peak |acc| / limit':>19} {'peak |effort| / limit':>22}")
    for j, name in enumerate(ACTUATOR_NAMES):
        ratios = [float(np.max(np.abs(np.asarray(smp[key])[:, j]))) / lim.array(key)[j]
                  for key in ("velocity", "acceleration", "effort")]
        print(f"{name:>9} {ratios[0]:>19.4f} {ratios[1]:>19.4f} {ratios[2]:>22.4f}")
    print(f"grid points: {report['grid_points']}, solve time: {report['solve_time_s'] * 1e3:.1f} ms, "
          f"{len(smp['t'])} samples at {report['rate']:g} Hz")
    if plot:
        print("wrote", plot)
    print(f"duration: {report['duration']:.6f} s")
