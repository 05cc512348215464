"""Machining (issue 28), one small run: the shipped cone frustum blended, exact stop and without the jerk limit,
and the feed bound. `python -m benchmarks.bench_machining` (not timed on a shared machine: solve times are
indicative)."""
from __future__ import annotations

import resource
from pathlib import Path

from upu5dof_ros.config import load_settings
from upu5dof_ros.core.clearance import check_for
from upu5dof_ros.core.machining.plan import plan_program
from upu5dof_ros.core.machining.program import read_program

PROGRAMS = Path(__file__).resolve().parents[1] / "docs" / "programs"


def main() -> None:
    st = load_settings()
    program = read_program(PROGRAMS / "cone_frustum.apt")
    bound = program.length / min(program.feed)
    print(f"cone frustum: {len(program)} points, {program.length * 1e3:.1f} mm, length / F {bound:.3f} s")
    for name, kw in (("blended", {}), ("exact stop", {"exact_stop": True}), ("no jerk limit", {"jerk_limit": False})):
        plan = plan_program(st.geometry, st.limits, st.actuator_limits, st.mass, st.bodies.tool, st.bodies.workpiece,
                            program, 1000.0, clearance=check_for(st), **kw)
        jerk = max(plan.peak_jerk / st.actuator_limits.array("jerk"))
        print(f"  {name:<14} cycle {plan.duration:8.3f} s  solve {plan.solve_time_s:6.2f} s  contour "
              f"{plan.samples.contour_error.max() * 1e6:6.2f} um  peak jerk / limit {jerk:7.3f}")
    print(f"peak memory: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MB")


if __name__ == "__main__":
    main()
