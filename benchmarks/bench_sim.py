"""The simulator's speed and its real-time behaviour, on one core.

1. Core: Simulator.step at 1 kHz (RK4, position servo with feed-forward along the demo trajectory), steps per
   second of wall time = the real-time factor it could reach.
2. Node, real_time_factor 0 (as fast as possible), alone in this process pinned to one core: simulated seconds per
   wall second.
3. Node, real time (factor 1) for --duration s: late steps (the `late_steps` it publishes on /diagnostics).

Run: .venv/bin/python benchmarks/bench_sim.py [--duration 60]
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("ROS_DOMAIN_ID", str(5 + os.getpid() % 90))
from benchmarks._common import print_table, write_json  # noqa: E402
from upu5dof_ros.config import load_settings, read_parameter_file  # noqa: E402
from upu5dof_ros.core.dynamics import inverse_dynamics  # noqa: E402
from upu5dof_ros.core.rates import accel_from_rates, twist_from_rates  # noqa: E402
from upu5dof_ros.core.simulation import CommandRows  # noqa: E402
from upu5dof_ros.core.solve import solve_inverse_batch  # noqa: E402
from upu5dof_ros.core.trajectories import demo_trajectory  # noqa: E402
from upu5dof_ros.sim.machine import Simulator  # noqa: E402

EXAMPLE = ROOT / "msg_config" / "upu5dof_dynamics_example.yaml"


def core_rate(seconds: float = 10.0) -> float:
    """Steps per wall second of Simulator.step, 100 steps per call, commands precomputed."""
    s = load_settings(EXAMPLE)
    g, sim = s.geometry, Simulator(s.geometry, s.mass, s.limits, s.sim, s.home)
    n = 100
    calls = []
    for k in range(int(seconds * 1000) // n):
        t = k * n * sim.h + 0.5 * sim.h * np.arange(2 * n + 1)
        q, qd, qdd = demo_trajectory(t)
        V, A = twist_from_rates(g, q, qd), accel_from_rates(g, q, qd, qdd)
        C = CommandRows.zeros(n)
        b = solve_inverse_batch(g, q, V, A)
        C.positions[:], C.velocities[:] = b.actuators, b.velocity
        C.efforts[:] = inverse_dynamics(g, s.mass, q, V, A, policy="project", tolerance=1e-7).total[:, :5]
        calls.append(C)
    sim.step(n, calls[0], np.zeros(6))                # compile / load
    sim.reset()
    t0 = time.perf_counter()
    for C in calls:
        assert sim.step(n, C, np.zeros(6)).ok
    return len(calls) * n / (time.perf_counter() - t0)


def node_run(rtf: float, seconds: float) -> dict:
    """The node alone for `seconds` of wall time: simulated time reached, late steps, joint_states received."""
    import rclpy
    from rclpy.parameter import Parameter
    from sensor_msgs.msg import JointState

    from upu5dof_ros.nodes.common.runner import make_executor
    from upu5dof_ros.nodes.sim.node import SimNode
    rclpy.init()
    params = [Parameter(k, value=v) for k, v in read_parameter_file(EXAMPLE).items()]
    node = SimNode(parameter_overrides=params + [Parameter("sim.real_time_factor", value=rtf)])
    listener = rclpy.create_node("bench_listener")
    got = []
    listener.create_subscription(JointState, "joint_states", got.append, 100)
    ex = make_executor()
    ex.add_node(node)
    ex.add_node(listener)
    node._build(node.settings)                        # restart the clock now that everything is built
    t0, cpu0 = time.monotonic(), time.process_time()
    while time.monotonic() - t0 < seconds:
        ex.spin_once(timeout_sec=0.01)
    wall, cpu = time.monotonic() - t0, time.process_time() - cpu0
    out = {"sim_s": node.machine.t, "wall_s": wall, "cpu_s": cpu, "late_steps": node.late_steps,
           "steps": round(node.machine.t / node.machine.h), "joint_states": len(got)}
    ex.shutdown()
    listener.destroy_node()
    node.destroy_node()
    rclpy.shutdown()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--duration", type=float, default=60.0, help="real-time run (s)")
    ap.add_argument("--part", choices=("all", "fast", "realtime"), default="all")
    args = ap.parse_args()
    os.sched_setaffinity(0, {0})                      # one core
    out = {}
    if args.part in ("all", "fast"):
        rate = core_rate()
        fast = node_run(0.0, 10.0)
        out.update(core_steps_per_s=rate, fast=fast)
        print_table("Simulator speed at sim.rate = 1 kHz, one core", ["path", "simulated s per wall s"],
                    [["core Simulator.step (100 steps per call)", rate / 1000.0],
                     ["node, real_time_factor 0 (10 s)", fast["sim_s"] / fast["wall_s"]]])
    if args.part in ("all", "realtime"):
        rt = node_run(1.0, args.duration)
        out["realtime"] = rt
        print_table(f"Node in real time for {args.duration:g} s, one core", ["steps", "late steps",
                    "simulated s", "joint_states received", "CPU s"],
                    [[rt["steps"], rt["late_steps"], rt["sim_s"], rt["joint_states"], rt["cpu_s"]]])
    write_json("sim", out)


if __name__ == "__main__":
    main()
