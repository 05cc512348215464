"""Streamed set-points while the inverse node plans a target/path (the goal: delayed by at most 50 ms).

The inverse node runs as its own process. This script streams target/pose at --rate Hz for --duration s and, every
--every s, sends a 6-waypoint target/path (docs/plan_example.yaml, its load as target/wrench). Each pose's delay is
the time from its send to its actuator/command (same clock, both ways through DDS). Poses sent between a path and
its plan's arrival count as "while planning", the rest as "idle": the two rows come from the same run. The first
path also starts the planner's worker process (its imports and kernels), reported apart.

Run: .venv/bin/python benchmarks/bench_path_stream.py [--rate 500] [--duration 20] [--every 2]
Check `ps aux --sort=-%cpu` first: the figures need an idle machine.
"""
from __future__ import annotations

import argparse
import os
import struct
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(5 + os.getpid() % 90))
os.environ.setdefault("ROS_LOG_DIR", __import__("tempfile").mkdtemp(prefix="upu5dof-bench-roslog-"))

import subprocess  # noqa: E402

import rclpy  # noqa: E402
from geometry_msgs.msg import PoseStamped, WrenchStamped  # noqa: E402
from nav_msgs.msg import Path as PathMsg  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from benchmarks._common import print_table, write_json  # noqa: E402
from benchmarks.bench_nodes import make_inputs, stop, wait_until  # noqa: E402
from upu5dof_ros.core.geometry import Geometry  # noqa: E402
from upu5dof_ros.core.pose import q_to_position_quaternion  # noqa: E402
from upu5dof_ros.nodes.common import qos  # noqa: E402
from upu5dof_ros.nodes.common.messages import fill_pose, fill_wrench  # noqa: E402

STAMP = struct.Struct("<iI")
PLAN_BYTES = 4096
EXAMPLE = yaml.safe_load((ROOT / "docs" / "plan_example.yaml").read_text())


def path_message(geom: Geometry) -> PathMsg:
    msg = PathMsg()
    msg.header.frame_id = "base_link"
    pos, quat = q_to_position_quaternion(geom, np.array(EXAMPLE["waypoints"], dtype=float))
    for p, o in zip(pos, quat):
        ps = PoseStamped()
        ps.header.frame_id = "base_link"
        fill_pose(ps.pose, p, o)
        msg.poses.append(ps)
    return msg


def run(rate: float, duration: float, every: float) -> dict:
    proc = subprocess.Popen([sys.executable, "-m", "upu5dof_ros.nodes.inverse.node"], cwd=ROOT,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    node = rclpy.create_node("bench_path_stream")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    recv, plans = {}, []

    def on_command(data: bytes) -> None:
        """Raw bytes: a 3000-point plan as a Python message takes the driver ~100 ms to build, which would delay
        the stream's commands behind it and show as the node's delay. A one-point command is a few hundred bytes
        (a plan tens of kB); its stamp is the CDR header's first 8 bytes after the encapsulation."""
        if len(data) > PLAN_BYTES:
            plans.append(time.monotonic())
        else:
            sec, nsec = STAMP.unpack_from(data, 4)
            recv[sec * 1_000_000_000 + nsec] = time.time_ns()

    pub = node.create_publisher(PoseStamped, "target/pose", qos.OUT)
    path_pub = node.create_publisher(PathMsg, "target/path", qos.OUT)
    wrench_pub = node.create_publisher(WrenchStamped, "target/wrench", qos.OUT)
    deep = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)   # a 1 kHz stream and plans on one topic
    node.create_subscription(JointTrajectory, "actuator/command", on_command, deep, raw=True)
    geom = Geometry()
    path = path_message(geom)
    wrench = WrenchStamped()
    wrench.header.frame_id = "base_link"
    load = np.array(EXAMPLE["wrench"], dtype=float)
    fill_wrench(wrench.wrench, load[:3], load[3:])
    sent, windows = [], []                      # windows: (path sent, plan received or None), monotonic
    try:
        deadline = time.monotonic() + 30
        while (pub.get_subscription_count() == 0 or path_pub.get_subscription_count() == 0
               or node.count_publishers("actuator/command") == 0) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        n = int(rate * duration)
        poses, _ = make_inputs(n, rate)
        time.sleep(1.0)
        t_start, period = time.monotonic(), 1.0 / rate
        next_path = t_start + 0.5
        for k in range(n):
            wait_until(ex, t_start + k * period)
            now = time.monotonic()
            if windows and windows[-1][1] is None and len(plans) >= len(windows):
                windows[-1] = (windows[-1][0], plans[len(windows) - 1])
            if now >= next_path and (not windows or windows[-1][1] is not None):
                wrench_pub.publish(wrench)
                path_pub.publish(path)
                windows.append((time.monotonic(), None))
                next_path = now + every
            if k % 50 == 0:
                wrench_pub.publish(wrench)
            t_ns = time.time_ns()
            poses[k].header.stamp.sec, poses[k].header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
            sent.append((t_ns, time.monotonic()))
            pub.publish(poses[k])
        tail = time.monotonic() + 5.0
        while time.monotonic() < tail and len(plans) < len(windows):
            ex.spin_once(timeout_sec=0.01)
        if windows and windows[-1][1] is None and len(plans) >= len(windows):
            windows[-1] = (windows[-1][0], plans[len(windows) - 1])
    finally:
        node.destroy_node()
        stop(proc)
    refusals = [line for line in proc.stderr.read().decode(errors="replace").splitlines() if "rejected" in line]
    if refusals:
        print("the inverse node rejected:", *refusals[:5], sep="\n  ")
    done = [(a, b) for a, b in windows if b is not None]
    first, rest = done[:1], done[1:]

    def inside(t, spans):
        return any(a <= t <= b for a, b in spans)

    after_plan = []                              # the worst delays: time since the last plan arrived (s)
    groups = {"idle": [], "while planning (first path: worker start)": [], "while planning": []}
    lost = 0
    for t_ns, t_mono in sent:
        if t_ns not in recv:
            lost += 1
            continue
        delay = (recv[t_ns] - t_ns) / 1e6
        key = ("while planning (first path: worker start)" if inside(t_mono, first) else
               "while planning" if inside(t_mono, rest) else "idle")
        groups[key].append(delay)
        since = [t_mono - b for _, b in done if b <= t_mono]
        after_plan.append((delay, min(since) if since else None))
    rows = {k: {"poses": len(v), "p50_ms": float(np.percentile(v, 50)), "p99_ms": float(np.percentile(v, 99)),
                "max_ms": float(np.max(v))} for k, v in groups.items() if v}
    return {"rate_hz": rate, "duration_s": duration, "sent": len(sent), "lost": lost, "paths": len(windows),
            "planned": len(done), "first_plan_s": first[0][1] - first[0][0] if first else float("nan"),
            "plan_round_trip_s": [b - a for a, b in rest], "delays": rows,
            "worst": sorted(after_plan, key=lambda x: -x[0])[:10]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rate", type=float, default=500.0)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--every", type=float, default=2.0, help="seconds between paths")
    args = ap.parse_args()
    rclpy.init()
    try:
        r = run(args.rate, args.duration, args.every)
    finally:
        rclpy.shutdown()
    trips = r["plan_round_trip_s"]
    print(f"{r['sent']} poses at {r['rate_hz']:g} Hz, {r['lost']} without a command; {r['planned']} of {r['paths']} "
          f"paths planned: the first in {r['first_plan_s']:.2f} s (worker start), the others "
          f"{1e3 * np.median(trips):.0f} ms median, {1e3 * max(trips):.0f} ms max (path sent -> plan received)"
          if trips else f"{r['planned']} of {r['paths']} paths planned")
    print_table("streamed set-points: delay from target/pose to actuator/command",
                ["poses sent", "count", "p50 ms", "p99 ms", "max ms"],
                [[k, v["poses"], v["p50_ms"], v["p99_ms"], v["max_ms"]] for k, v in r["delays"].items()])
    write_json("path_stream", r)


if __name__ == "__main__":
    main()
