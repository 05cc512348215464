"""Machining at scale (issue 28: "a 10 000-point program planned in at most 10 s, and at least 20x faster than its
own cycle time; state the peak memory"). The shipped free-form finishing pass's generator
(docs/programs/generate.py: z = 6 sin(2 pi x / 160) cos(2 pi y / 200) mm, the axis the surface normal, 1 mm steps,
2000 mm/min) with its rows 100 / 82 mm apart: 83 rows of 121 points, 10 043 points and the rapid above the first.
Planned by plan_program, the core function `upu5dof machine` calls, after a warm-up plan of the shipped cone
frustum (the compiled kernels' first call loads their cache: a cost of the process, not of the plan).

`python -m benchmarks.bench_machining_scale [--rows N] [--step MM] [--rate HZ] [--traced]`; prints the points, the
planning time, the cycle time, their ratio, the share of the cycle at the programmed feed and the peak memory: the
process' maximum resident set before and after the plan (getrusage), and with --traced a second plan's peak of
the traced heap (tracemalloc, numpy's arrays included; not timed: tracing slows the plan).
"""
from __future__ import annotations

import argparse
import importlib.util
import resource
import time
import tracemalloc
from pathlib import Path

import numpy as np

from upu5dof_ros.config import load_settings
from upu5dof_ros.core.clearance import check_for
from upu5dof_ros.core.machining.plan import plan_program
from upu5dof_ros.core.machining.program import read_apt, read_program

PROGRAMS = Path(__file__).resolve().parents[1] / "docs" / "programs"


def _generator():
    spec = importlib.util.spec_from_file_location("upu5dof_programs_generate", PROGRAMS / "generate.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _plan(st, program, rate):
    return plan_program(st.geometry, st.limits, st.actuator_limits, st.mass, st.bodies.tool, st.bodies.workpiece,
                        program, rate, clearance=check_for(st))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rows", type=int, default=83, help="rows of the zig-zag (default 83: 10 043 points)")
    ap.add_argument("--step", type=float, default=1.0, help="mm between the points of a row (default 1)")
    ap.add_argument("--rate", type=float, default=1000.0, help="output samples per second (default 1000)")
    ap.add_argument("--traced", action="store_true", help="also plan once under tracemalloc (the heap's peak)")
    args = ap.parse_args()
    st = load_settings()
    _plan(st, read_program(PROGRAMS / "cone_frustum.apt"), args.rate)            # warm-up
    text = _generator().freeform(step=args.step, row=100.0 / (args.rows - 1))
    program = read_apt(text, "freeform_10k.apt")
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    start = time.perf_counter()
    plan = _plan(st, program, args.rate)
    elapsed = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    smp = plan.samples
    feed = float(np.max(program.feed[np.isfinite(program.feed)]))
    dt = np.diff(smp.t, append=smp.t[-1])
    at_feed = float(np.sum(dt[smp.feed >= 0.99 * feed]) / plan.duration)
    print(f"points {len(program)}, {program.length * 1e3:.0f} mm, length / F {program.length / feed:.1f} s")
    print(f"planning {elapsed:.2f} s (plan.solve_time_s {plan.solve_time_s:.2f} s), cycle {plan.duration:.1f} s, "
          f"cycle / planning {plan.duration / elapsed:.1f}x, {len(smp.t)} samples at {args.rate:g} Hz")
    print(f"at the programmed feed (>= 0.99 F): {100 * at_feed:.1f} % of the cycle; contour error "
          f"{smp.contour_error.max() * 1e6:.2f} um")
    print(f"peak memory: maximum resident set {after:.0f} MiB after the plan ({before:.0f} MiB before it)")
    if args.traced:
        tracemalloc.start()
        _plan(st, program, args.rate)
        print(f"traced heap peak during a plan: {tracemalloc.get_traced_memory()[1] / 2**20:.0f} MiB")
        tracemalloc.stop()


if __name__ == "__main__":
    main()
