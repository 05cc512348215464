"""Streamed set-point latency while the inverse node solves a 10 000-point target/trajectory.

The inverse node runs as its own process. The driver streams poses at --rate for --duration seconds and, half-way,
publishes one --points-point plan. It reports the latency of the streamed commands in the quiet first half and
while the plan was being solved (from the plan's send to its output's arrival), and how long the plan took.
"Extra latency" = max latency during the plan - p99 latency of the quiet half.
Run: .venv/bin/python benchmarks/bench_plan.py [--rate 200] [--duration 6] [--points 10000]
"""
from __future__ import annotations

import argparse
import subprocess
import sys
import time

import numpy as np

from bench_nodes import GEOM, ROOT, make_inputs, stop, wait_until  # noqa: E402  (sets up the DDS isolation and paths)
import rclpy  # noqa: E402
from geometry_msgs.msg import Transform  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint  # noqa: E402

from benchmarks._common import print_table, write_json  # noqa: E402
from upu5dof_ros.core.pose import q_to_position_quaternion  # noqa: E402
from upu5dof_ros.nodes.common import qos  # noqa: E402
from upu5dof_ros.nodes.common.cdr import MultiDofPlanReader  # noqa: E402
from upu5dof_ros.nodes.common.messages import duration as ros_duration, fill_transform  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from upu5dof_ros.core.trajectories import demo_trajectory  # noqa: E402


def make_plan(n: int) -> MultiDOFJointTrajectory:
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = "base_link"
    t = np.arange(1, n + 1) * 1e-3
    pos, quat = q_to_position_quaternion(GEOM, demo_trajectory(t)[0])
    msg.points = [MultiDOFJointTrajectoryPoint(time_from_start=ros_duration(t[k]),
                                               transforms=[fill_transform(Transform(), pos[k], quat[k])])
                  for k in range(n)]
    return msg


def run(rate: float, duration: float, points: int) -> dict:
    proc = subprocess.Popen([sys.executable, "-m", "upu5dof_ros.nodes.inverse.node"], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    node = rclpy.create_node("bench_plan_driver")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    recv, plan_done = {}, []

    def on_command(data: bytes) -> None:       # raw: the driver must not spend 0.1 s converting the plan's output
        now = time.time_ns()
        reader = MultiDofPlanReader(data)         # a JointTrajectory starts like it: stamp, frame, names, count
        if reader.count == 1:
            sec, nsec = reader.stamp
            recv[sec * 1_000_000_000 + nsec] = now
        else:
            plan_done.append(now)

    pose_pub = node.create_publisher(type(make_inputs(1, rate)[0][0]), "target/pose", qos.OUT)
    plan_pub = node.create_publisher(MultiDOFJointTrajectory, "target/trajectory", qos.PLAN_IN)
    # A deep reader history: with depth 10, ten 1 kHz set-points can displace the plan while its fragments arrive.
    node.create_subscription(JointTrajectory, "actuator/command", on_command, QoSProfile(
        depth=1000, reliability=ReliabilityPolicy.RELIABLE), raw=True)
    try:
        deadline = time.monotonic() + 20
        while (pose_pub.get_subscription_count() == 0 or plan_pub.get_subscription_count() == 0
               or node.count_publishers("actuator/command") == 0) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        n = int(rate * duration)
        poses, _ = make_inputs(n, rate)
        plan = serialize_message(make_plan(points))    # published as bytes: no 0.1 s conversion in the loop
        time.sleep(1.0)
        sent, plan_sent = [], None
        t_start = time.monotonic()
        for k in range(n):
            wait_until(ex, t_start + k / rate)
            if k == n // 2:
                plan_sent = time.time_ns()
                plan_pub.publish(plan)
            t_ns = time.time_ns()
            poses[k].header.stamp.sec, poses[k].header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
            sent.append(t_ns)
            pose_pub.publish(poses[k])
        tail = time.monotonic() + 5.0
        while time.monotonic() < tail and not plan_done:
            ex.spin_once(timeout_sec=0.01)
        ex.spin_once(timeout_sec=0.2)
    finally:
        node.destroy_node()
        stop(proc)
    if not plan_done:
        raise SystemExit("the plan's output never arrived")
    end = plan_done[0]
    quiet = np.array([(recv[s] - s) / 1e6 for s in sent if s < plan_sent - 100_000_000 and s in recv])
    during = np.array([(recv[s] - s) / 1e6 for s in sent if plan_sent <= s <= end and s in recv])
    lost = sum(1 for s in sent if plan_sent <= s <= end and s not in recv)
    return {"rate_hz": rate, "plan_points": points, "plan_solve_ms": (end - plan_sent) / 1e6,
            "quiet_p50_ms": float(np.median(quiet)), "quiet_p99_ms": float(np.percentile(quiet, 99)),
            "during_poses": len(during) + lost, "during_lost": lost,
            "during_p50_ms": float(np.median(during)) if len(during) else float("nan"),
            "during_max_ms": float(during.max()) if len(during) else float("nan"),
            "extra_latency_ms": float(during.max() - np.percentile(quiet, 99)) if len(during) else float("nan")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=200.0)
    ap.add_argument("--duration", type=float, default=6.0)
    ap.add_argument("--points", type=int, default=10_000)
    args = ap.parse_args()
    rclpy.init()
    try:
        r = run(args.rate, args.duration, args.points)
    finally:
        rclpy.shutdown()
    print_table("streamed set-points while a plan is solved", list(r), [list(r.values())])
    write_json("bench_plan", {"runs": [r]})


if __name__ == "__main__":
    main()
