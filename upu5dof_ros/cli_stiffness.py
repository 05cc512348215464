"""`upu5dof stiffness --q A B L Y Z [--wrench 6] [--config FILE] [--json]`: the lumped-spring stiffness at a pose
(core.stiffness; docs/stiffness.md): K at o and at the tool tip, the tip's compliance, its weakest direction and its
deflection under a wrench applied at the tool tip.

The JSON has K_o and K_tool (6x6, N/m, N/rad; N m/m, N m/rad), C_tool (their inverse at the tip),
min_translational_stiffness (N/m: the smallest eigenvalue of K_tool's translational block) and weakest_direction (3,
base frame), the tip's figures under a pure force with the platform free to turn (under_force), the tip, deflection
([dp; dtheta], m and rad, or null without --wrench), the load term and the efforts (null without a load) and
warnings. A singular pose, a NaN or a pose outside the domain: one line on
stderr, exit status 2 (cli.main's rule for every Upu5dofError).
"""
from __future__ import annotations

import argparse
from typing import Optional, Sequence

import numpy as np

from .config import Settings
from .core.solve import solve_inverse
from .core.stiffness import N_PER_UM, stiffness

#: Why the command's figures are the nominal machine's on a calibrated one.
CALIBRATION_NOTE = ("calibration.* is set: the stiffness uses the nominal kinematics (the geometric errors change "
                    "it at their own, small, relative size)")
#: A mass model's weights preload the springs: their part of the load term (not their lever arms) is in K.
WEIGHTS_NOTE = ("the mass model's weights preload the springs (their efforts are in the load term; the turning of "
                "their own lever arms is not)")


def add_stiffness_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add `stiffness` to the `upu5dof` sub-commands, with its own --config and --json."""
    p = sub.add_parser("stiffness", help="Cartesian stiffness at a pose: K at o and at the tool tip, the compliance, "
                       "the weakest direction, the tip's deflection under a wrench (docs/stiffness.md)")
    p.add_argument("--q", nargs=5, type=float, required=True, metavar=("ALPHA", "BETA", "LAMBDA", "YO", "ZO"),
                   help="the pose (rad, rad, rad, m, m)")
    p.add_argument("--wrench", nargs=6, type=float, metavar="W",
                   help="Fx Fy Fz Tx Ty Tz applied at the tool tip (N, N m; base frame, the torque about the tip): "
                        "the tip's deflection, and the load term in K")
    p.add_argument("--config", help="ROS 2 parameter file (default: built-in = msg_config/upu5dof.yaml)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    return p


def stiffness_report(settings: Settings, q: Sequence[float], wrench: Optional[Sequence[float]] = None) -> dict:
    """The JSON-able result of `upu5dof stiffness` (Upu5dofError for a singular pose or bad input)."""
    weighed = not settings.mass.is_static
    res = stiffness(settings.geometry, settings.stiffness, settings.bodies.tool, q, wrench,
                    settings.mass if weighed else None)
    sol = solve_inverse(settings.geometry, q)
    warnings = list(settings.limits.verdict(sol.ik.q, sol.ik.legs, sol.condition))
    if settings.calibration is not None:
        warnings.append(CALIBRATION_NOTE)
    if weighed:
        warnings.append(WEIGHTS_NOTE)
    if not (res.min_translational_stiffness > 0.0 and np.all(np.linalg.eigvalsh(
            0.5 * (res.K_tool + res.K_tool.T)) > 0.0)):
        warnings.append("K is not positive definite under this load: the springs do not hold the platform there "
                        "(a load-induced instability)")
    k = settings.stiffness
    return {"q": sol.ik.q.tolist(), "tool_offset": list(settings.bodies.tool.offset),
            "wrench": None if wrench is None else [float(x) for x in wrench],
            "model": {"leg_axial": list(k.leg_axial), "rotary": list(k.rotary), "constraint": k.constraint},
            **res.as_dict(), "warnings": warnings}


def stiffness_command(args: argparse.Namespace, settings: Settings) -> dict:
    """The JSON-able result of `upu5dof stiffness` (settings: the validated --config, loaded by cli.main)."""
    return stiffness_report(settings, args.q, args.wrench)


def _row(values, width: int = 12) -> str:
    return " ".join(f"{x:>{width}.5g}" for x in values)


def _matrix(title: str, M) -> None:
    print(title)
    for row in M:
        print("  " + _row(row))


def print_stiffness_table(r: dict) -> None:
    """The figures in N/um (stiffness) and um, urad (deflection); the matrices in SI."""
    print("pose q (alpha, beta, lambda [rad], Yo, Zo [m]):", _row(r["q"]))
    print("tool tip p [m]:                              ", _row(r["tip"]))
    u = r["weakest_direction"]
    print(f"weakest tip stiffness (K_tool's translational block): {r['min_translational_stiffness'] / N_PER_UM:.4g} "
          f"N/um along ({u[0]:.4f}, {u[1]:.4f}, {u[2]:.4f}) (base frame)")
    h = r["under_force"]
    u = h["weakest_direction"]
    print(f"under a force at the tip (free to turn):             {h['min_translational_stiffness'] / N_PER_UM:.4g} "
          f"N/um along ({u[0]:.4f}, {u[1]:.4f}, {u[2]:.4f})")
    load = " (with the load term)" if r["load_term"] is not None else ""
    _matrix(f"K at o{load} [N/m, N/rad | N m/m, N m/rad]:", r["K_o"])
    _matrix(f"K at the tool tip{load}:", r["K_tool"])
    _matrix("C at the tool tip [m/N, m/(N m) | rad/N, rad/(N m)]:", r["C_tool"])
    if r["deflection"] is not None:
        d = r["deflection"]
        print(f"deflection of the tip under the wrench: dp [um] {_row([x * 1e6 for x in d[:3]], 10)}   "
              f"dtheta [urad] {_row([x * 1e6 for x in d[3:]], 10)}")
    for w in r["warnings"]:
        print("warning:", w)
