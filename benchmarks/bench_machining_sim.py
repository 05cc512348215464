"""The shipped CAM programs executed in the simulator (`upu5dof_launch --machine`, docs/machining.md "In the
simulator"): per program the time the machine took to settle at the start, the planned and the executed cycle time,
the executed contour error (the simulator's joint states through the tool FK against the programmed polyline: max
and RMS) against the tolerance and the plan's own, and each drive's peak effort against its limit (executed and
planned).

Simulated time is what is measured (the simulator steps on its own clock, the trajectory is sent whole ahead of its
start), so a busy machine or --real-time-factor above 1 changes the wall time, not the figures. The free-form pass
runs 216 s of simulated time.

Run: .venv/bin/python benchmarks/bench_machining_sim.py [--programs cone_frustum freeform_finish]
     [--real-time-factor 1]
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(5 + os.getpid() % 90))
from benchmarks._common import print_table, write_json  # noqa: E402

PLANNED = re.compile(r"demo: the simulated machine runs .*: (\d+) points, ([\d.]+) mm, planned ([\d.]+) s")
SETTLED = re.compile(r"demo: program sent: .*; ([\d.]+) s after the machine was put at the start\)")
CYCLE = re.compile(r"machining: cycle time ([\d.]+) s \(-(\d+) ms\) \(planned ([\d.]+) s;")
CONTOUR = re.compile(r"machining: executed contour error max (\S+) um, RMS (\S+) um \(tolerance (\S+) um, planned "
                     r"max (\S+) um\) over (\d+) joint states")
EFFORT = re.compile(r"machining: peak effort \[([\d ]+)\] N, N m = \[([\d% ]+)\] of the limits "
                    r"\(planned \[([\d% ]+)\]\); (.*)")


def run(program: str, rtf: float) -> dict:
    """One launcher run of `program`: the demo's figures (SystemExit with the output when it did not report)."""
    wall = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "upu5dof_ros.launch", "--machine", program, "--duration", "1200",
                        "--ros-args", "-p", f"sim.real_time_factor:={rtf}"], cwd=ROOT, capture_output=True,
                       text=True, timeout=1500)
    out = r.stdout
    found = [rx.search(out) for rx in (PLANNED, CYCLE, CONTOUR, EFFORT)]
    if r.returncode != 0 or not all(found):
        raise SystemExit(f"{program}: exit {r.returncode}, no report:\n{out[-4000:]}\n{r.stderr[-4000:]}")
    planned, cycle, contour, effort = found
    settled = SETTLED.search(out)
    return {"program": program, "points": int(planned.group(1)), "length_mm": float(planned.group(2)),
            "planned_s": float(planned.group(3)), "cycle_s": float(cycle.group(1)),
            "cycle_resolution_ms": int(cycle.group(2)),
            "max_contour_um": float(contour.group(1)), "rms_contour_um": float(contour.group(2)),
            "tolerance_um": float(contour.group(3)), "planned_max_contour_um": float(contour.group(4)),
            "joint_states": int(contour.group(5)), "peak_effort": [float(x) for x in effort.group(1).split()],
            "peak_use": effort.group(2), "planned_use": effort.group(3), "notes": effort.group(4),
            "settle_s": float(settled.group(1)) if settled else None, "wall_s": time.monotonic() - wall}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--programs", nargs="+", default=["cone_frustum", "freeform_finish"])
    ap.add_argument("--real-time-factor", type=float, default=1.0,
                    help="sim.real_time_factor (simulated seconds per wall second; the figures do not depend on it)")
    args = ap.parse_args()
    results = [run(p, args.real_time_factor) for p in args.programs]
    print_table("CAM programs in the simulator (upu5dof_launch --machine)",
                ["program", "points", "settle (s)", "planned (s)", "cycle (s)", "contour max (um)", "RMS (um)",
                 "tolerance (um)", "planned max (um)", "peak effort / limit", "planned", "notes"],
                [[r["program"], r["points"], r["settle_s"], f"{r['planned_s']:.3f}",
                  f"{r['cycle_s']:.3f} (-{r['cycle_resolution_ms']} ms)",
                  f"{r['max_contour_um']:.2f}", f"{r['rms_contour_um']:.2f}", f"{r['tolerance_um']:g}",
                  f"{r['planned_max_contour_um']:.2f}", r["peak_use"], r["planned_use"], r["notes"]]
                 for r in results])
    write_json("machining_sim", {"real_time_factor": args.real_time_factor, "runs": results})


if __name__ == "__main__":
    main()
