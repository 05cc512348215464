"""upu5dof_launch as a subprocess: it runs both nodes and the demo, and stops everything on SIGINT, SIGTERM and even
on SIGKILL of the launcher (parent-death signal), leaving no process behind."""
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


def alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:        # a zombie is not a running process
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except OSError:
        return False


class Launch:
    """The launcher as a subprocess, its output read by a thread into a list of lines."""

    def __init__(self, *args):
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen([sys.executable, "-m", "upu5dof_ros.launch", *args], cwd=ROOT, env=env,
                                     stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines = []
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self):
        for line in iter(self.proc.stdout.readline, ""):
            self.lines.append(line)

    def wait_for(self, pattern, timeout):
        deadline, seen = time.monotonic() + timeout, 0
        while time.monotonic() < deadline:
            for line in self.lines[seen:]:
                mt = re.search(pattern, line)
                if mt:
                    return mt
            seen = len(self.lines)
            if self.proc.poll() is not None and not self._reader.is_alive():
                break
            time.sleep(0.05)
        return None

    def finish(self, timeout=15):
        try:
            self.proc.wait(timeout=timeout)
        finally:
            if self.proc.poll() is None:
                self.proc.kill()
                self.proc.wait(5)
        self._reader.join(5)
        return self.proc.returncode

    def output(self):
        return "".join(self.lines)


def wait_gone(pids, timeout=10.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and any(alive(p) for p in pids):
        time.sleep(0.1)
    return [p for p in pids if alive(p)]


@pytest.mark.parametrize("how", [signal.SIGINT, signal.SIGTERM, signal.SIGKILL], ids=["INT", "TERM", "KILL"])
def test_demo_runs_and_stops_without_orphans(how):
    run = Launch("--demo")
    try:
        mt = run.wait_for(r"pids ([\d ]+)\)", 20)
        assert mt, run.output()
        pids = [int(p) for p in mt.group(1).split()]
        assert len(pids) == 3
        assert run.wait_for(r"commands +[1-9]\d* +FK poses +[1-9]\d*", 40), run.output()
        run.proc.send_signal(how)
    finally:
        code = run.finish()
    if how != signal.SIGKILL:
        assert code == 0 and f"stopped ({how.name})" in run.output()
    assert wait_gone(pids) == [], "child processes outlived the launcher"


def test_invalid_parameters_file_stops_with_the_reason(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**:\n  ros__parameters:\n    limits:\n      leg_min: 2.0\n")
    run = Launch("--params-file", str(bad), "--duration", "20")
    assert run.finish(timeout=30) == 1
    assert "leg_min < leg_max" in run.output()


def test_demo_gets_the_parameter_file_and_its_geometry():
    """Regression (issue 9 item 15): the demo node always used the built-in geometry and got no --params-file."""
    import rclpy
    from rclpy.parameter import Parameter

    from upu5dof_ros.launch import commands
    from upu5dof_ros.nodes.demo.targets import DemoNode
    for cmd in commands("/tmp/machine.yaml", True, []):
        assert cmd[cmd.index("--params-file") + 1] == "/tmp/machine.yaml"
    rclpy.init()
    try:
        node = DemoNode(parameter_overrides=[Parameter("geometry.base_side", value=2.0),
                                             Parameter("base_frame", value="world")])
        assert node.geom.base_side == 2.0 and node.frame == "world"
        node.destroy_node()
    finally:
        rclpy.shutdown()


def test_every_node_has_a_console_script():
    """Regression (issue 9 item 16): `ros2 run upu5dof_ros upu5dof_demo` needs a console script."""
    from importlib.metadata import entry_points
    scripts = {e.name: e.value for e in entry_points(group="console_scripts")}
    for name, target in (("upu5dof_inverse", "upu5dof_ros.nodes.inverse.node:main"),
                         ("upu5dof_forward", "upu5dof_ros.nodes.forward.node:main"),
                         ("upu5dof_demo", "upu5dof_ros.nodes.demo.targets:main"),
                         ("upu5dof_sim", "upu5dof_ros.nodes.sim.node:main"),
                         ("upu5dof_demo_plan", "upu5dof_ros.nodes.demo.plan:main")):
        assert scripts.get(name) == target


#: Topics every node publishes by design (logs, parameter events, diagnostics, which an aggregator collects).
SHARED_TOPICS = {"/rosout", "/parameter_events", "/diagnostics"}


def watch_graph(seconds: float):
    """From this process, while a launch runs: the publishing nodes of every topic (seen at the end) and the
    stamps of platform/joint_states."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState
    rclpy.init()
    node = rclpy.create_node("graph_watcher")
    stamps = []
    node.create_subscription(JointState, "/platform/joint_states",
                             lambda m: stamps.append(m.header.stamp.sec + m.header.stamp.nanosec * 1e-9), 50)
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    try:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            ex.spin_once(timeout_sec=0.05)
        publishers = {topic: sorted({f"{i.node_namespace.rstrip('/')}/{i.node_name}"
                                     for i in node.get_publishers_info_by_topic(topic)})
                      for topic, _ in node.get_topic_names_and_types()}
    finally:
        ex.shutdown()
        node.destroy_node()
        rclpy.shutdown()
    return publishers, stamps


def test_sim_launch_closes_the_loop_and_prints_tracking_and_efforts():
    """upu5dof_launch --sim: four processes on simulated time; the demo's line reports the tracking error and the
    efforts once a simulated second; after the first seconds the error is millimetres, nothing is rejected.
    Regression (issue 16): the simulator and the forward node both published platform/joint_states (stamps twice
    and backwards) and three nodes published markers: now each topic has exactly one publishing node, and the
    stamps of platform/joint_states only go forward."""
    # bounded waits on the loop's own progress, not a fixed duration: on a slow machine the four processes take
    # seconds to start (in CI the demo's first line came 4-5 s into a 9 s run, leaving 2 s of simulated time)
    run = Launch("--sim", "--duration", "60")
    try:
        assert run.wait_for(r"pids ([\d ]+)\)", 20), run.output()
        assert run.wait_for(r"t=\s*[\d.]+s \(sim\)", 40), run.output()                  # the loop runs
        publishers, stamps = watch_graph(4.0)
        assert run.wait_for(r"t=\s*(?:[4-9]|\d\d+)\.\ds \(sim\)", 40), run.output()   # 4 s of simulated time
        run.proc.send_signal(signal.SIGINT)
        assert run.finish(timeout=40) == 0, run.output()
    finally:
        if run.proc.poll() is None:
            run.proc.send_signal(signal.SIGINT)
            run.finish(timeout=40)
        out = run.output()
    shared = {t: p for t, p in publishers.items() if len(p) > 1 and t not in SHARED_TOPICS}
    assert not shared, shared
    assert publishers.get("/clock") == ["/upu5dof_sim"] and publishers.get("/platform/joint_states") == [
        "/upu5dof_forward"], publishers
    assert len(stamps) > 50 and np.all(np.diff(stamps) > 0.0), np.diff(stamps)[np.diff(stamps) <= 0.0]
    assert "started 4 processes" in out and "closed loop through upu5dof_sim" in out
    rows = [tuple(map(float, mt.groups())) for mt in re.finditer(
        r"t=\s*([\d.]+)s \(sim\).*tracking max \|dp\|\s*([\d.]+) mm\s+\|dtheta\|\s*([\d.]+) mrad", out)]
    assert len(rows) >= 3, out
    late = [r for r in rows if r[0] >= 3.0]
    assert late and max(r[1] for r in late) < 10.0 and max(r[2] for r in late) < 20.0, (rows, out[-3000:])
    assert "efforts Fa [" in out and "of limit [" in out
    assert "simulation stopped" not in out and not re.search(r"rejected [^\n]*=[1-9]", out), out


BAD_FILES = {
    "invalid YAML": ("/**:\n  ros__parameters:\n    geometry: {base_side: [1.0\n", "Couldn't parse params file"),
    "out of range": ("/**:\n  ros__parameters:\n    geometry:\n      base_side: -1.0\n", "out of range"),
    "wrong type": ("/**:\n  ros__parameters:\n    geometry:\n      base_side: abc\n", "expecting type 'DOUBLE'"),
    "invalid together": ("/**:\n  ros__parameters:\n    limits:\n      leg_min: 1.4\n", "leg_min < leg_max"),
}


def test_plan_launch_executes_a_planned_path_within_the_drives():
    """upu5dof_launch --plan (DEMO=plan, issue 20): the simulator executes the inverse node's plan of the example
    path under the load; the demo reports the planned duration, the tracking error against the plan (sub-millimetre:
    the plan is within the drives and the feed-forward efforts are the plan's), each drive's peak effort below its
    limit, and no stop."""
    run = Launch("--plan", "--duration", "90")
    try:
        # ~12 s: start-up, the worker, 2.9 s of motion (a first plan that comes late is reported and not evaluated)
        assert run.wait_for(r"path \d+: planned [\d.]+ s \(\d+ points, arrived", 80), run.output()
        run.proc.send_signal(signal.SIGINT)
    finally:
        run.finish(timeout=30)
    out = run.output()
    mt = re.search(r"path \d+: planned ([\d.]+) s \((\d+) points, arrived [\d.]+ s before its start\); tracking max "
                   r"\|dr\| \[([\d. ]+)\] mm  \|dalpha\| ([\d.]+) \|dlambda\| ([\d.]+) mrad; peak effort "
                   r"\[[\d ]+\] N, N m = \[([\d% ]+)\] of the limits .*; no drive saturated; no stop hit", out)
    assert mt, out
    duration, points = float(mt.group(1)), int(mt.group(2))
    assert 1.0 < duration < 10.0 and abs(points - duration * 1000) <= 2         # plan.rate 1 kHz, after t = 0
    assert max(map(float, mt.group(3).split())) < 1.0 and float(mt.group(4)) < 2.0 and float(mt.group(5)) < 2.0
    assert all(0 < int(u.rstrip("%")) < 100 for u in mt.group(6).split())
    assert "rejected" not in out, out


@pytest.mark.parametrize("node", ["inverse.node", "forward.node"])
@pytest.mark.parametrize("case", list(BAD_FILES))
def test_bad_parameter_file_exits_2_with_one_error_line(tmp_path, node, case):
    """Regression (issue 9 item 8): invalid YAML, a value out of range and a wrong type gave a traceback and exit 1."""
    text, reason = BAD_FILES[case]
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    r = subprocess.run([sys.executable, "-m", f"upu5dof_ros.nodes.{node}", "--ros-args", "--params-file", str(path)],
                       cwd=ROOT, capture_output=True, text=True, timeout=60)
    ours = [line for line in r.stderr.splitlines() if "invalid configuration" in line]
    assert r.returncode == 2 and "Traceback" not in r.stderr + r.stdout
    assert len(ours) == 1 and reason in ours[0] and "[ERROR]" in ours[0]


def test_unknown_parameter_is_named_in_a_warning(tmp_path):
    """Also: an integer in the file for a double parameter (base_side: 1) is that double, not a type error."""
    path = tmp_path / "typo.yaml"
    path.write_text("/**:\n  ros__parameters:\n    geometry:\n      base_sid: 1.0\n      base_side: 1\n")
    proc = subprocess.Popen([sys.executable, "-m", "upu5dof_ros.nodes.inverse.node", "--ros-args", "--params-file",
                             str(path)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    deadline = time.monotonic() + 30
    while not any("geometry L =" in line for line in lines) and time.monotonic() < deadline:
        time.sleep(0.1)
    proc.send_signal(signal.SIGTERM)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:                   # never leave the node behind
        proc.kill()
        proc.wait(5)
    reader.join(5)
    assert any("[WARN]" in line and "geometry.base_sid" in line for line in lines)
    assert any("[INFO]" in line and "constraint policy 'reject'" in line and "L = 1.0 m" in line for line in lines)


def _stub_launch_modules(monkeypatch):
    """launch and launch_ros are not on PyPI: stand-ins that record what the launch file builds."""
    import types

    class Recorded:
        def __init__(self, *args, **kwargs):
            self.args, self.kwargs = args, kwargs

    class LaunchConfiguration:
        def __init__(self, name):
            self.name = name

        def perform(self, context):
            return context.launch_configurations[self.name]

    mods = {"launch": types.ModuleType("launch"), "launch.actions": types.ModuleType("launch.actions"),
            "launch.substitutions": types.ModuleType("launch.substitutions"),
            "launch_ros": types.ModuleType("launch_ros"), "launch_ros.actions": types.ModuleType("launch_ros.actions")}
    mods["launch"].LaunchDescription = Recorded
    mods["launch.actions"].DeclareLaunchArgument = Recorded
    mods["launch.actions"].OpaqueFunction = Recorded
    mods["launch.substitutions"].LaunchConfiguration = LaunchConfiguration
    mods["launch_ros.actions"].Node = Recorded
    for name, mod in mods.items():
        monkeypatch.setitem(sys.modules, name, mod)


@pytest.mark.parametrize("mode, flags", [("nodes", []), ("demo", ["--demo"]), ("sim", ["--sim"]),
                                         ("plan", ["--plan"])])
def test_launch_file_starts_what_upu5dof_launch_starts(monkeypatch, mode, flags):
    """launch/upu5dof.launch.py (issue 18) for a full ROS install: per mode, the console scripts of the modules
    that upu5dof_launch runs (setup.py's entry points), with the same parameter files, overrides and remaps."""
    import importlib.util
    import types
    from importlib.metadata import entry_points

    import yaml

    from upu5dof_ros.launch import commands
    _stub_launch_modules(monkeypatch)
    spec = importlib.util.spec_from_file_location("upu5dof_launch_file", ROOT / "launch" / "upu5dof.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    declared = {a.args[0]: a.kwargs for a in description.args[0] if "default_value" in a.kwargs}
    assert declared["mode"]["default_value"] == "nodes" and mode in declared["mode"]["choices"]
    opaque = next(a for a in description.args[0] if "function" in a.kwargs)
    context = types.SimpleNamespace(launch_configurations={"mode": mode, "params_file": "/tmp/machine.yaml"})
    nodes = opaque.kwargs["function"](context)
    scripts = {e.name: e.value.split(":")[0] for e in entry_points(group="console_scripts")}
    expected = commands("/tmp/machine.yaml", mode == "demo", [], mode == "sim", mode == "plan")
    assert len(nodes) == len(expected)
    for node, cmd in zip(nodes, expected):
        k = cmd.index("--ros-args")
        assert scripts[node.kwargs["executable"]] == cmd[k - 1]            # the same module
        rest = cmd[k + 1:]
        files = [rest[i + 1] for i in range(0, len(rest), 2) if rest[i] == "--params-file"]
        params = node.kwargs["parameters"]
        assert params[:len(files)] == files
        overrides = {v.partition(":=")[0]: yaml.safe_load(v.partition(":=")[2])
                     for f, v in zip(rest[::2], rest[1::2]) if f == "-p"}
        assert (params[len(files)] if len(params) > len(files) else {}) == overrides
        remaps = [tuple(v.split(":=")) for f, v in zip(rest[::2], rest[1::2]) if f == "-r"]
        assert list(node.kwargs["remappings"]) == remaps
