"""Round-trip latency, loss and CPU per message of the inverse and forward nodes beside echo nodes, in one run.

For each rate, each target process is driven alone for --duration seconds by this script (so they do not compete
for the 2 cores), with the same QoS, executor and output message types (benchmarks/echo_node.py):
  echo_pose    echo/pose -> echo/command (JointTrajectory)    the floor for the inverse node
  inverse      target/pose -> actuator/command                 IK + J + statics + accelerations + condition
  echo_joints  echo/joint_states -> echo/pose_out (PoseStamped) the floor for the forward node
  forward      joint_states -> platform/pose                    all-mode FK + tracking
With --chain, the inverse and forward nodes run together, the forward node reading the inverse node's
actuator/setpoint, and the driver counts the poses that get a command and an FK pose.
Latency = receive time - send stamp (same clock). CPU per message = (process CPU time during the run - its idle
CPU rate measured for 2 s before, times the run time) / messages answered.
With --calibrated, both nodes run on a calibrated machine (a parameter file with random errors of 1 mm and
0.1 deg, seed 0: docs/calibration.md), and the inverse node's targets are that machine's measured frame.
Run: .venv/bin/python benchmarks/bench_nodes.py [--rates 1000] [--duration 60] [--chain] [--calibrated]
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
from upu5dof_ros.nodes.common import qos  # noqa: E402
from upu5dof_ros.nodes.common.messages import fill_pose, fill_wrench  # noqa: E402
from upu5dof_ros.core.trajectories import PAPER_WRENCH, demo_trajectory  # noqa: E402

GEOM = Geometry()
#: (parameter file, CalibratedModel) with --calibrated, else None.
CALIBRATED = None
NAMES = ["r1", "r2", "r3", "alpha", "lambda"]
TARGETS = {
    "echo_pose": (["benchmarks/echo_node.py"], "echo/pose", PoseStamped, "echo/command", JointTrajectory),
    "inverse": (["-m", "upu5dof_ros.nodes.inverse.node"], "target/pose", PoseStamped, "actuator/command",
                JointTrajectory),
    "echo_joints": (["benchmarks/echo_node.py"], "echo/joint_states", JointState, "echo/pose_out", PoseStamped),
    "forward": (["-m", "upu5dof_ros.nodes.forward.node"], "joint_states", JointState, "platform/pose", PoseStamped),
}


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def stop(proc: subprocess.Popen) -> None:
    """End a node process: SIGTERM (it finishes its callback), SIGKILL after 10 s."""
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()


def wait_until(ex, target_t: float) -> None:
    """Spin the driver's executor until time.monotonic() reaches target_t (the send pacing)."""
    while True:
        now = time.monotonic()
        if now >= target_t:
            return
        ex.spin_once(timeout_sec=min(target_t - now, 0.001))


def make_inputs(n: int, rate: float):
    """Precomputed messages along the demo trajectory (so the driver's own cost is only publishing)."""
    q = demo_trajectory(np.arange(n) / rate)[0]
    pos, quat = q_to_position_quaternion(GEOM, q)
    act = actuator_positions(GEOM, q)
    if CALIBRATED is not None:                  # the calibrated machine's measured frame at the same readings
        model = CALIBRATED[1]
        for k in range(n):
            modes = model.forward(act[k])
            j = modes.nearest(pos[k])
            pos[k], quat[k] = modes.position[j], modes.quaternion[j]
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
    if CALIBRATED is not None and not name.startswith("echo"):
        args = [*args, "--ros-args", "--params-file", CALIBRATED[0]]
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
        while ((pub.get_subscription_count() == 0 or node.count_publishers(out_topic) == 0)
               and time.monotonic() < deadline):
            ex.spin_once(timeout_sec=0.05)
        if name == "inverse":
            wpub = node.create_publisher(WrenchStamped, "target/wrench", qos.OUT)
        n = int(rate * duration)
        poses, joints = make_inputs(n, rate)
        msgs = poses if in_type is PoseStamped else joints
        time.sleep(1.0)
        idle0, t_idle = cpu_seconds(proc.pid), time.monotonic()
        while time.monotonic() < t_idle + 2.0:
            ex.spin_once(timeout_sec=0.05)
        idle_rate = (cpu_seconds(proc.pid) - idle0) / (time.monotonic() - t_idle)
        cpu0, t_start = cpu_seconds(proc.pid), time.monotonic()
        period = 1.0 / rate
        for k in range(n):
            wait_until(ex, t_start + k * period)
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
        busy = cpu_seconds(proc.pid) - cpu0
        cpu = busy / elapsed
        busy -= idle_rate * (time.monotonic() - t_start)
    finally:
        node.destroy_node()
        stop(proc)
    lat = np.array([(recv[k] - k) / 1e6 for k in sent if k in recv])
    p = (lambda x: float(np.percentile(lat, x))) if len(lat) else (lambda x: float("nan"))
    return {"node": name, "rate_hz": rate, "sent": n, "received": len(lat), "achieved_send_hz": n / elapsed,
            "loss_pct": 100.0 * (1 - len(lat) / n), "p50_ms": p(50), "p90_ms": p(90), "p99_ms": p(99),
            "max_ms": float(lat.max()) if len(lat) else float("nan"), "cpu_pct": 100 * cpu,
            "cpu_us_per_msg": 1e6 * busy / max(1, len(lat)), "idle_cpu_pct": 100 * idle_rate}


def drive_chain(rate: float, duration: float) -> dict:
    """Both nodes together: target/pose -> inverse -> actuator/setpoint -> forward -> platform/pose."""
    extra = ["--params-file", CALIBRATED[0]] if CALIBRATED is not None else []
    procs = [subprocess.Popen([sys.executable, "-m", "upu5dof_ros.nodes.inverse.node", "--ros-args", *extra],
                              cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE),
             subprocess.Popen([sys.executable, "-m", "upu5dof_ros.nodes.forward.node", "--ros-args", "-r",
                               "joint_states:=actuator/setpoint", *extra], cwd=ROOT, stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE)]
    node = rclpy.create_node("bench_driver_chain")
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    got = {"actuator/command": {}, "platform/pose": {}}

    def listener(topic):
        def on(msg):
            got[topic][msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = time.time_ns()
        return on

    pub = node.create_publisher(PoseStamped, "target/pose", qos.OUT)
    node.create_subscription(JointTrajectory, "actuator/command", listener("actuator/command"), qos.STREAM_IN)
    node.create_subscription(PoseStamped, "platform/pose", listener("platform/pose"), qos.STREAM_IN)
    sent = []
    try:
        deadline = time.monotonic() + 20
        while (pub.get_subscription_count() == 0 or node.count_publishers("platform/pose") == 0
               or node.count_subscribers("actuator/setpoint") == 0) and time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        n = int(rate * duration)
        poses, _ = make_inputs(n, rate)
        time.sleep(1.0)
        t_start, period = time.monotonic(), 1.0 / rate
        for k in range(n):
            wait_until(ex, t_start + k * period)
            t_ns = time.time_ns()
            poses[k].header.stamp.sec, poses[k].header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
            sent.append(t_ns)
            pub.publish(poses[k])
        tail = time.monotonic() + 1.0
        while time.monotonic() < tail:
            ex.spin_once(timeout_sec=0.01)
    finally:
        node.destroy_node()
        for proc in procs:
            proc.send_signal(signal.SIGTERM)
        for proc in procs:
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
    out = {"rate_hz": rate, "duration_s": duration, "sent": len(sent)}
    for topic, rec in got.items():
        lat = np.array([(rec[k] - k) / 1e6 for k in sent if k in rec])
        out[topic] = {"loss_pct": 100.0 * (1 - len(lat) / len(sent)),
                      "p50_ms": float(np.percentile(lat, 50)) if len(lat) else float("nan"),
                      "p99_ms": float(np.percentile(lat, 99)) if len(lat) else float("nan")}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rates", type=float, nargs="+", default=[1000.0])
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--repeat", type=int, default=1, help="repetitions; the median of each figure is reported")
    ap.add_argument("--nodes", nargs="+", default=list(TARGETS), choices=list(TARGETS))
    ap.add_argument("--chain", action="store_true", help="both nodes chained (inverse -> setpoint -> forward)")
    ap.add_argument("--calibrated", action="store_true", help="the nodes on a calibrated machine (see above)")
    args = ap.parse_args()
    if args.calibrated:
        global CALIBRATED
        import tempfile

        import yaml

        from upu5dof_ros.cli_calibrate import calibrated_file
        from upu5dof_ros.core.calibration import parameters as table
        from upu5dof_ros.core.calibration.model import CalibratedModel
        rng = np.random.default_rng(0)
        p = np.where(np.array([u == "rad" for u in table.UNITS]), np.radians(0.1), 1e-3) * rng.standard_normal(
            table.SIZE)
        model = CalibratedModel(GEOM, p)
        path = Path(tempfile.mkdtemp(prefix="upu5dof-bench-")) / "calibrated.yaml"
        path.write_text(yaml.safe_dump(calibrated_file(None, model)))
        CALIBRATED = (str(path), model)
    rclpy.init()
    if args.chain:
        try:
            for rate in args.rates:
                r = drive_chain(rate, args.duration)
                print_table(f"Chained inverse -> forward at {rate:g} Hz for {args.duration:g} s ({r['sent']} poses)",
                            ["output", "loss %", "p50 ms", "p99 ms"],
                            [[t, v["loss_pct"], v["p50_ms"], v["p99_ms"]] for t, v in r.items() if isinstance(v, dict)])
                write_json(f"nodes_chain_{rate:g}", r)
        finally:
            rclpy.shutdown()
        return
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
        cpu_ratio = r["cpu_us_per_msg"] / ref["cpu_us_per_msg"] if ref and ref is not r else 1.0
        p99_ratio = r["p99_ms"] / ref["p99_ms"] if ref and ref is not r else 1.0
        rows.append([r["node"], r["rate_hz"], r["sent"], r["loss_pct"], r["p50_ms"], r["p99_ms"], r["max_ms"],
                     r["cpu_pct"], r["cpu_us_per_msg"], cpu_ratio, ratio, p99_ratio])
    print_table(f"Round trip through each node ({args.duration:g} s per run, median of {args.repeat})",
                ["node", "rate Hz", "sent", "loss %", "p50 ms", "p99 ms", "max ms", "CPU %", "CPU us/msg",
                 "CPU/msg / echo", "p50 / echo", "p99 / echo"], rows)
    write_json("nodes", {"duration_s": args.duration, "repeat": args.repeat, "results": results})


if __name__ == "__main__":
    main()
