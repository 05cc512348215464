"""`upu5dof record` and `upu5dof plot` (docs/recording.md): a demo run recorded through real DDS into a rosbag2/
MCAP file, read back with a second, independent library (rosbags: its own MCAP parser, and types built from the
definitions stored in the file alone), replayed into a fresh forward node, and plotted; bad input.

The recorders run as `python -m upu5dof_ros.cli record` subprocesses (three at once: one started before the demo,
so that every topic appears during its run; one with --duration; one stopped by SIGTERM) while `upu5dof_launch
--demo` runs; every process is ended by its pid. The demo's forward node reads actuator/setpoint as its
joint_states, so the replay publishes the recorded actuator/setpoint messages onto a fresh forward node's
joint_states.
"""
import json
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
from mcap.reader import make_reader
from test_launch import Launch

from upu5dof_ros.cli import main

ROOT = Path(__file__).resolve().parent.parent
#: The demo's topics and their types (the demo publishes its targets as one-point target/trajectory messages).
DEMO_TOPICS = {"/actuator/command": "trajectory_msgs/msg/JointTrajectory",
               "/actuator/setpoint": "sensor_msgs/msg/JointState",
               "/platform/pose": "geometry_msgs/msg/PoseStamped",
               "/constraint/wrench": "geometry_msgs/msg/WrenchStamped",
               "/target/trajectory": "trajectory_msgs/msg/MultiDOFJointTrajectory",
               "/target/wrench": "geometry_msgs/msg/WrenchStamped",
               "/diagnostics": "diagnostic_msgs/msg/DiagnosticArray"}
RECORD_S = 5.0


def upu5dof(capsys, *args):
    """`upu5dof ARGS` in this process: (exit status, stdout, stderr); argparse's exit is a status like any other."""
    try:
        code = main([str(a) for a in args])
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


class Process:
    """A subprocess whose stdout is read by a thread into a list of lines (stderr apart)."""

    def __init__(self, *args):
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen([sys.executable, *map(str, args)], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True)
        self.lines, self.err = [], []
        self._threads = [threading.Thread(target=lambda s=s, box=box: box.extend(iter(s.readline, "")), daemon=True)
                         for s, box in ((self.proc.stdout, self.lines), (self.proc.stderr, self.err))]
        for t in self._threads:
            t.start()

    def wait_for(self, pattern, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if any(re.search(pattern, line) for line in list(self.lines) + list(self.err)):
                return True
            if self.proc.poll() is not None:
                break
            time.sleep(0.05)
        return any(re.search(pattern, line) for line in list(self.lines) + list(self.err))

    def finish(self, timeout=20):
        try:
            self.proc.wait(timeout=timeout)
        finally:
            if self.proc.poll() is None:           # never leave it behind
                self.proc.kill()
                self.proc.wait(5)
            for t in self._threads:
                t.join(5)
        return self.proc.returncode

    def output(self):
        return "".join(self.lines) + "".join(self.err)


def recorder(*args):
    return Process("-m", "upu5dof_ros.cli", "record", *args)


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    """Three recordings of one demo run: `early` (started before the demo, stopped by SIGINT), `timed` (--duration,
    --json, every default topic) and `term` (actuator/command only, stopped by SIGTERM)."""
    d = tmp_path_factory.mktemp("bags")
    paths = {k: d / f"{k}.mcap" for k in ("early", "timed", "term")}
    procs = {"early": recorder("--out", paths["early"], "--topics", "actuator/command", "/platform/pose")}
    run = None
    try:
        assert procs["early"].wait_for(r"waiting for 2 topics", 30), procs["early"].output()
        run = Launch("--demo", "--duration", "40")
        assert run.wait_for(r"commands +[1-9]\d* +FK poses +[1-9]", 40), run.output()
        procs["timed"] = recorder("--out", paths["timed"], "--duration", RECORD_S, "--json")
        procs["term"] = recorder("--out", paths["term"], "--topics", "/actuator/command")
        codes = {"timed": procs["timed"].finish(timeout=RECORD_S + 30)}
        assert procs["term"].wait_for(r"recording /actuator/command", 5), procs["term"].output()
        procs["term"].proc.send_signal(signal.SIGTERM)
        procs["early"].proc.send_signal(signal.SIGINT)
        codes["term"], codes["early"] = procs["term"].finish(), procs["early"].finish()
        run.proc.send_signal(signal.SIGINT)
        assert run.finish(timeout=20) == 0, run.output()
    finally:                                            # whatever failed, every process started is ended
        for p in procs.values():
            if p.proc.poll() is None:
                p.proc.send_signal(signal.SIGTERM)
            p.finish(timeout=10)
        if run is not None and run.proc.poll() is None:
            run.proc.send_signal(signal.SIGINT)
            run.finish(timeout=20)
    return {"paths": paths, "codes": codes, "out": {k: p.output() for k, p in procs.items()},
            "summary": json.loads("".join(procs["timed"].lines))}


def read_with_rosbags(path, topics=None):
    """{topic: [(log_time, raw bytes, message)]} and the connections, through rosbags alone: its MCAP reader and types
    built from the definitions in the file (an empty type store: nothing from rclpy or the installed packages)."""
    from rosbags.highlevel import AnyReader
    out = {}
    with AnyReader([Path(path)]) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for c, t, raw in reader.messages(connections=conns):
            out.setdefault(c.topic, []).append((t, raw, reader.deserialize(raw, c.msgtype)))
        return out, {c.topic: c for c in reader.connections}


def in_common_span(data, a, b):
    """(messages of topic a, messages of topic b) received while the recorder was receiving both."""
    ta, tb = ([t for t, _, _ in data[k]] for k in (a, b))
    lo, hi = max(ta[0], tb[0]), min(ta[-1], tb[-1])
    return sum(lo <= t <= hi for t in ta), sum(lo <= t <= hi for t in tb)


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_recorded_demo_reads_back_with_a_second_library(bags):
    """(a) The --duration recording: exit 0, the summary's counts; rosbags finds every topic with its type, one
    actuator/command per target (the demo sends 100 Hz) once received, receive times and stamps that increase, each
    actuator/command deserialised from the file's own definition equal to rclpy's deserialize_message of the same
    bytes, the QoS the publishers offered, and the type hashes that rosbags computes from its own Jazzy type store."""
    from rclpy.serialization import deserialize_message
    from rosbags.typesys import Stores, get_typestore
    from trajectory_msgs.msg import JointTrajectory
    assert bags["codes"]["timed"] == 0, bags["out"]["timed"]
    summary = bags["summary"]
    assert summary["stopped_by"] == "duration" and RECORD_S <= summary["duration_s"] < RECORD_S + 1.0
    data, conns = read_with_rosbags(bags["paths"]["timed"])
    assert {t: conns[t].msgtype for t in DEMO_TOPICS if t in conns} == DEMO_TOPICS
    assert {t: c.msgcount for t, c in conns.items()} == {t: s["count"] for t, s in summary["topics"].items()}
    assert all(len(v) == conns[t].msgcount for t, v in data.items())
    # every target answered once the recorder hears the answers: a topic's messages arrive only after discovery has
    # matched the recorder with its publisher, seconds after it shows in the graph on a loaded machine (2.2 s beside
    # a busy loop here), so the counts are compared over the span in which both topics were received
    for topic in ("/actuator/command", "/platform/pose"):
        answers, targets = in_common_span(data, topic, "/target/trajectory")
        assert answers >= 20 and answers >= 0.9 * targets - 5, (topic, answers, targets, summary["topics"])
    assert 2 <= len(data["/diagnostics"]) <= 4 * RECORD_S          # each node's at 1 Hz
    assert set(summary["never_published"]) >= {"/target/pose", "/joint_states"}
    for topic, msgs in data.items():
        assert np.all(np.diff([t for t, _, _ in msgs]) >= 0), topic
    for topic in ("/actuator/command", "/actuator/setpoint", "/platform/pose", "/target/trajectory"):
        assert np.all(np.diff([stamp_ns(m) for _, _, m in data[topic]]) > 0), topic
    for _, raw, m in data["/actuator/command"]:
        ref = deserialize_message(raw, JointTrajectory)
        assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id, list(m.joint_names)) == \
            (ref.header.stamp.sec, ref.header.stamp.nanosec, ref.header.frame_id, list(ref.joint_names))
        assert len(m.points) == len(ref.points) == 1
        for a, b in zip(m.points, ref.points):
            for field in ("positions", "velocities", "accelerations", "effort"):
                assert list(getattr(a, field)) == list(getattr(b, field)), field
            assert (a.time_from_start.sec, a.time_from_start.nanosec) == \
                (b.time_from_start.sec, b.time_from_start.nanosec)
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    with open(bags["paths"]["timed"], "rb") as f:        # the first library for what rosbags does not expose
        from mcap.reader import make_reader
        summary_section = make_reader(f).get_summary()
    assert summary_section is not None and summary_section.statistics.message_count == summary["messages"]
    for ch in (c for c in summary_section.channels.values() if c.topic in DEMO_TOPICS):
        schema = summary_section.schemas[ch.schema_id]
        assert schema.encoding == "ros2msg" and ch.message_encoding == "cdr"
        assert ch.metadata["topic_type_hash"] == jazzy.hash_rihs01(schema.name), ch.topic
        qos = conns[ch.topic].ext.offered_qos_profiles
        assert qos and all(q.reliability.name == "RELIABLE" for q in qos), ch.topic


def test_per_topic_times_of_the_demo_recording(bags):
    """The topic log: per topic in graph <= subscribed <= matched <= first message = its first log time, stored."""
    summary, firsts = bags["summary"], {}
    with open(bags["paths"]["timed"], "rb") as f:
        reader = make_reader(f)
        stored = {m.name: m.metadata for m in reader.iter_metadata()}["upu5dof_record"]
        for _, channel, message in reader.iter_messages(log_time_order=True):
            firsts.setdefault(channel.topic, message.log_time)
    assert json.loads(stored["topics"]) == summary["topics"] and set(firsts) == set(summary["topics"])
    for topic, t in summary["topics"].items():
        assert 0 <= t["in_graph_s"] <= t["subscribed_s"] <= t["matched_s"] <= t["first_message_s"], (topic, t)
        assert abs(t["first_message_s"] - (firsts[topic] - summary["start_time_ns"]) * 1e-9) < 1e-6, topic
        assert t["first_message_s"] - t["in_graph_s"] < 2.0 or topic == "/diagnostics", (topic, t)


def test_message_definitions_match_an_independent_type_store():
    """The ros2msg text written for each recorded type parses (rosbags) into exactly the fields of rosbags' own
    Jazzy type store, nested types included."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from upu5dof_ros.recording.rosbag2 import message_definition
    jazzy = get_typestore(Stores.ROS2_JAZZY)
    for typ in [*DEMO_TOPICS.values(), "rosgraph_msgs/msg/Clock", "visualization_msgs/msg/MarkerArray"]:
        encoding, text = message_definition(typ)
        types = get_types_from_msg(text, typ)
        assert encoding == "ros2msg" and typ in types and len(types) >= 2
        assert {k: v[1] for k, v in types.items()} == {k: jazzy.fielddefs[k][1] for k in types}, typ


def test_signals_stop_the_recorder_with_a_complete_file(bags):
    """SIGTERM and SIGINT: exit 0, "stopped by ...", and a file with its summary that both libraries read; the
    recorder started before the demo subscribed its topics when they appeared."""
    for name, sig in (("term", "SIGTERM"), ("early", "SIGINT")):
        assert bags["codes"][name] == 0, bags["out"][name]
        assert f"stopped by {sig}" in bags["out"][name] and "Traceback" not in bags["out"][name]
        with open(bags["paths"][name], "rb") as f:
            s = make_reader(f).get_summary()
        data, _ = read_with_rosbags(bags["paths"][name])
        assert s is not None and s.statistics.message_count == sum(len(v) for v in data.values())
        # a stream was recorded (not a count of it: actuator/command is received only once discovery has matched
        # its publisher, seconds late on a loaded machine; the per-target check is test (a)'s)
        assert len(data["/actuator/command"]) >= 20
    early, _ = read_with_rosbags(bags["paths"]["early"])
    assert set(early) == {"/actuator/command", "/platform/pose"}
    assert re.search(r"recording /actuator/command", bags["out"]["early"])


def test_replayed_setpoints_give_the_recorded_poses(bags):
    """(b) The recorded actuator/setpoint messages (the demo forward node's joint_states), published as recorded
    bytes, one at a time, onto a fresh forward node's joint_states, give the recorded platform/pose for the same
    stamps to 1e-9."""
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from ros_harness import Harness
    from sensor_msgs.msg import JointState

    from upu5dof_ros.nodes.forward.node import ForwardNode
    data, _ = read_with_rosbags(bags["paths"]["timed"], {"/actuator/setpoint", "/platform/pose"})
    recorded = {stamp_ns(m): m.pose for _, _, m in data["/platform/pose"]}
    setpoints = data["/actuator/setpoint"]
    rclpy.init()
    try:
        h = Harness(ForwardNode())
        try:
            poses = h.collect(PoseStamped, "platform/pose")
            assert h.spin_until(lambda: h.client.count_publishers("/platform/pose") >= 1, 5.0)
            pub = h.publisher(JointState, "joint_states")
            compared = 0
            for _, raw, sent in setpoints:
                before = len(poses)
                pub.publish(raw)                        # the recorded bytes, as they were received
                got = h.wait_new(poses, before, timeout=5.0)[-1]
                assert stamp_ns(got) == stamp_ns(sent)
                want = recorded.get(stamp_ns(sent))
                if want is None:
                    continue
                p, o = got.pose.position, got.pose.orientation
                np.testing.assert_allclose([p.x, p.y, p.z], [want.position.x, want.position.y, want.position.z],
                                           rtol=0, atol=1e-9)
                np.testing.assert_allclose([o.x, o.y, o.z, o.w], [want.orientation.x, want.orientation.y,
                                                                  want.orientation.z, want.orientation.w],
                                           rtol=0, atol=1e-9)
                compared += 1
        finally:
            h.close()
    finally:
        rclpy.shutdown()
    # the recorder meets each node's participant when DDS discovery does (the forward node's can come a second or
    # two after the inverse node's on a loaded machine): the stamps in common are compared, every one of them
    assert compared >= 50 and compared == len(set(recorded) & {stamp_ns(m) for _, _, m in setpoints}), compared


def test_subscription_qos_connects_to_every_publisher():
    from types import SimpleNamespace as NS

    from rclpy.qos import DurabilityPolicy as D
    from rclpy.qos import ReliabilityPolicy as R

    from upu5dof_ros.recording.recorder import subscription_qos

    def pubs(*kinds):
        return [NS(qos_profile=NS(reliability=r, durability=d)) for r, d in kinds]
    assert subscription_qos(pubs((R.RELIABLE, D.VOLATILE))) == (R.RELIABLE, D.VOLATILE)
    assert subscription_qos(pubs((R.RELIABLE, D.VOLATILE), (R.BEST_EFFORT, D.VOLATILE)))[0] == R.BEST_EFFORT
    assert subscription_qos(pubs((R.RELIABLE, D.TRANSIENT_LOCAL))) == (R.RELIABLE, D.TRANSIENT_LOCAL)
    assert subscription_qos(pubs((R.RELIABLE, D.TRANSIENT_LOCAL), (R.RELIABLE, D.VOLATILE)))[1] == D.VOLATILE


def test_in_process_recording_of_a_best_effort_topic_that_appears_later(capsys, tmp_path):
    """`upu5dof record` called in this process (a context of its own: the default one stays usable) picks up a topic
    that appears a second after it started, subscribes best effort to a best-effort publisher, and puts the signal
    handlers back."""
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    handlers = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    rclpy.init()
    node = rclpy.create_node("late_publisher")
    stop, sent = threading.Event(), []

    def publish_later():
        time.sleep(1.0)
        pub = node.create_publisher(JointState, "/late/joint_states",
                                    QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
        msg = JointState(name=["r1"], position=[0.0])
        while not stop.is_set():
            msg.header.stamp.nanosec = len(sent)
            pub.publish(msg)
            sent.append(time.monotonic())
            time.sleep(0.005)
    worker = threading.Thread(target=publish_later)
    worker.start()
    try:
        code, out, err = upu5dof(capsys, "record", "--topics", "late/joint_states", "--duration", "4", "--out",
                                 tmp_path / "late.mcap")
    finally:
        stop.set()
        worker.join(5)
        node.destroy_node()
        rclpy.shutdown()
    assert code == 0, err
    assert "recording /late/joint_states [sensor_msgs/msg/JointState, best_effort, volatile]" in out
    data, conns = read_with_rosbags(tmp_path / "late.mcap")
    assert [q.reliability.name for q in conns["/late/joint_states"].ext.offered_qos_profiles] == ["BEST_EFFORT"]
    stamps = [m.header.stamp.nanosec for _, _, m in data["/late/joint_states"]]
    assert len(stamps) >= 100 and np.all(np.diff(stamps) > 0)
    assert (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)) == handlers


def test_plot_writes_the_figures(bags, capsys, tmp_path):
    """(c) `upu5dof plot` on the demo recording writes the four PNGs and names them; on a recording of
    actuator/command alone it draws the efforts and skips the other figures with the reason (exit 0)."""
    code, out, err = upu5dof(capsys, "plot", bags["paths"]["timed"], "--out", tmp_path / "all")
    assert code == 0, err
    names = ["commands_vs_fk.png", "efforts.png", "tracking_error.png", "conditioning.png"]
    for n in names:
        f = tmp_path / "all" / n
        assert f"wrote {f}" in out and f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and f.stat().st_size > 10_000
    code, out, err = upu5dof(capsys, "plot", bags["paths"]["term"], "--out", tmp_path / "some", "--json")
    assert code == 0, err
    r = json.loads(out)
    assert r["figures"] == [str(tmp_path / "some" / "efforts.png")]
    assert set(r["skipped"]) == {"commands_vs_fk.png", "tracking_error.png", "conditioning.png", "following_error.png"}
    assert "no /platform/pose" in r["skipped"]["commands_vs_fk.png"]
    assert "no /joint_states" in r["skipped"]["following_error.png"]        # the demo has no measured joints
    assert "no /diagnostics" in r["skipped"]["conditioning.png"]


@pytest.mark.parametrize("args, match", [
    (["record", "--out", "/nonexistent-dir/run.mcap", "--duration", "1"], "cannot write /nonexistent-dir/run.mcap"),
    (["record", "--out", "{tmp}/run.mcap", "--duration", "0"], "must be a positive number of seconds"),
    (["record", "--out", "{tmp}/run.mcap", "--duration", "-2"], "must be a positive number of seconds"),
    (["record", "--out", "{tmp}/run.mcap", "--duration", "nan"], "must be a positive number of seconds"),
    (["record", "--out", "{tmp}/run.mcap", "--duration", "abc"], "not a number of seconds"),
    (["record", "--out", "{tmp}/run.mcap", "--bogus"], "unrecognized arguments: --bogus"),
    (["record", "--duration", "1"], "the following arguments are required: --out"),
    (["record", "--out", "{tmp}/run.txt"], "--out must name a .mcap file"),
    (["record", "--out", "{tmp}/old.mcap"], "exists already"),
    (["record", "--out", "{tmp}/run.mcap", "--topics", "bad topic!"], "not a valid topic name"),
    (["plot", "{tmp}/missing.mcap", "--out", "{tmp}/fig"], "no such file"),
    (["plot", "{tmp}/old.mcap", "--out", "{tmp}/fig"], "not an MCAP file"),
    (["plot", "{tmp}/old.mcap", "--out", "{tmp}/fig", "--bogus"], "unrecognized arguments: --bogus"),
])
def test_bad_input_exit_2_with_one_line(capsys, tmp_path, args, match):
    """(d) One line `upu5dof: error: ...` on stderr, exit status 2, no traceback, no file written."""
    (tmp_path / "old.mcap").write_text("not a bag")
    before = sorted(tmp_path.iterdir())
    code, out, err = upu5dof(capsys, *[a.format(tmp=tmp_path) for a in args])
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith("upu5dof: error: ") and match in err, err
    assert "Traceback" not in out + err and sorted(tmp_path.iterdir()) == before


@pytest.mark.parametrize("env, args, match", [
    ({}, ["--out", "/nonexistent-dir/run.mcap"], "cannot write /nonexistent-dir/run.mcap"),
    ({"ROS_DOMAIN_ID": "300"}, ["--out", "{tmp}/run.mcap", "--duration", "1"], "ROS_DOMAIN_ID 300 is out of range"),
], ids=["unwritable", "domain"])
def test_bad_input_in_a_process_has_no_traceback(tmp_path, env, args, match):
    """The same from a process of its own; a domain id that Fast DDS cannot use (it would end the process from inside
    node creation) is refused before, and the file opened for the recording is removed again."""
    r = subprocess.run([sys.executable, "-m", "upu5dof_ros.cli", "record", *[a.format(tmp=tmp_path) for a in args]],
                       cwd=ROOT, capture_output=True, text=True, timeout=60, env={**os.environ, **env})
    assert r.returncode == 2 and r.stderr.startswith("upu5dof: error: ") and match in r.stderr, r.stderr
    assert len(r.stderr.splitlines()) == 1 and "Traceback" not in r.stderr + r.stdout and not list(tmp_path.iterdir())
