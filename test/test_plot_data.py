"""`upu5dof plot` on rosbag2 folders, and the data it plots: a run of commanded (actuator/command)
and measured (joint_states) actuators written as a rosbag2 folder twice, by our writer (rclpy's serialiser) and by
the independent rosbags library (its own serialiser and MCAP writer), read back by plot into arrays that are
checked against values computed here from the messages: commanded against measured positions, the following error
(commanded - measured, the commanded interpolated by hand to the measured stamps), efforts in kN and kN m.
No DDS: messages are serialised, not sent."""
import json

import numpy as np
import pytest
import yaml

from upu5dof_ros.cli import main
from upu5dof_ros.config import load_settings

NAMES = ("r1", "r2", "r3", "alpha", "lambda")
#: The measured joint_states name their joints in another order than joint_names (plot reorders by name).
MEASURED_ORDER = (3, 0, 4, 2, 1)
T0 = 1_700_000_000_123_456_789                       # ns: the first command's stamp
COMMAND_PERIOD, MEASURED_PERIOD, MEASURED_OFFSET = 10_000_000, 4_000_000, 3_000_000


def make_run(seed=7, n_command=60, n_measured=140):
    """Stamps (ns) and values of the commanded and measured actuators (SI: m, rad, N, N m), seeded."""
    rng = np.random.default_rng(seed)
    tc = T0 + COMMAND_PERIOD * np.arange(n_command)
    tm = T0 + MEASURED_OFFSET + MEASURED_PERIOD * np.arange(n_measured)    # the last ones after the commands
    base = np.array([1.1, 1.15, 1.2, 0.1, -0.05])
    pc = base + 0.01 * np.cumsum(rng.normal(size=(n_command, 5)), axis=0)
    pm = base + 0.01 * rng.normal(size=(n_measured, 5))
    ec = rng.uniform(-2e5, 2e5, size=(n_command, 5))
    em = rng.uniform(-2e6, 2e6, size=(n_measured, 5))
    return {"tc": tc, "pc": pc, "ec": ec, "tm": tm, "pm": pm, "em": em}


def expected_error(run):
    """commanded - measured at each measured stamp inside the commanded span, linear between the two commands that
    bracket it (found by walking the commands, not by the code under test)."""
    tc, pc, out_t, out_e = run["tc"], run["pc"], [], []
    k = 0
    for t, m in zip(run["tm"], run["pm"]):
        if t < tc[0] or t > tc[-1]:
            continue
        while k + 1 < len(tc) and tc[k + 1] < t:
            k += 1
        if t == tc[k]:
            ref = pc[k]
        else:
            w = (t - tc[k]) / (tc[k + 1] - tc[k])
            ref = (1 - w) * pc[k] + w * pc[k + 1]
        out_t.append(t)
        out_e.append(ref - m)
    return (np.array(out_t) - T0) * 1e-9, np.array(out_e)


def stamp(ns):
    return int(ns) // 1_000_000_000, int(ns) % 1_000_000_000


def write_with_our_writer(path, run, measured_names=None):
    from builtin_interfaces.msg import Duration, Time
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Header
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    from upu5dof_ros.recording.bag import BagWriter
    with BagWriter(path) as w:
        cmd = w.add_topic("/actuator/command", "trajectory_msgs/msg/JointTrajectory")
        js = w.add_topic("/joint_states", "sensor_msgs/msg/JointState")
        for t, p, e in zip(run["tc"], run["pc"], run["ec"]):
            sec, nsec = stamp(t)
            msg = JointTrajectory(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id="base_link"),
                                  joint_names=list(NAMES), points=[JointTrajectoryPoint(
                                      positions=p.tolist(), effort=e.tolist(), time_from_start=Duration())])
            w.write(cmd, int(t) + 500_000, serialize_message(msg))
        for t, p, e in zip(run["tm"], run["pm"], run["em"]):
            sec, nsec = stamp(t)
            names = measured_names or [NAMES[i] for i in MEASURED_ORDER]
            msg = JointState(header=Header(stamp=Time(sec=sec, nanosec=nsec)), name=names,
                             position=p[list(MEASURED_ORDER)].tolist(), velocity=[0.0] * 5,
                             effort=e[list(MEASURED_ORDER)].tolist())
            w.write(js, int(t) + 200_000, serialize_message(msg))
    return path


def write_with_rosbags(path, run):
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    T = ts.types
    Time, Duration = T["builtin_interfaces/msg/Time"], T["builtin_interfaces/msg/Duration"]
    Header = T["std_msgs/msg/Header"]
    Traj, Point = T["trajectory_msgs/msg/JointTrajectory"], T["trajectory_msgs/msg/JointTrajectoryPoint"]
    JointState = T["sensor_msgs/msg/JointState"]
    empty = np.zeros(0)
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        cmd = w.add_connection("/actuator/command", Traj.__msgtype__, typestore=ts)
        js = w.add_connection("/joint_states", JointState.__msgtype__, typestore=ts)
        for t, p, e in zip(run["tc"], run["pc"], run["ec"]):
            msg = Traj(header=Header(stamp=Time(*stamp(t)), frame_id="base_link"), joint_names=list(NAMES),
                       points=[Point(positions=p.copy(), velocities=empty, accelerations=empty, effort=e.copy(),
                                     time_from_start=Duration(0, 0))])
            w.write(cmd, int(t) + 500_000, ts.serialize_cdr(msg, Traj.__msgtype__))
        for t, p, e in zip(run["tm"], run["pm"], run["em"]):
            msg = JointState(header=Header(stamp=Time(*stamp(t)), frame_id=""),
                             name=[NAMES[i] for i in MEASURED_ORDER], position=p[list(MEASURED_ORDER)].copy(),
                             velocity=np.zeros(5), effort=e[list(MEASURED_ORDER)].copy())
            w.write(js, int(t) + 200_000, ts.serialize_cdr(msg, JointState.__msgtype__))
    return path


@pytest.fixture(scope="module")
def run():
    return make_run()


@pytest.fixture(scope="module", params=["ours", "rosbags"])
def folder(request, run, tmp_path_factory):
    path = tmp_path_factory.mktemp(request.param) / "bag"
    writer = write_with_our_writer if request.param == "ours" else write_with_rosbags
    return writer(path, run)


def test_a_rosbag2_folder_is_a_bag(folder):
    """The folder holds metadata.yaml (rosbag2 version 9, storage mcap) naming its one .mcap file."""
    meta = yaml.safe_load((folder / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    assert [p.name for p in folder.glob("*.mcap")] == meta["relative_file_paths"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts == {"/actuator/command": 60, "/joint_states": 140} and meta["message_count"] == 200


def test_plot_data_commanded_against_measured(folder, run):
    """read_run + actuator_data: the commanded and measured positions as sent (measured reordered by name), the
    efforts in kN (legs) and kN m (angles), and the following error computed here by hand, to 1e-12."""
    from upu5dof_ros.recording.run import EFFORT_UNITS, actuator_data, read_run
    settings = load_settings()
    r = read_run(folder, settings)
    t0 = r.t0()
    assert t0 == T0 and r.command_topic == "/actuator/command"
    d = actuator_data(r, t0, settings.joint_names)
    assert d.names == NAMES and EFFORT_UNITS == ("kN", "kN", "kN", "kN m", "kN m")
    np.testing.assert_allclose(d.t_command, (run["tc"] - T0) * 1e-9, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(d.command_position, run["pc"])
    np.testing.assert_allclose(d.t_measured, (run["tm"] - T0) * 1e-9, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(d.measured_position, run["pm"])
    np.testing.assert_allclose(d.command_effort, run["ec"] / 1000.0, rtol=1e-15, atol=0)
    np.testing.assert_allclose(d.measured_effort, run["em"] / 1000.0, rtol=1e-15, atol=0)
    te, err = expected_error(run)
    assert len(te) == np.sum(run["tm"] <= run["tc"][-1]) >= 100     # every measured stamp within the commands
    np.testing.assert_allclose(d.t_error, te, rtol=0, atol=1e-12)
    np.testing.assert_allclose(d.following_error, err, rtol=0, atol=1e-12)


def test_plot_reads_a_folder(folder, capsys, tmp_path):
    """`upu5dof plot BAGDIR`: exit 0, efforts.png and following_error.png written; the figures that need FK,
    targets or diagnostics are skipped with the reason."""
    code = main(["plot", str(folder), "--out", str(tmp_path / "fig"), "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    r = json.loads(out)
    assert r["figures"] == [str(tmp_path / "fig" / n) for n in ("efforts.png", "following_error.png")]
    for f in r["figures"]:
        with open(f, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    assert set(r["skipped"]) == {"commands_vs_fk.png", "tracking_error.png", "conditioning.png"}
    assert r["messages"] == {"/actuator/command": 60, "/joint_states": 140}


def test_a_split_folder_reads_as_one_bag(run, tmp_path):
    """A folder whose metadata.yaml (written here by hand) names two .mcap files: the messages of both, merged in
    log-time order, counts summed."""
    from upu5dof_ros.recording.bag import open_bag
    from upu5dof_ros.recording.run import actuator_data, read_run
    half = {k: v[: len(v) // 2] for k, v in run.items()}
    rest = {k: v[len(v) // 2:] for k, v in run.items()}
    folder = tmp_path / "split"
    folder.mkdir()
    write_with_our_writer(folder / "split_0.mcap", half)
    write_with_our_writer(folder / "split_1.mcap", rest)
    (folder / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": {
        "version": 9, "storage_identifier": "mcap", "relative_file_paths": ["split_0.mcap", "split_1.mcap"],
        "compression_mode": "", "compression_format": ""}}))
    with open_bag(folder) as bag:
        assert {n: t.count for n, t in bag.topics().items()} == {"/actuator/command": 60, "/joint_states": 140}
        times = [m.log_time for m in bag.messages(decode=False)]
    assert len(times) == 200 and times == sorted(times)
    settings = load_settings()
    r = read_run(folder, settings)
    d = actuator_data(r, r.t0(), settings.joint_names)
    np.testing.assert_array_equal(d.command_position, run["pc"])
    np.testing.assert_allclose(d.following_error, expected_error(run)[1], rtol=0, atol=1e-12)


def test_a_plan_replaces_the_commands_from_its_start():
    """A trajectory of several points (a plan) replaces the commanded samples at and after its stamp; single-point
    streams append; samples of equal time: the last one is the commanded one."""
    from upu5dof_ros.recording.run import Series, following_error
    s = Series()
    for k in range(10):
        s.add(k * 10, [float(k)] * 5)
    s.cut_from(55)
    assert s.t == [0, 10, 20, 30, 40, 50]
    t, e = following_error([0.0, 1.0, 1.0, 2.0], np.array([[0.0] * 5, [1.0] * 5, [3.0] * 5, [5.0] * 5]),
                           [0.5, 1.0, 1.5, 2.5], np.zeros((4, 5)))
    np.testing.assert_allclose(t, [0.5, 1.0, 1.5])
    np.testing.assert_allclose(e[:, 0], [1.5, 3.0, 4.0])


@pytest.mark.parametrize("setup, match", [
    ("sqlite", "sqlite3-storage bag: only MCAP is read"),
    ("compressed", "decompress it first"),
    ("missing", "listed in"),
    ("empty", "not a rosbag2 folder"),
    ("nothing", "no such file or folder"),
])
def test_bad_folders_exit_2_with_one_line(capsys, tmp_path, setup, match):
    folder = tmp_path / "bag"
    if setup != "nothing":
        folder.mkdir()
    info = {"version": 9, "storage_identifier": "mcap", "relative_file_paths": ["bag_0.mcap"]}
    if setup == "sqlite":
        info.update(storage_identifier="sqlite3", relative_file_paths=["bag_0.db3"])
    if setup == "compressed":
        info.update(compression_mode="file", compression_format="zstd")
    if setup in ("sqlite", "compressed", "missing"):
        (folder / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}))
    code = main(["plot", str(folder), "--out", str(tmp_path / "fig")])
    out, err = capsys.readouterr()
    assert code == 2 and len(err.splitlines()) == 1 and err.startswith("upu5dof: error: ") and match in err, err
    assert not (tmp_path / "fig").exists()


def test_measured_joints_named_otherwise_are_not_used(run, tmp_path):
    """joint_states that name other joints than joint_names (a machine with its own names) are not taken as the
    measured actuators by position: a note says why, and following_error.png is skipped."""
    from upu5dof_ros.recording.plots import plot_bag
    path = write_with_our_writer(tmp_path / "other.mcap", run, measured_names=list("abcde"))
    r = plot_bag(path, tmp_path / "fig", load_settings())
    assert r["skipped"]["following_error.png"] == "no /joint_states messages in other.mcap (the measured positions)"
    assert any("not every one of joint_names" in n for n in r["notes"]), r["notes"]
    assert str(tmp_path / "fig" / "efforts.png") in r["figures"]            # the commanded efforts all the same
