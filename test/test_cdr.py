"""nodes.common.cdr against rclpy's own serialisation: seeded random messages read back and written out."""
import numpy as np
import pytest
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Transform, Twist
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint, MultiDOFJointTrajectory, \
    MultiDOFJointTrajectoryPoint

from upu5dof_ros.nodes.common.cdr import CdrError, JointTrajectoryWriter, MultiDofPlanReader

FIELDS = ("positions", "velocities", "accelerations", "effort")


def random_plan(rng, n):
    msg = MultiDOFJointTrajectory()
    msg.header.stamp = Time(sec=int(rng.integers(0, 2**31 - 1)), nanosec=int(rng.integers(0, 10**9)))
    msg.header.frame_id = "f" * int(rng.integers(0, 9))                # every alignment of what follows
    msg.joint_names = ["j" * int(rng.integers(1, 6)) for _ in range(int(rng.integers(0, 4)))]
    for _ in range(n):
        p = MultiDOFJointTrajectoryPoint(time_from_start=Duration(sec=int(rng.integers(0, 100)),
                                                                  nanosec=int(rng.integers(0, 10**9))))
        for _ in range(int(rng.integers(0, 3))):
            t = Transform()
            t.translation.x, t.translation.y, t.translation.z = rng.normal(size=3).tolist()
            t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w = rng.normal(size=4).tolist()
            p.transforms.append(t)
        for seq in (p.velocities, p.accelerations):
            for _ in range(int(rng.integers(0, 3))):
                tw = Twist()
                tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y, tw.angular.z = \
                    rng.normal(size=6).tolist()
                seq.append(tw)
        msg.points.append(p)
    return msg


def twist_values(t):
    return [t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z]


@pytest.mark.parametrize("seed", range(8))
def test_reader_matches_rclpy_messages(seed):
    rng = np.random.default_rng(seed)
    msg = random_plan(rng, int(rng.integers(1, 40)))
    reader = MultiDofPlanReader(serialize_message(msg))
    assert reader.stamp == (msg.header.stamp.sec, msg.header.stamp.nanosec)
    assert reader.frame_id == msg.header.frame_id and reader.joint_names == list(msg.joint_names)
    assert reader.count == len(msg.points)
    chunks = [reader.points(int(rng.integers(1, 7))) for _ in range(40)]
    k = 0
    for c in chunks:
        for i in range(len(c.times)):
            p = msg.points[k]
            assert c.has_transform[i] == bool(p.transforms)
            if p.transforms:
                t = p.transforms[0]
                np.testing.assert_array_equal(c.position[i], [t.translation.x, t.translation.y, t.translation.z])
                np.testing.assert_array_equal(c.quaternion[i], [t.rotation.x, t.rotation.y, t.rotation.z,
                                                                t.rotation.w])
            for has, rows, seq in ((c.has_twist, c.twist, p.velocities), (c.has_accel, c.accel, p.accelerations)):
                assert has[i] == bool(seq)
                if seq:
                    np.testing.assert_array_equal(rows[i], twist_values(seq[0]))
            assert c.stamps[i] == (p.time_from_start.sec, p.time_from_start.nanosec)
            k += 1
    assert k == len(msg.points) and reader.read == reader.count


@pytest.mark.parametrize("seed", range(8))
def test_writer_gives_rclpys_bytes(seed):
    rng = np.random.default_rng(100 + seed)
    fields = [f for f in FIELDS if rng.random() < 0.6] or ["positions"]
    n = int(rng.integers(1, 30))
    values = [rng.normal(size=(n, 5)) for _ in FIELDS]
    stamps = [(int(rng.integers(0, 1000)), int(rng.integers(0, 10**9))) for _ in range(n)]
    frame, names = "b" * int(rng.integers(0, 9)), ["r1", "r2", "r3", "alpha", "lambda"]
    header = (int(rng.integers(0, 2**31 - 1)), int(rng.integers(0, 10**9)))
    w = JointTrajectoryWriter(header, frame, names, n, fields)
    split = int(rng.integers(0, n + 1))                       # written in two chunks
    w.points([v[:split] for v in values], stamps[:split])
    w.points([v[split:] for v in values], stamps[split:])
    expected = JointTrajectory(joint_names=names)
    expected.header.stamp, expected.header.frame_id = Time(sec=header[0], nanosec=header[1]), frame
    for i in range(n):
        p = JointTrajectoryPoint(time_from_start=Duration(sec=stamps[i][0], nanosec=stamps[i][1]))
        for f, v in zip(FIELDS, values):
            if f in fields:
                setattr(p, f, v[i].tolist())
        expected.points.append(p)
    ours = w.bytes()
    assert deserialize_message(ours, JointTrajectory) == expected
    # the same layout as rclpy's: same content length (rclpy's padding bytes are uninitialised, so not compared)
    assert MultiDofPlanReader(ours).count == n and len(ours) <= len(serialize_message(expected))


@pytest.mark.parametrize("data, match", [
    (b"\x00\x00\x00\x00" + bytes(16), "not little-endian plain CDR"),
    (b"\x00\x01\x00\x00\x01\x00", "message ends early"),
])
def test_unreadable_bytes_refused(data, match):
    with pytest.raises(CdrError, match=match):
        MultiDofPlanReader(data)


def test_truncated_points_refused():
    msg = random_plan(np.random.default_rng(7), 5)
    msg.points[-1].transforms = [Transform()]
    data = serialize_message(msg)
    reader = MultiDofPlanReader(data[:len(data) // 2])
    with pytest.raises(CdrError, match="message ends early"):
        reader.points(5)


@pytest.mark.parametrize("seed", range(6))
def test_streamed_writers_give_rclpys_messages(seed):
    """actuator/command (CommandWriter) and platform/pose (PoseStampedWriter) bytes read back by rclpy as the
    messages they stand for; and read_pose_stamped / read_joint_state read rclpy's bytes."""
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState

    from upu5dof_ros.nodes.common.cdr import CommandWriter, PoseStampedWriter, read_joint_state, read_pose_stamped
    rng = np.random.default_rng(300 + seed)
    frame = "f" * int(rng.integers(0, 12))
    names = [f"j{k}" * int(rng.integers(1, 4)) for k in range(5)]
    stamp = (int(rng.integers(0, 2**31 - 1)), int(rng.integers(0, 10**9)))
    values = rng.normal(size=20)
    cmd = deserialize_message(CommandWriter(frame, names).write(stamp, values.tolist()), JointTrajectory)
    assert cmd.header.frame_id == frame and list(cmd.joint_names) == names
    assert (cmd.header.stamp.sec, cmd.header.stamp.nanosec) == stamp and len(cmd.points) == 1
    p = cmd.points[0]
    np.testing.assert_array_equal(np.concatenate([p.positions, p.velocities, p.accelerations, p.effort]), values)
    assert (p.time_from_start.sec, p.time_from_start.nanosec) == (0, 0)
    pos, quat = rng.normal(size=3), rng.normal(size=4)
    pose = deserialize_message(PoseStampedWriter(frame).write(stamp, pos.tolist(), quat.tolist()), PoseStamped)
    assert pose.header.frame_id == frame and (pose.header.stamp.sec, pose.header.stamp.nanosec) == stamp
    o = pose.pose.orientation
    np.testing.assert_array_equal([pose.pose.position.x, pose.pose.position.y, pose.pose.position.z], pos)
    np.testing.assert_array_equal([o.x, o.y, o.z, o.w], quat)
    assert read_pose_stamped(serialize_message(pose)) == (stamp, frame, tuple(pos), tuple(quat))
    js = JointState(name=names, position=rng.normal(size=5).tolist(), velocity=rng.normal(size=5).tolist()
                    if seed % 2 else [], effort=rng.normal(size=int(rng.integers(0, 6))).tolist())
    js.header.stamp, js.header.frame_id = Time(sec=stamp[0], nanosec=stamp[1]), frame
    got = read_joint_state(serialize_message(js))
    assert got.stamp == stamp and got.frame_id == frame and got.name == tuple(names)
    for field in ("position", "velocity", "effort"):
        np.testing.assert_array_equal(getattr(got, field), np.array(getattr(js, field), dtype=float))


@pytest.mark.parametrize("data", [b"\x00\x00\x00\x00" + bytes(40), b"\x00\x01\x00\x00" + bytes(8),
                                  b"\x00\x01\x00\x00" + bytes(8) + b"\x05\x00\x00\x00ab"])
def test_streamed_readers_refuse_bad_bytes(data):
    from upu5dof_ros.nodes.common.cdr import read_joint_state, read_pose_stamped
    with pytest.raises(CdrError):
        read_pose_stamped(data)
    with pytest.raises(CdrError):
        read_joint_state(data)


def test_joint_state_names_are_decoded_once_whatever_the_padding_holds():
    """Regression: the names' cache was keyed on their section's bytes with the alignment padding between the
    strings, which a serialiser need not zero: rclpy's bytes missed the cache on every other message of a stream
    (the forward node decoded five names per message). Same names, any padding: one decode, the same tuple."""
    from upu5dof_ros.nodes.common import cdr
    names = ["r1", "r2", "r3", "alpha", "lambda"]              # lengths 3, 3, 3, 6, 7 with NUL: padding after each
    base = bytearray(serialize_message(JointState(name=names, position=[1.0, 1.1, 1.2, 0.1, 0.2])))
    (n,) = np.frombuffer(bytes(base[12:16]), "<u4")
    at, pads = 16 + int(n), []
    at += (-(at - 4)) % 4
    at += 4
    for name in names:                                         # where the padding bytes sit
        at += 4 + len(name) + 1
        pads += list(range(at, at + (-(at - 4)) % 4))
        at += (-(at - 4)) % 4
    assert pads, "these names leave padding between them"
    cdr._names.cache_clear()
    rng = np.random.default_rng(7)
    for _ in range(20):
        data = bytearray(base)
        for i in pads:
            data[i] = int(rng.integers(0, 256))
        got = cdr.read_joint_state(bytes(data))
        assert got.name == tuple(names)
        np.testing.assert_array_equal(got.position, [1.0, 1.1, 1.2, 0.1, 0.2])
    assert cdr._names.cache_info().misses == 1
