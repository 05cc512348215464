"""target/path (nav_msgs/Path) through DDS: the inverse node plans the path time-optimally in its worker process and
publishes the plan on actuator/command and controller/joint_trajectory (JTC's own check accepts it); streamed
set-points are served while it plans; a refused path is reported on /diagnostics with its reason."""
import time

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from helpers import GEOM, independent_actuators
from jtc_validation import JtcParams, validate_trajectory_msg
from nav_msgs.msg import Path
from rclpy.parameter import Parameter
from ros_harness import Harness
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from upu5dof_ros.config import load_settings
from upu5dof_ros.core.planning.path import spline_path
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.nodes.inverse.node import InverseNode
from upu5dof_ros.nodes.common.messages import fill_pose

WAYPOINTS = np.array([[0.15, 0.0, 0.2, 0.0, 1.1], [0.25, 0.05, 0.1, 0.05, 1.15], [0.1, -0.1, 0.3, 0.02, 1.12]])
NAMES = ["r1", "r2", "r3", "alpha", "lambda"]
POSITION_JTC = JtcParams(joints=NAMES)
TOL = 1e-3                                          # the factor 1 + 1e-3 on every limit
#: The streamed set-points' delay bound while a path is planned (docs/planning.md "In the inverse node: target/path").
STREAM_DELAY_S = 0.050


@pytest.fixture(scope="module")
def h():
    rclpy.init()
    node = InverseNode(parameter_overrides=[Parameter("controller.fields", value=["positions"])])
    harness = Harness(node)
    yield harness
    harness.close()
    rclpy.shutdown()


@pytest.fixture(autouse=True)
def fresh(h):
    h.call(Trigger, "/upu5dof_inverse/reset", Trigger.Request())
    yield


def pose(q, stamp=(0, 0)):
    ps = PoseStamped()
    ps.header.frame_id, ps.header.stamp = "base_link", Time(sec=stamp[0], nanosec=stamp[1])
    fill_pose(ps.pose, *q_to_position_quaternion(GEOM, q))
    return ps


def path_msg(qs):
    msg = Path()
    msg.header.frame_id = "base_link"
    msg.poses = [pose(q) for q in qs]
    return msg


def seconds(d):
    return d.sec + d.nanosec * 1e-9


def diagnostics_with(h, diags, start, text, level, timeout=60.0):
    def seen():
        return any(d.status and "upu5dof_inverse" in d.status[0].name and d.status[0].level == level
                   and text in d.status[0].message for d in diags[start:])
    return h.spin_until(seen, timeout)


def test_a_path_is_planned_within_the_drives_and_jtc_accepts_it(h):
    """The plan starts at the first pose (nothing commanded yet), ends at rest at the last, every point within the
    drives' limits (recomputed here by finite differences of the positions too), at plan.rate points per second,
    and JTC's own validation accepts the controller output."""
    settings = load_settings()
    ctrl = h.collect(JointTrajectory, "controller/joint_trajectory")
    cmds = h.collect(JointTrajectory, "actuator/command")
    nc, nk = len(ctrl), len(cmds)
    h.publish("target/path", path_msg(WAYPOINTS))
    assert h.spin_until(lambda: len(ctrl) > nc and any(len(c.points) > 1 for c in cmds[nk:]), 120.0), \
        "no plan published"
    out, cmd = ctrl[-1], next(c for c in cmds[nk:] if len(c.points) > 1)
    assert validate_trajectory_msg(out, POSITION_JTC, 0.0) is None
    assert list(out.joint_names) == NAMES and not out.points[0].velocities            # positions only, as asked
    t = np.array([seconds(p.time_from_start) for p in cmd.points])
    act = np.array([p.positions for p in cmd.points])
    vel = np.array([p.velocities for p in cmd.points])
    eff = np.array([p.effort for p in cmd.points])
    np.testing.assert_allclose(np.diff(t[:-1]), 1.0 / settings.plan_rate, atol=1e-9)  # k / rate, then T
    assert 0.0 < t[-1] - t[-2] <= 1.0 / settings.plan_rate + 1e-9
    ends = independent_actuators(GEOM, WAYPOINTS[[0, -1]])
    np.testing.assert_allclose(act[-1], ends[1], atol=1e-9)                 # at the last pose, at rest
    assert np.abs(vel[-1]).max() < 1e-6
    np.testing.assert_allclose(act[0], ends[0], atol=1e-3)                  # 1 ms after the first pose
    on_path = independent_actuators(GEOM, spline_path(WAYPOINTS).q(np.linspace(0.0, 2.0, 9)))
    for a in on_path:                                                       # the spline passes through them
        assert np.min(np.abs(act - a).max(axis=1)) < 5e-3
    lim = settings.actuator_limits
    assert np.all(np.abs(vel) <= lim.array("velocity") * (1 + TOL))
    assert np.all(np.abs(eff) <= lim.array("effort") * (1 + TOL))
    fd = np.diff(act, axis=0) / np.diff(t)[:, None]                         # mean rates between points
    assert np.all(np.abs(fd) <= lim.array("velocity") * (1 + TOL))
    assert np.max(np.abs(vel) / lim.array("velocity")) > 0.9                         # it is fast: some drive saturates


def test_streamed_set_points_are_served_while_a_path_is_planned(h):
    """The planner runs in a worker process: poses streamed while it works get their commands (publish to command
    received, through DDS both ways) between, not after; the path starts at the set-point commanded when it
    arrived (not at its own first pose)."""
    node = h.nodes[0]
    box = h.collect(JointTrajectory, "actuator/command")
    h.publish("target/pose", pose(WAYPOINTS[1], (7, 0)))     # the set-point before the path: its start
    assert h.spin_until(lambda: any(seconds(c.header.stamp) == 7 for c in box), 5.0)
    many = np.vstack([WAYPOINTS, WAYPOINTS[::-1][1:], WAYPOINTS[1:]])       # 7 waypoints: a longer solve
    h.publish("target/path", path_msg(many))
    assert h.spin_until(lambda: node.paths.busy, 5.0)
    delays, k = [], 0
    deadline = time.monotonic() + 60.0
    while node.paths.busy and time.monotonic() < deadline and k < 2000:
        k += 1
        stamp = (100 + k, 0)
        sent = time.monotonic()
        h.publish("target/pose", pose(WAYPOINTS[k % 3], stamp))
        assert h.spin_until(lambda: any(c.header.stamp.sec == stamp[0] for c in box[-5:]), 2.0)
        delays.append(time.monotonic() - sent)
        h.spin_for(0.005)
    assert len(delays) >= 5, f"the plan finished before the stream could be measured ({len(delays)} poses)"
    # The bound itself (worst case on a quiet machine) is measured in benchmarks/bench_path_stream.py: here, on a
    # machine that may be running other tests, the typical delay stays far below it.
    assert np.median(delays) <= STREAM_DELAY_S / 2, f"streamed set-points waited {np.median(delays) * 1e3:.1f} ms"
    assert h.spin_until(lambda: any(len(c.points) > 1 for c in box[-3:]), 60.0)
    planned = next(c for c in reversed(box) if len(c.points) > 1)
    np.testing.assert_allclose(planned.points[0].positions, independent_actuators(GEOM, WAYPOINTS[1]),
                               atol=1e-3)               # from the set-point commanded when the path arrived


def test_a_path_leaving_the_stroke_between_inside_waypoints_is_refused_on_diagnostics(h):
    w = np.array([[0.15, 0.0, 0.2, 0.0, 1.08], [0.15, 0.0, 0.2, 0.0, 1.19], [0.15, 0.0, 0.2, 0.0, 1.185],
                  [0.15, 0.0, 0.2, 0.0, 1.08]])
    cmds = h.collect(JointTrajectory, "actuator/command")
    diags = h.collect(DiagnosticArray, "/diagnostics")
    nk, nd = len(cmds), len(diags)
    h.publish("target/path", path_msg(w))
    assert diagnostics_with(h, diags, nd, "target/path: ", b"\x02")
    msg = next(d.status[0].message for d in diags[nd:] if d.status and d.status[0].level == b"\x02")
    assert "leg r" in msg and "outside" in msg and "s = 1." in msg, msg
    assert not any(len(c.points) > 1 for c in cmds[nk:])


@pytest.mark.parametrize("poses, match", [
    ([], "path has no poses"),
    ([WAYPOINTS[0]], "one pose at the current set-point is no motion"),
    ([WAYPOINTS[0], [0.15, 0.0, -0.62, 0.0, 1.1]], "path pose 1: unreachable"),
])
def test_bad_paths_are_rejected_with_the_reason(h, poses, match):
    diags = h.collect(DiagnosticArray, "/diagnostics")
    nd = len(diags)
    h.publish("target/path", path_msg(poses))
    assert diagnostics_with(h, diags, nd, match, b"\x02", 10.0), match


def test_a_path_in_another_frame_is_rejected(h):
    msg = path_msg(WAYPOINTS)
    msg.header.frame_id = "world"
    diags = h.collect(DiagnosticArray, "/diagnostics")
    nd = len(diags)
    h.publish("target/path", msg)
    assert diagnostics_with(h, diags, nd, "world", b"\x02", 10.0)
