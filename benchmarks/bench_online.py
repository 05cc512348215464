"""CPU per control tick of the online limiter (core.online: Ruckig behind OnlineLimiter), against the bare Ruckig
calls it wraps, so that the wrapper's overhead is visible. Goal: <= 20 us per tick.

1. step_towards with a target that moves every tick (a 1 kHz streamed sinusoid, beyond the drives' velocity and
   acceleration on some axes): Ruckig replans from the current state every tick. The worst case.
2. step_towards with a held target: Ruckig follows the trajectory planned on the first tick.
3. step_to_rest after a streamed motion: the stop is planned on its first tick and followed afterwards (the
   first ticks, which replan, are also timed on their own).
Bare Ruckig: the same inputs through Ruckig.update + OutputParameter.pass_to_input on preallocated parameters,
targets as precomputed lists (its cheapest feed); the wrapper adds the checks of the target, the array in and
out, and the OnlineState. Times: time.process_time (CPU of this process) and time.perf_counter (wall), each the
median over --repeat runs of --ticks ticks.

Run: .venv/bin/python benchmarks/bench_online.py [--ticks 20000] [--repeat 5]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import ruckig

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from benchmarks._common import print_table, write_json  # noqa: E402
from upu5dof_ros.config import default_params_file, load_settings  # noqa: E402
from upu5dof_ros.core.online import OnlineLimiter  # noqa: E402

PERIOD = 0.001
GOAL_US = 20.0
#: The streamed target: centre + amplitude sin(2 pi f t + phase) per actuator (m, rad).
CENTER = np.array([0.1, 0.0, -0.1, 0.0, 0.05])
AMPLITUDE = np.array([0.2, 0.05, 0.02, 0.3, 0.2])
FREQUENCY = np.array([0.5, 2.5, 0.2, 1.0, 2.5])
PHASE = np.arange(5.0)
#: Streamed ticks before each stop (step_to_rest scenario).
STREAM_BEFORE_STOP = 200


def sinusoid(ticks: int) -> np.ndarray:
    t = np.arange(1, ticks + 1)[:, None] * PERIOD
    return CENTER + AMPLITUDE * np.sin(2 * np.pi * FREQUENCY * t + PHASE)


def timed(fn) -> tuple:
    """(CPU s, wall s) of fn()."""
    c0, w0 = time.process_time(), time.perf_counter()
    fn()
    return time.process_time() - c0, time.perf_counter() - w0


def median_us(runs: list, ticks_per_run: list) -> tuple:
    """Median over runs of (CPU us per tick, wall us per tick)."""
    cpu = statistics.median(c / n * 1e6 for (c, _), n in zip(runs, ticks_per_run))
    wall = statistics.median(w / n * 1e6 for (_, w), n in zip(runs, ticks_per_run))
    return cpu, wall


class Bare:
    """The preallocated Ruckig objects, used as OnlineLimiter uses them."""

    def __init__(self, limits) -> None:
        self.otg = ruckig.Ruckig(5, PERIOD)
        self.inp, self.out = ruckig.InputParameter(5), ruckig.OutputParameter(5)
        self.inp.max_velocity = limits.velocity
        self.inp.max_acceleration = limits.acceleration
        self.inp.max_jerk = limits.jerk
        self.reset(CENTER)

    def reset(self, p) -> None:
        self.inp.current_position = list(p)
        self.inp.current_velocity = [0.0] * 5
        self.inp.current_acceleration = [0.0] * 5
        self.inp.control_interface = ruckig.ControlInterface.Position
        self.otg.reset()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=20000, help="ticks per run")
    ap.add_argument("--repeat", type=int, default=5, help="runs; the median is reported")
    args = ap.parse_args()
    n, repeat = args.ticks, args.repeat
    limits = load_settings(default_params_file()).actuator_limits
    targets = sinusoid(n)
    target_lists = targets.tolist()
    held = CENTER + AMPLITUDE
    held_list = held.tolist()
    lim = OnlineLimiter.from_limits(limits, PERIOD)
    bare = Bare(limits)
    rows, results = [], {}

    # 1. Streamed target, replanned every tick.
    def ours_stream():
        step = lim.step_towards
        for k in range(n):
            step(targets[k])

    def bare_stream():
        otg, inp, out = bare.otg, bare.inp, bare.out
        for k in range(n):
            inp.target_position = target_lists[k]
            otg.update(inp, out)
            out.pass_to_input(inp)
    runs_o, runs_b = [], []
    for _ in range(repeat + 1):                  # the first run warms up, not counted
        lim.reset(CENTER)
        bare.reset(CENTER)
        runs_o.append(timed(ours_stream))
        runs_b.append(timed(bare_stream))
    results["stream"] = (median_us(runs_o[1:], [n] * repeat), median_us(runs_b[1:], [n] * repeat))
    # Ruckig's own account of its calculation (OutputParameter.calculation_duration, us) on the same stream.
    bare.reset(CENTER)
    calc = []
    for k in range(n):
        bare.inp.target_position = target_lists[k]
        bare.otg.update(bare.inp, bare.out)
        bare.out.pass_to_input(bare.inp)
        calc.append(bare.out.calculation_duration)
    results["stream_calc_us"] = statistics.median(calc)

    # 2. Held target: planned on the first tick, followed afterwards (reached after ~1.5 s, then at rest).
    def ours_held():
        step = lim.step_towards
        for _ in range(n):
            step(held)

    def bare_held():
        otg, inp, out = bare.otg, bare.inp, bare.out
        for _ in range(n):
            inp.target_position = held_list
            otg.update(inp, out)
            out.pass_to_input(inp)
    runs_o, runs_b = [], []
    for _ in range(repeat + 1):
        lim.reset(CENTER)
        bare.reset(CENTER)
        runs_o.append(timed(ours_held))
        runs_b.append(timed(bare_held))
    results["held"] = (median_us(runs_o[1:], [n] * repeat), median_us(runs_b[1:], [n] * repeat))

    # 3. Stops: STREAM_BEFORE_STOP streamed ticks (untimed), then step_to_rest until at rest (timed), until n
    # braking ticks; the first braking tick of each stop (a new plan) also timed alone.
    def stops(ours: bool) -> tuple:
        cpu = wall = 0.0
        first_cpu, first_wall, braking, count, k = [], [], 0, 0, 0
        otg, inp, out = bare.otg, bare.inp, bare.out
        while braking < n:
            for _ in range(STREAM_BEFORE_STOP):
                if ours:
                    lim.step_towards(targets[k % n])
                else:
                    inp.control_interface = ruckig.ControlInterface.Position
                    inp.target_position = target_lists[k % n]
                    otg.update(inp, out)
                    out.pass_to_input(inp)
                k += 1
            c0, w0 = time.process_time(), time.perf_counter()
            if ours:
                lim.step_to_rest()
            else:
                inp.control_interface = ruckig.ControlInterface.Velocity
                otg.update(inp, out)
                out.pass_to_input(inp)
            c1, w1 = time.process_time(), time.perf_counter()
            first_cpu.append(c1 - c0)
            first_wall.append(w1 - w0)
            ticks = 1
            if ours:
                step = lim.step_to_rest
                while not step().at_target:
                    ticks += 1
            else:
                finished = ruckig.Result.Finished
                while otg.update(inp, out) != finished:
                    out.pass_to_input(inp)
                    ticks += 1
                out.pass_to_input(inp)
                ticks += 1
            cpu += time.process_time() - c0
            wall += time.perf_counter() - w0
            braking += ticks
            count += 1
        return (cpu / braking * 1e6, wall / braking * 1e6, statistics.median(first_cpu) * 1e6,
                statistics.median(first_wall) * 1e6, braking / count)
    runs_o, runs_b = [], []
    for _ in range(repeat + 1):
        lim.reset(CENTER)
        bare.reset(CENTER)
        runs_o.append(stops(True))
        runs_b.append(stops(False))
    med = lambda runs, i: statistics.median(r[i] for r in runs[1:])   # noqa: E731
    results["rest"] = ((med(runs_o, 0), med(runs_o, 1)), (med(runs_b, 0), med(runs_b, 1)))
    results["rest_first"] = ((med(runs_o, 2), med(runs_o, 3)), (med(runs_b, 2), med(runs_b, 3)))
    ticks_per_stop = med(runs_o, 4)

    # 5. The inverse node's extra work per tick with motion.online_filter: ruckig (nodes.inverse.online.OnlineFilter):
    #    storing the solved target and the tick (the limiter's step and the command's copy of the solution), on
    #    the demo trajectory's targets at 1 kHz. Publishing is not counted: the unfiltered node publishes too.
    from upu5dof_ros.config import load_settings as _load
    from upu5dof_ros.core.solve import solve_inverse
    from upu5dof_ros.nodes.inverse.online import OnlineFilter
    from upu5dof_ros.core.trajectories import demo_trajectory
    settings = _load(default_params_file())
    qs = demo_trajectory(np.arange(n) * PERIOD)[0]
    sols = [solve_inverse(settings.geometry, q) for q in qs]

    def node_ticks():
        f = OnlineFilter(settings)
        for k in range(n):
            f.set_target(sols[k], k * PERIOD)
            f.tick(k * PERIOD)
    runs_n = [timed(node_ticks) for _ in range(repeat + 1)]
    results["node"] = (median_us(runs_n[1:], [n] * repeat), results["stream"][1])

    names = {"stream": "step_towards, target streamed (replans every tick)",
             "held": "step_towards, target held (follows its plan)",
             "rest": f"step_to_rest, whole stops ({ticks_per_stop:.0f} ticks each)",
             "rest_first": "step_to_rest, first tick of a stop (replans)",
             "node": "the inverse node's tick (OnlineFilter: target stored, step, command copy), demo stream"}
    for key, name in names.items():
        (oc, ow), (bc, bw) = results[key]
        rows.append([name, oc, ow, bc, bw, oc - bc, "yes" if oc <= GOAL_US else "no"])
    print(f"OnlineLimiter (ruckig {ruckig.__version__}), period {PERIOD * 1e3:g} ms, {n} ticks x {repeat} runs, "
          f"limits of {default_params_file().name}: velocity {limits.velocity}, acceleration "
          f"{limits.acceleration}, jerk {limits.jerk}")
    print_table("CPU per tick (us), median of runs", ["case", "ours CPU", "ours wall", "bare ruckig CPU",
                                                      "bare wall", "overhead CPU", f"<= {GOAL_US:g} us"], rows)
    print(f"\nRuckig's own calculation time on the streamed target (OutputParameter.calculation_duration, "
          f"median): {results['stream_calc_us']:.2f} us")
    write_json("online", {"ticks": n, "repeat": repeat, "ruckig": ruckig.__version__, "goal_us": GOAL_US,
                          **{f"{k}_{who}_{kind}_us": results[k][i][j] for k in names
                             for i, who in enumerate(("ours", "bare")) for j, kind in enumerate(("cpu", "wall"))},
                          "stream_ruckig_calculation_us": results["stream_calc_us"],
                          "ticks_per_stop": ticks_per_stop})


if __name__ == "__main__":
    main()
