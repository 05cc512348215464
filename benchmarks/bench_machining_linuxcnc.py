"""Machining against LinuxCNC's published figures: its planner commands 8.1x its acceleration limit at G64 P0.1
(linuxcnc issue 3773) and its corner blends leave the requested tolerance by 2.41x (PR 3663). For both shipped
programs, blended at the default tolerances and 1 kHz: each drive's largest use of its velocity, acceleration,
jerk and effort limit, judged from the samples as the issue judges them (the reported velocity, acceleration and
effort, the acceleration also by finite differences of the reported velocities, the jerk by finite differences of
the reported accelerations), and the tip's and the axis' largest distance from the programmed path over their
tolerances (the reported tip and axis against the programmed polyline and great circles, computed here).

Run: .venv/bin/python -m benchmarks.bench_machining_linuxcnc [--rate 1000]
"""
from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from upu5dof_ros.config import load_settings
from upu5dof_ros.core.clearance import check_for
from upu5dof_ros.core.machining.plan import plan_program
from upu5dof_ros.core.machining.program import read_program
from upu5dof_ros.nodes.demo.machine import distance_to_polyline

PROGRAMS = Path(__file__).resolve().parents[1] / "docs" / "programs"
TOLERANCE, ANGLE_TOLERANCE = 1e-5, 1e-3
LINUXCNC = {"limit use": 8.1, "contour / tolerance": 2.41}


def axis_error(axes: np.ndarray, program) -> np.ndarray:
    """The angle (n,) of each sample's axis to the nearest point of the programmed axes' great-circle arcs (sampled
    at 64 points per arc: an upper bound within (arc / 64)^2 / 8 of the exact one)."""
    a, b = program.axes[:-1], program.axes[1:]
    ang = np.arccos(np.clip(np.sum(a * b, axis=1), -1.0, 1.0))
    u = np.linspace(0.0, 1.0, 65)
    arcs = []
    for x, y, th in zip(a, b, ang):
        if th < 1e-12:
            arcs.append(np.repeat(x[None], 2, 0))
            continue
        arcs.append((np.sin((1 - u) * th)[:, None] * x + np.sin(u * th)[:, None] * y) / np.sin(th))
    pts = np.unique(np.round(np.concatenate(arcs), 12), axis=0)
    out = np.empty(len(axes))
    for i in range(0, len(axes), 2000):
        out[i:i + 2000] = np.arccos(np.clip(axes[i:i + 2000] @ pts.T, -1.0, 1.0)).min(axis=1)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1000.0)
    rate = ap.parse_args().rate
    st = load_settings()
    lim = {k: st.actuator_limits.array(k) for k in ("velocity", "acceleration", "jerk", "effort")}
    print(f"LinuxCNC's published figures: limit use {LINUXCNC['limit use']}x (acceleration, G64 P0.1), contour "
          f"{LINUXCNC['contour / tolerance']}x the tolerance (corner blends)")
    for name in ("cone_frustum", "freeform_finish"):
        program = read_program(PROGRAMS / f"{name}.apt")
        plan = plan_program(st.geometry, st.limits, st.actuator_limits, st.mass, st.bodies.tool,
                            st.bodies.workpiece, program, rate, tolerance=TOLERANCE, angle_tolerance=ANGLE_TOLERANCE,
                            clearance=check_for(st))
        s = plan.samples
        dt = np.diff(s.t)[:, None]
        use = {"velocity": np.abs(s.velocity) / lim["velocity"],
               "acceleration": np.abs(s.acceleration) / lim["acceleration"],
               "acceleration (FD)": np.abs(np.diff(s.velocity, axis=0) / dt) / lim["acceleration"],
               "jerk (FD)": np.abs(np.diff(s.acceleration, axis=0) / dt) / lim["jerk"],
               "effort": np.abs(s.effort[:, :5]) / lim["effort"]}
        contour = distance_to_polyline(s.tool_position, program.points).max() / TOLERANCE
        axis = axis_error(s.tool_axis, program).max() / ANGLE_TOLERANCE
        print(f"{name}: {len(program)} points, cycle {plan.duration:.3f} s, {len(s.t)} samples")
        for k, v in use.items():
            drive = np.unravel_index(v.argmax(), v.shape)[1]
            print(f"  largest {k:<18} use of its limit {v.max():.4f}  (drive {drive})")
        worst = max(v.max() for v in use.values())
        print(f"  limit overshoot {max(0.0, worst - 1.0):.4f} (LinuxCNC {LINUXCNC['limit use'] - 1:.1f});"
              f" contour {contour:.3f}x the tolerance (LinuxCNC {LINUXCNC['contour / tolerance']}x); axis "
              f"{axis:.3f}x the angle tolerance")


if __name__ == "__main__":
    main()
