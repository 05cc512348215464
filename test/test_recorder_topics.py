"""The recorder's topics: a topic whose publisher appears after the recording started is
subscribed when it shows in the graph, with the publisher's type, and recorded from its first message; the latched
/tf_static and robot_description (transient local, published once before the recording) are recorded; per topic,
when it showed in the graph, was subscribed, matched and gave its first message is returned, printed and stored in
the bag (MCAP metadata record and the rosbag2 folder's metadata.yaml). Real rclpy and DDS; every wait is bounded
and waits for a state.

tf2_msgs is not on PyPI, so /tf_static carries a stand-in type here (geometry_msgs/TransformStamped): the recorder
takes the type from the publisher, and the QoS path (transient local) is the one a TFMessage publisher gets."""
import json
import threading
import time

import pytest
import yaml

from upu5dof_ros.cli_record import print_record_table, summary
from upu5dof_ros.recording import DEFAULT_TOPICS, LATCHED_TOPICS
from upu5dof_ros.recording.recorder import METADATA_NAME, record

LATE = "/late/counter"
NEVER = "/never/published"
SENT = 50


def wait_until(cond, timeout):
    """Poll cond (cheap, no ROS spinning needed) until true or the deadline; its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if cond():
            return True
        time.sleep(0.02)
    return cond()


def test_defaults_show_the_robot_in_3d():
    """The defaults also record /tf, the latched /tf_static and robot_description, the nodes' markers (as
    upu5dof_launch remaps them) and /diagnostics; the measured joint_states and the commands as before."""
    assert {"/tf", "/tf_static", "/robot_description", "/markers", "/setpoint/markers", "/sim/markers",
            "/diagnostics", "/joint_states", "/actuator/command"} <= set(DEFAULT_TOPICS)
    assert set(LATCHED_TOPICS) == {"/tf_static", "/robot_description"}
    from upu5dof_ros.launch import SETPOINT_REMAPS, SIM_REMAPS
    assert "markers:=setpoint/markers" in SETPOINT_REMAPS and "markers:=sim/markers" in SIM_REMAPS


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A recording into a rosbag2 folder of a late publisher, two latched topics and a topic nobody publishes."""
    import rclpy
    from geometry_msgs.msg import TransformStamped
    from rclpy.duration import Duration
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from std_msgs.msg import String, UInt32
    out = tmp_path_factory.mktemp("rec") / "late_bag"
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    rclpy.init()
    node = rclpy.create_node("late_and_latched")
    stop, lines, box = threading.Event(), [], {}
    worker = None
    try:
        description = node.create_publisher(String, "/robot_description", latched)
        static = node.create_publisher(TransformStamped, "/tf_static", latched)
        description.publish(String(data="<robot name='upu5dof'/>"))
        tf = TransformStamped(child_frame_id="tool")
        tf.header.frame_id = "platform"
        tf.transform.translation.z = 0.25
        static.publish(tf)                                   # both sent before the recording starts

        def run():
            box["result"] = record(str(out), [LATE, "/robot_description", "/tf_static", NEVER], None, stop=stop,
                                   say=lines.append)
        worker = threading.Thread(target=run)
        worker.start()
        assert wait_until(lambda: sum(line.startswith(("recording /robot_description", "recording /tf_static"))
                                      for line in lines) == 2, 20), lines
        created = time.time_ns()                            # the late publisher: after the recording started
        late = node.create_publisher(UInt32, LATE, QoSProfile(depth=SENT, reliability=ReliabilityPolicy.RELIABLE))
        assert wait_until(lambda: late.get_subscription_count() >= 1, 20), lines
        for k in range(SENT):
            late.publish(UInt32(data=k))
        assert late.wait_for_all_acked(Duration(seconds=20))
    finally:
        stop.set()
        if worker is not None:
            worker.join(30)
        node.destroy_node()
        rclpy.shutdown()
    assert worker is not None and not worker.is_alive() and "result" in box, lines
    return {"out": out, "result": box["result"], "lines": lines, "created": created}


def read_back(folder):
    """{topic: [(log time, message)]} and the connections through rosbags alone (its reader of rosbag2 folders and
    types from the definitions in the file)."""
    from rosbags.highlevel import AnyReader
    out = {}
    with AnyReader([folder]) as reader:
        for c, t, raw in reader.messages():
            out.setdefault(c.topic, []).append((t, reader.deserialize(raw, c.msgtype)))
        return out, {c.topic: c for c in reader.connections}


def test_a_late_publisher_is_recorded_from_its_first_message(recording):
    r, lines = recording["result"], recording["lines"]
    data, conns = read_back(recording["out"])
    assert [m.data for _, m in data[LATE]] == list(range(SENT))            # every message, the first one first
    assert conns[LATE].msgtype == "std_msgs/msg/UInt32"                     # the publisher's type, from the graph
    assert "recording /late/counter [std_msgs/msg/UInt32, reliable, volatile]" in lines
    t = r.topics[LATE]
    created_s = (recording["created"] - r.start_time_ns) * 1e-9
    assert t["count"] == SENT
    assert created_s <= t["in_graph_s"] <= t["subscribed_s"] <= t["matched_s"] <= t["first_message_s"], t
    # the first message's time is the receive time of the first message in the file (the log time), from the start
    assert abs(t["first_message_s"] - (data[LATE][0][0] - r.start_time_ns) * 1e-9) < 1e-6
    assert r.missing == [NEVER] and NEVER not in r.topics and r.stopped_by == "stop"


def test_latched_topics_are_recorded(recording):
    r, lines = recording["result"], recording["lines"]
    data, conns = read_back(recording["out"])
    assert [m.data for _, m in data["/robot_description"]] == ["<robot name='upu5dof'/>"]
    assert [(m.child_frame_id, m.transform.translation.z) for _, m in data["/tf_static"]] == [("tool", 0.25)]
    for topic, typ in (("/robot_description", "std_msgs/msg/String"),
                       ("/tf_static", "geometry_msgs/msg/TransformStamped")):
        assert f"recording {topic} [{typ}, reliable, transient_local]" in lines
        assert [q.durability.name for q in conns[topic].ext.offered_qos_profiles] == ["TRANSIENT_LOCAL"]
        assert r.topics[topic]["count"] == 1 and r.topics[topic]["first_message_s"] >= r.topics[topic]["matched_s"]


def test_first_message_times_are_printed_and_stored(recording, capsys):
    """The summary table has each topic's matched and first-message times; the MCAP file holds them in its
    upu5dof_record metadata record, and the folder's metadata.yaml in custom_data."""
    from mcap.reader import make_reader
    r, folder = recording["result"], recording["out"]
    print_record_table(summary(r))
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.strip().startswith(LATE))
    assert row.split()[1:4] == [str(SENT), f"{r.topics[LATE]['matched_s']:.3f}",
                                f"{r.topics[LATE]['first_message_s']:.3f}"], out
    assert f"not published during the recording: {NEVER}" in out
    files = sorted(folder.glob("*.mcap"))
    assert [f.name for f in files] == ["late_bag_0.mcap"]
    with open(files[0], "rb") as f:
        records = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    stored = records[METADATA_NAME]
    assert json.loads(stored["topics"]) == json.loads(json.dumps(r.topics))
    assert int(stored["start_time_ns"]) == r.start_time_ns and stored["stopped_by"] == "stop"
    meta = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert json.loads(meta["custom_data"][f"{METADATA_NAME}.topics"]) == json.loads(stored["topics"])
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts == {LATE: SENT, "/robot_description": 1, "/tf_static": 1}
    assert yaml.safe_load(records["rosbag2"]["serialized_metadata"])["message_count"] == SENT + 2


@pytest.mark.parametrize("args, match", [
    (["--out", "{tmp}/run.v2"], "--out must name a .mcap file or a rosbag2 folder"),
    (["--out", "{tmp}/old_bag"], "old_bag exists already (give another --out, or --overwrite)"),
    (["--out", "{tmp}/other", "--overwrite"], "is a folder that is not a bag (it holds notes.txt): not replaced"),
    (["--out", "{tmp}/plain"], "plain exists already and is not a folder"),
    (["--out", "{tmp}/no/such/bag"], "cannot write"),
])
def test_bad_folder_outputs_exit_2_with_one_line(capsys, tmp_path, args, match):
    """A folder --out that cannot be a new bag: one line, exit 2, nothing written or removed."""
    from upu5dof_ros.cli import main
    (tmp_path / "old_bag").mkdir()
    (tmp_path / "old_bag" / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("keep me")
    (tmp_path / "plain").write_text("a file")
    before = sorted(tmp_path.rglob("*"))
    code = main(["record", *[a.format(tmp=tmp_path) for a in args], "--duration", "1"])
    out, err = capsys.readouterr()
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith("upu5dof: error: ") and match in err, err
    assert sorted(tmp_path.rglob("*")) == before and (tmp_path / "other" / "notes.txt").read_text() == "keep me"


def test_overwrite_replaces_an_old_bag_folder(capsys, tmp_path):
    """--overwrite on a bag folder: the old .mcap files and metadata.yaml go, a new bag of the recording is there."""
    from upu5dof_ros.cli import main
    old = tmp_path / "bag"
    old.mkdir()
    (old / "bag_0.mcap").write_bytes(b"old")
    (old / "bag_1.mcap").write_bytes(b"old")
    (old / "metadata.yaml").write_text("old")
    code = main(["record", "--out", str(old), "--overwrite", "--topics", "/nobody/publishes", "--duration", "0.3",
                 "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert json.loads(out)["never_published"] == ["/nobody/publishes"]
    assert sorted(p.name for p in old.iterdir()) == ["bag_0.mcap", "metadata.yaml"]
    meta = yaml.safe_load((old / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["message_count"] == 0 and meta["relative_file_paths"] == ["bag_0.mcap"]
