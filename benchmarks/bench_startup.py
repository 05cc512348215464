"""Node start-up: wall time from process start to the first answer, with a cold and a warm kernel cache.

Cold: NUMBA_CACHE_DIR points at an empty folder, so every kernel the node uses is compiled (the first start after
an install). Warm: the same folder again (every later start). For each node, a driver publishes a target every
20 ms from before the process starts and waits for the first output (inverse: actuator/command; forward:
platform/pose). The node logs how long its kernels took to load (kernel_load_s).
Run: .venv/bin/python benchmarks/bench_startup.py [--repeat 3]
"""
from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(5 + os.getpid() % 90))
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="upu5dof-bench-roslog-"))

import numpy as np  # noqa: E402
import rclpy  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from benchmarks._common import print_table, write_json  # noqa: E402
from upu5dof_ros.core.geometry import Geometry  # noqa: E402
from upu5dof_ros.core.inverse import actuator_positions  # noqa: E402
from upu5dof_ros.core.pose import q_to_position_quaternion  # noqa: E402
from upu5dof_ros.nodes.common import qos  # noqa: E402
from upu5dof_ros.nodes.common.messages import fill_pose  # noqa: E402

HOME = np.array([0.15, 0.0, 0.2, 0.0, 1.1])
NODES = {"inverse": ("upu5dof_ros.nodes.inverse.node", "target/pose", "actuator/command", JointTrajectory),
         "forward": ("upu5dof_ros.nodes.forward.node", "joint_states", "platform/pose", PoseStamped)}


def first_answer(name: str, cache: str, timeout: float = 120.0) -> float:
    module, in_topic, out_topic, out_type = NODES[name]
    node = rclpy.create_node(f"startup_driver_{name}")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    got = []
    node.create_subscription(out_type, out_topic, lambda msg: got.append(time.monotonic()), qos.STREAM_IN)
    geom = Geometry()
    if name == "inverse":
        msg, pub = PoseStamped(), node.create_publisher(PoseStamped, in_topic, qos.OUT)
        msg.header.frame_id = "base_link"
        fill_pose(msg.pose, *q_to_position_quaternion(geom, HOME))
    else:
        msg = JointState(name=["r1", "r2", "r3", "alpha", "lambda"],
                         position=[float(x) for x in actuator_positions(geom, HOME)])
        pub = node.create_publisher(JointState, in_topic, qos.OUT)
    t0 = time.monotonic()
    proc = subprocess.Popen([sys.executable, "-m", module], cwd=ROOT, env={**os.environ, "NUMBA_CACHE_DIR": cache},
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while not got and time.monotonic() < t0 + timeout:
            pub.publish(msg)
            ex.spin_once(timeout_sec=0.02)
    finally:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
        node.destroy_node()
    return (got[0] - t0) if got else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    rclpy.init()
    rows, out = [], {}
    try:
        for name in NODES:
            cache = tempfile.mkdtemp(prefix="upu5dof-numba-cache-")
            cold = first_answer(name, cache)
            warm = statistics.median(first_answer(name, cache) for _ in range(args.repeat))
            rows.append([name, cold, warm])
            out[name] = {"cold_cache_s": cold, "warm_cache_s": warm}
    finally:
        rclpy.shutdown()
    print_table("Start-up: process start to first answer (s)", ["node", "cold cache (first start)",
                                                               f"warm cache (median of {args.repeat})"], rows)
    write_json("startup", out)


if __name__ == "__main__":
    main()
