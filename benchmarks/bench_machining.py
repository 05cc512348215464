"""Machining (issue 28): both shipped programs blended, with exact stop and without the jerk limit, against the feed
bound (length / F), with the share of the cycle at the programmed feed. `python -m benchmarks.bench_machining
[--program cone_frustum|freeform_finish]` (not timed on a shared machine: solve times are indicative; the
10 000-point planning figure is benchmarks/bench_machining_scale.py)."""
from __future__ import annotations

import argparse
import resource
from pathlib import Path

from upu5dof_ros.config import load_settings
from upu5dof_ros.core.clearance import check_for
from upu5dof_ros.core.machining.plan import plan_program
from upu5dof_ros.core.machining.program import read_program

PROGRAMS = Path(__file__).resolve().parents[1] / "docs" / "programs"
MODES = (("blended", {}), ("exact stop", {"exact_stop": True}), ("no jerk limit", {"jerk_limit": False}))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--program", action="append", choices=("cone_frustum", "freeform_finish"),
                    help="the program(s) to run (default: both)")
    names = ap.parse_args().program or ["cone_frustum", "freeform_finish"]
    st = load_settings()
    for name in names:
        program = read_program(PROGRAMS / f"{name}.apt")
        bound = program.length / min(program.feed)
        print(f"{name}: {len(program)} points, {program.length * 1e3:.1f} mm, length / F {bound:.3f} s")
        for mode, kw in MODES:
            plan = plan_program(st.geometry, st.limits, st.actuator_limits, st.mass, st.bodies.tool,
                                st.bodies.workpiece, program, 1000.0, clearance=check_for(st), **kw)
            jerk = max(plan.peak_jerk / st.actuator_limits.array("jerk"))
            share = 100 * plan.time_at_feed / plan.duration
            print(f"  {mode:<14} cycle {plan.duration:8.3f} s  at the feed {share:5.1f} %"
                  f"  solve {plan.solve_time_s:6.2f} s  contour {plan.samples.contour_error.max() * 1e6:6.2f} um  "
                  f"peak jerk / limit {jerk:7.3f}")
    print(f"peak memory: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
