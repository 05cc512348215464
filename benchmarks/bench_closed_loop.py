"""The closed loop's tracking accuracy (`upu5dof_launch --sim`), on an idle machine and under CPU load.

Runs the launcher for --duration s, once as it is and once beside --hogs busy-loop processes (each a pure Python
`while True` for the length of the run), and reads the demo's once-a-second lines: the largest position and
orientation error of the forward node's pose against the demo trajectory, after the first --settle simulated
seconds. The loop's error comes from set-points that miss a simulation batch (docs/simulator.md), so a busy
machine shows it directly.

Run: .venv/bin/python benchmarks/bench_closed_loop.py [--duration 14] [--hogs 2] [--settle 3]
Check `ps aux --sort=-%cpu` first: the idle row needs an idle machine.
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(5 + os.getpid() % 90))
from benchmarks._common import print_table, write_json  # noqa: E402

LINE = re.compile(r"t=\s*([\d.]+)s \(sim\).*tracking max \|dp\|\s*([\d.]+) mm\s+\|dtheta\|\s*([\d.]+) mrad")


def run(duration: float, hogs: int, settle: float) -> dict:
    """One launcher run beside `hogs` busy loops: the largest errors after `settle` simulated seconds."""
    load = [subprocess.Popen([sys.executable, "-c", f"import time\nend = time.monotonic() + {duration + 20}\n"
                                                    "while time.monotonic() < end: pass"]) for _ in range(hogs)]
    try:
        out = subprocess.run([sys.executable, "-m", "upu5dof_ros.launch", "--sim", "--duration", str(duration)],
                             cwd=ROOT, capture_output=True, text=True, timeout=duration + 60).stdout
    finally:
        for p in load:
            p.kill()
            p.wait(5)
    rows = [tuple(map(float, mt.groups())) for mt in LINE.finditer(out)]
    late = [r for r in rows if r[0] >= settle]
    if not late:
        raise SystemExit(f"no tracking lines after {settle} s in the launcher's output:\n{out}")
    return {"hogs": hogs, "lines": len(late), "max_dp_mm": max(r[1] for r in late),
            "max_dtheta_mrad": max(r[2] for r in late),
            "stopped": "simulation stopped" in out}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=14.0)
    ap.add_argument("--hogs", type=int, default=2)
    ap.add_argument("--settle", type=float, default=3.0)
    args = ap.parse_args()
    results = [run(args.duration, 0, args.settle), run(args.duration, args.hogs, args.settle)]
    print_table("closed loop (--sim): tracking after the first seconds",
                ["busy loops beside", "seconds read", "max |dp| (mm)", "max |dtheta| (mrad)", "stopped"],
                [[r["hogs"], r["lines"], f"{r['max_dp_mm']:.3f}", f"{r['max_dtheta_mrad']:.3f}", r["stopped"]]
                 for r in results])
    write_json("closed_loop", {"duration": args.duration, "settle": args.settle, "runs": results})


if __name__ == "__main__":
    main()
