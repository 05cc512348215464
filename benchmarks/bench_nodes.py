"""Round-trip latency, loss and CPU of the inverse and forward nodes beside a trivial echo node, in one run.

For each rate, each target process (echo, inverse, forward) is driven alone for --duration seconds by this
script (so they do not compete for the 2 cores), with the same QoS and executor:
  echo     echo/pose -> echo/pose_out               (the transport floor)
  inverse  target/pose -> actuator/command          (IK + J + statics + efforts, demo trajectory, paper load)
  forward  joint_states -> platform/pose            (all-mode FK + tracking + twist)
Latency = receive time - send stamp (same clock). Run: .venv/bin/python benchmarks/bench_nodes.py [--rates 1000]
"""
from __future__ import annotations

import argparse
import os
import signal
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_DOMAIN_ID", str(5 + os.getpid() % 90))
os.environ.setdefault("ROS_LOG_DIR", __import__("tempfile").mkdtemp(prefix="upu5dof-bench-roslog-"))

import rclpy  # noqa: E402
from geometry_msgs.msg import PoseStamped, WrenchStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from trajectory_msgs.msg import JointTrajectory  # noqa: E402

from benchmarks._common import print_table, write_json  # noqa: E402
from upu5dof_ros.core.geometry import Geometry  # noqa: E402
from upu5dof_ros.core.inverse import actuator_positions  # noqa: E402
from upu5dof_ros.core.pose import q_to_position_quaternion  # noqa: E402
from upu5dof_ros.nodes import qos  # noqa: E402
from upu5dof_ros.nodes.messages import fill_pose, fill_wrench  # noqa: E402
from upu5dof_ros.trajectories import PAPER_WRENCH, demo_trajectory  # noqa: E402

GEOM = Geometry()
NAMES = ["r1", "r2", "r3", "alpha", "lambda"]
TARGETS = {
    "echo_pose": (["benchmarks/echo_node.py"], "echo/pose", PoseStamped, "echo/pose_out", PoseStamped),
    "inverse": (["-m", "upu5dof_ros.nodes.inverse_node"], "target/pose", PoseStamped, "actuator/command", JointTrajectory),
    "echo_joints": (["benchmarks/echo_node.py"], "echo/joint_states", JointState, "echo/joint_states_out", JointState),
    "forward": (["-m", "upu5dof_ros.nodes.forward_node"], "joint_states", JointState, "platform/pose", PoseStamped),
}


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def make_inputs(n: int, rate: float):
    """Precomputed messages along the demo trajectory (so the driver's own cost is only publishing)."""
    q = demo_trajectory(np.arange(n) / rate)[0]
    pos, quat = q_to_position_quaternion(GEOM, q)
    act = actuator_positions(GEOM, q)
    poses, joints = [], []
    for k in range(n):
        p = PoseStamped()
        p.header.frame_id = "base_link"
        fill_pose(p.pose, pos[k], quat[k])
        poses.append(p)
        joints.append(JointState(name=NAMES, position=[float(x) for x in act[k]]))
    return poses, joints


def drive(name: str, rate: float, duration: float) -> dict:
    args, in_topic, in_type, out_topic, out_type = TARGETS[name]
    proc = subprocess.Popen([sys.executable, *args], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    node = rclpy.create_node(f"bench_driver_{name}")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    sent, recv = {}, {}
    pub = node.create_publisher(in_type, in_topic, qos.OUT)

    def on_out(msg):
        recv[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = time.time_ns()

    node.create_subscription(out_type, out_topic, on_out, qos.STREAM_IN)
    try:
        deadline = time.monotonic() + 20
        while (pub.get_subscription_count() == 0 or node.count_publishers(out_topic) == 0) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        if name == "inverse":
            wpub = node.create_publisher(WrenchStamped, "target/wrench", qos.OUT)
        n = int(rate * duration)
        poses, joints = make_inputs(n, rate)
        msgs = poses if in_type is PoseStamped else joints
        time.sleep(1.0)
        cpu0, t_start = cpu_seconds(proc.pid), time.monotonic()
        period = 1.0 / rate
        for k in range(n):
            target_t = t_start + k * period
            while True:
                now = time.monotonic()
                if now >= target_t:
                    break
                ex.spin_once(timeout_sec=min(target_t - now, 0.001))
            if name == "inverse" and k % 50 == 0:
                w = WrenchStamped()
                w.header.frame_id = "base_link"
                fill_wrench(w.wrench, PAPER_WRENCH[:3], PAPER_WRENCH[3:])
                wpub.publish(w)
            msg = msgs[k]
            t_ns = time.time_ns()
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
            sent[t_ns] = t_ns
            pub.publish(msg)
        elapsed = time.monotonic() - t_start
        tail = time.monotonic() + 1.0
        while time.monotonic() < tail:
            ex.spin_once(timeout_sec=0.01)
        cpu = (cpu_seconds(proc.pid) - cpu0) / elapsed
    finally:
        node.destroy_node()
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
    lat = np.array([(recv[k] - k) / 1e6 for k in sent if k in recv])
    p = (lambda x: float(np.percentile(lat, x))) if len(lat) else (lambda x: float("nan"))
    return {"node": name, "rate_hz": rate, "sent": n, "received": len(lat), "achieved_send_hz": n / elapsed,
            "loss_pct": 100.0 * (1 - len(lat) / n), "p50_ms": p(50), "p90_ms": p(90), "p99_ms": p(99),
            "max_ms": float(lat.max()) if len(lat) else float("nan"), "cpu_pct": 100 * cpu}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rates", type=float, nargs="+", default=[1000.0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=1, help="repetitions; the median of each figure is reported")
    ap.add_argument("--nodes", nargs="+", default=list(TARGETS), choices=list(TARGETS))
    args = ap.parse_args()
    rclpy.init()
    results = []
    try:
        for rate in args.rates:
            for name in args.nodes:
                runs = [drive(name, rate, args.duration) for _ in range(args.repeat)]
                med = {k: (statistics.median(r[k] for r in runs) if isinstance(runs[0][k], float) else runs[0][k])
                       for k in runs[0]}
                results.append(med)
                print(f"{name} @ {rate:g} Hz: p50 {med['p50_ms']:.3f} ms, loss {med['loss_pct']:.2f} %", flush=True)
    finally:
        rclpy.shutdown()
    floor = {(r["rate_hz"], r["node"]): r for r in results}
    rows = []
    for r in results:
        ref = floor.get((r["rate_hz"], "echo_pose" if r["node"] in ("inverse", "echo_pose") else "echo_joints"))
        ratio = r["p50_ms"] / ref["p50_ms"] if ref and ref is not r else 1.0
        rows.append([r["node"], r["rate_hz"], r["achieved_send_hz"], r["sent"], r["loss_pct"], r["p50_ms"],
                     r["p90_ms"], r["p99_ms"], r["max_ms"], r["cpu_pct"], ratio])
    print_table(f"Round trip through each node ({args.duration:g} s per run, median of {args.repeat})",
                ["node", "rate Hz", "sent Hz", "sent", "loss %", "p50 ms", "p90 ms", "p99 ms", "max ms", "CPU %",
                 "p50 / echo"], rows)
    write_json("nodes", {"duration_s": args.duration, "repeat": args.repeat, "results": results})


if __name__ == "__main__":
    main()
