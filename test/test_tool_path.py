"""target/tool_path (nav_msgs/Path) through DDS: each pose's position a tool tip and its z axis the tool
axis, in the part frame `workpiece` or base_link. The tips and axes are chosen here; their q come from a numeric
solve written here (least squares on a forward model of the tip and axis built from the paper's R = Rz Rx Ry and
Eq. 4c, sharing no code with the node's closed-form tool IK). The node plans the path in its worker and publishes
it on actuator/command and controller/joint_trajectory (JTC's own validation accepts it); streamed set-points are
served while it plans; every refusal is on /diagnostics with its reason and the pose index, and nothing goes out."""
import time

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from helpers import GEOM, independent_actuators
from jtc_validation import JtcParams, validate_trajectory_msg
from nav_msgs.msg import Path
from rclpy.parameter import Parameter
from scipy.optimize import least_squares
from trajectory_msgs.msg import JointTrajectory

from upu5dof_ros.config import load_settings
from upu5dof_ros.nodes.common.messages import fill_pose

from inverse_harness import HOME, fresh, h, pose_msg, set_params  # noqa: F401 (fixtures)

SETTINGS = load_settings()
OFFSET, AXIS = np.array(SETTINGS.bodies.tool.offset), np.array(SETTINGS.bodies.tool.axis)
NAMES = ["r1", "r2", "r3", "alpha", "lambda"]
POSITION_JTC = JtcParams(joints=NAMES)
TOL = 1e-3                                          # 1 + TOL on every limit, as test_path_node.py
STREAM_DELAY_S = 0.050                              # the streamed set-points' delay bound while a path is planned
ERROR = b"\x02"


def unit(v):
    v = np.asarray(v, dtype=float)
    return v / np.linalg.norm(v)


#: The chosen tool path in the part frame: tips (m) and unit tool axes (tip -> spindle).
TIPS = np.array([[0.10, 0.00, 0.00], [0.14, -0.04, -0.04], [0.08, -0.03, -0.01]])
AXES = np.array([unit([-0.20, 0.03, 0.98]), unit([-0.10, -0.02, 0.99]), unit([-0.28, 0.12, 0.95])])
SPINS = (0.0, 0.7, -2.0)                            # turns about the tool axis: free (only the axis is used)


def rot(axis, angle):
    """Rodrigues' rotation matrix."""
    k = unit(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def quat_matrix(x, y, z, w):
    """The rotation of a unit quaternion, as a turn by 2 acos(w) about (x, y, z)."""
    s = np.linalg.norm([x, y, z])
    return np.eye(3) if s < 1e-15 else rot([x, y, z], 2 * np.arctan2(s, w))


PART_R = quat_matrix(*SETTINGS.bodies.workpiece.orientation)
PART_T = np.array(SETTINGS.bodies.workpiece.position)


def to_base(tip, axis):
    return PART_R @ tip + PART_T, PART_R @ axis


def quat_with_z(n, spin=0.0):
    """A unit quaternion xyzw whose rotation takes e_z to n, turned by `spin` about its z axis first."""
    z = np.array([0.0, 0.0, 1.0])
    k = np.cross(z, n)
    angle = np.arctan2(np.linalg.norm(k), z @ n)
    k = unit(k) if np.linalg.norm(k) > 1e-15 else np.array([1.0, 0.0, 0.0])
    a = np.r_[k * np.sin(angle / 2), np.cos(angle / 2)]
    b = np.array([0.0, 0.0, np.sin(spin / 2), np.cos(spin / 2)])
    (x1, y1, z1, w1), (x2, y2, z2, w2) = a, b                     # a * b (Hamilton product)
    return np.array([w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2, w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2, w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2])


def tool_fk(q):
    """(tip, axis) in the base frame: R = Rz(alpha) Rx(beta) Ry(lambda), o = ((E - Yo) tan alpha, Yo, Zo)."""
    a, b, c, yo, zo = q
    R = rot([0, 0, 1], a) @ rot([1, 0, 0], b) @ rot([0, 1, 0], c)
    o = np.array([(GEOM.E - yo) * np.tan(a), yo, zo])
    return o + R @ OFFSET, R @ AXIS


def solve_q(tip, axis, guess=HOME):
    """q putting the tip at `tip` with the axis `axis` (base frame), by least squares on tool_fk."""
    res = least_squares(lambda q: np.subtract(tool_fk(q), (tip, axis)).ravel(), guess, xtol=1e-15, ftol=1e-15,
                        gtol=1e-15)
    assert np.abs(res.fun).max() < 1e-12, res.fun
    return res.x


def stamped(position, quat, frame):
    ps = PoseStamped()
    ps.header.frame_id = frame
    fill_pose(ps.pose, np.asarray(position, dtype=float), np.asarray(quat, dtype=float))
    return ps


def tool_path_msg(tips=TIPS, axes=AXES, frame="workpiece", frames=None, quats=None):
    msg = Path()
    msg.header.frame_id = frame
    for k, (p, n) in enumerate(zip(tips, axes)):
        quat = quat_with_z(unit(n), SPINS[k % 3]) if quats is None else quats[k]
        msg.poses.append(stamped(p, quat, "" if frames is None else frames[k]))
    return msg


def seconds(d):
    return d.sec + d.nanosec * 1e-9


def planned(h, send, timeout=120.0):
    """Send a tool path (send()) and return the (actuator/command, controller/joint_trajectory) plans it gave."""
    ctrl, cmds = h.collect(JointTrajectory, "controller/joint_trajectory"), h.collect(JointTrajectory,
                                                                                        "actuator/command")
    nc, nk = len(ctrl), len(cmds)
    send()
    assert h.spin_until(lambda: any(len(c.points) > 1 for c in ctrl[nc:])
                        and any(len(c.points) > 1 for c in cmds[nk:]), timeout), "no plan published"
    return (next(c for c in cmds[nk:] if len(c.points) > 1), next(c for c in ctrl[nc:] if len(c.points) > 1))


def refused(h, msg, match, timeout=60.0):
    """Publish a bad tool path: ERROR diagnostics with `match`, and no plan on actuator/command."""
    cmds, diags = h.collect(JointTrajectory, "actuator/command"), h.collect(DiagnosticArray, "/diagnostics")
    nk, nd = len(cmds), len(diags)
    h.publish("target/tool_path", msg)

    def seen():
        return any(d.status and "upu5dof_inverse" in d.status[0].name and d.status[0].level == ERROR
                   and match in d.status[0].message for d in diags[nd:])
    assert h.spin_until(seen, timeout), f"no ERROR diagnostics containing {match!r}"
    h.spin_for(0.2)
    assert not any(len(c.points) > 1 for c in cmds[nk:])
    return next(d.status[0].message for d in diags[nd:] if d.status and d.status[0].level == ERROR
                and match in d.status[0].message)


def part_and_base_frames():
    """The chosen path, all in the part frame; and the same path in base_link but for pose 1 (part frame)."""
    base = [to_base(p, n) for p, n in zip(TIPS, AXES)]
    tips = np.array([TIPS[k] if k == 1 else base[k][0] for k in range(3)])
    axes = np.array([AXES[k] if k == 1 else base[k][1] for k in range(3)])
    return [("workpiece", tool_path_msg()),
            ("base_link", tool_path_msg(tips, axes, frame="", frames=["base_link", "workpiece", "base_link"]))]


@pytest.mark.parametrize("frame, msg", part_and_base_frames(), ids=["part frame", "base frame"])
def test_a_tool_path_is_planned_to_its_tips_and_axes_and_jtc_accepts_it(h, frame, msg):
    """The plan starts at the first pose (nothing commanded yet), passes the middle one and ends at rest at the last,
    each at the actuators of the independently solved q; every point within the drives, at plan.rate, and JTC's own
    validation accepts the controller output."""
    q = np.array([solve_q(*to_base(p, n)) for p, n in zip(TIPS, AXES)])
    for k in range(3):                                     # the solve's own check: the tip and axis asked for
        np.testing.assert_allclose(np.concatenate(tool_fk(q[k])), np.concatenate(to_base(TIPS[k], AXES[k])),
                                   atol=1e-12)
    cmd, out = planned(h, lambda: h.publish("target/tool_path", msg))
    assert validate_trajectory_msg(out, POSITION_JTC, 0.0) is None
    assert list(out.joint_names) == NAMES and not out.points[0].velocities            # positions only, as asked
    t = np.array([seconds(p.time_from_start) for p in cmd.points])
    act = np.array([p.positions for p in cmd.points])
    vel = np.array([p.velocities for p in cmd.points])
    eff = np.array([p.effort for p in cmd.points])
    np.testing.assert_allclose(np.diff(t[:-1]), 1.0 / SETTINGS.plan_rate, atol=1e-9)  # k / rate, then T
    assert 0.0 < t[-1] - t[-2] <= 1.0 / SETTINGS.plan_rate + 1e-9
    expected = independent_actuators(GEOM, q)
    np.testing.assert_allclose(act[-1], expected[-1], atol=1e-9)           # at the last tip and axis, at rest
    assert np.abs(vel[-1]).max() < 1e-6
    np.testing.assert_allclose(act[0], expected[0], atol=1e-3)             # 1 ms after the first
    assert np.min(np.abs(act - expected[1]).max(axis=1)) < 5e-3             # it passes the middle one
    np.testing.assert_allclose(out.points[-1].positions, expected[-1], atol=1e-9)
    lim = SETTINGS.actuator_limits
    assert np.all(np.abs(vel) <= lim.array("velocity") * (1 + TOL))
    assert np.all(np.abs(eff) <= lim.array("effort") * (1 + TOL))
    fd = np.diff(act, axis=0) / np.diff(t)[:, None]                         # mean rates between points
    assert np.all(np.abs(fd) <= lim.array("velocity") * (1 + TOL))


def test_streamed_set_points_are_served_while_a_tool_path_is_planned(h):
    """The tool path starts at the set-point commanded when it arrived, and poses streamed while the worker plans it
    get their commands between (publish to command received, through DDS both ways)."""
    node = h.nodes[0]
    start = solve_q(*to_base(TIPS[1], AXES[1]))
    box = h.collect(JointTrajectory, "actuator/command")
    h.publish("target/pose", pose_msg(start, stamp_sec=7))
    assert h.spin_until(lambda: any(c.header.stamp.sec == 7 for c in box), 5.0)
    order = [0, 1, 2, 1, 0, 2, 0]                                           # 7 poses: a longer solve
    h.publish("target/tool_path", tool_path_msg(TIPS[order], AXES[order]))
    assert h.spin_until(lambda: node.paths.busy, 5.0)
    delays, k = [], 0
    deadline = time.monotonic() + 60.0
    while node.paths.busy and time.monotonic() < deadline and k < 2000:
        k += 1
        sent = time.monotonic()
        h.publish("target/pose", pose_msg(HOME, stamp_sec=100 + k))
        assert h.spin_until(lambda: any(c.header.stamp.sec == 100 + k for c in box[-5:]), 2.0)
        delays.append(time.monotonic() - sent)
        h.spin_for(0.005)
    assert len(delays) >= 3, f"the plan finished before the stream could be measured ({len(delays)} poses)"
    assert np.median(delays) <= STREAM_DELAY_S / 2, f"streamed set-points waited {np.median(delays) * 1e3:.1f} ms"
    assert h.spin_until(lambda: any(len(c.points) > 1 for c in box[-3:]), 60.0)
    plan = next(c for c in reversed(box) if len(c.points) > 1)
    # from the set-point commanded when the path arrived (not from its first pose, nor from the later stream)
    np.testing.assert_allclose(plan.points[0].positions, independent_actuators(GEOM, start), atol=1e-3)
    np.testing.assert_allclose(plan.points[-1].positions, independent_actuators(GEOM, solve_q(
        *to_base(TIPS[0], AXES[0]))), atol=1e-9)


def bad_quats(scale):
    quats = [quat_with_z(unit(n)) for n in AXES]
    quats[0] = quats[0] * scale
    return quats


def refusal_cases():
    nan_tips = TIPS.copy()
    nan_tips[1, 2] = np.nan
    far = TIPS.copy()
    far[1] = [0.10, 0.0, -0.5]                                    # 0.5 m below the part's top: legs too long
    tilted_tips, tilted = TIPS.copy(), AXES.copy()
    tilted_tips[1] = [0.10, -0.10, 0.05]
    tilted[1] = [0.0, -np.sin(0.65), np.cos(0.65)]                # 0.65 rad about the part's x: beyond limits.beta
    upside = AXES.copy()
    upside[2] = [0.0, 0.0, -1.0]                                  # pointing into the part: the axis cannot be held
    return [
        ("NaN tip", tool_path_msg(nan_tips), "target/tool_path: tool path pose 1: position contains NaN or Inf"),
        ("zero quaternion", tool_path_msg(quats=bad_quats(0.0)), "tool path pose 0: orientation has norm 0"),
        ("non-unit quaternion", tool_path_msg(quats=bad_quats(1.01)),
         "tool path pose 0: orientation has norm 1.01; a unit quaternion is required"),
        ("unknown path frame", tool_path_msg(frame="world"),
         "tool path is in frame 'world', expected 'workpiece' or 'base_link'"),
        ("unknown pose frame", tool_path_msg(frames=["", "tool", ""]), "tool path pose 1: pose is in frame 'tool'"),
        ("empty path", tool_path_msg(TIPS[:0], AXES[:0]), "target/tool_path: tool path has no poses"),
        ("unreachable tip", tool_path_msg(far), "tool path pose 1: unreachable: leg r"),
        ("axis beyond the angle limits", tool_path_msg(tilted_tips, tilted),
         "tool path pose 1: unreachable: beta = 0.63"),
        ("axis the machine cannot hold", tool_path_msg(axes=upside), "tool path pose 2: unreachable: the tool axis"),
        ("the same pose twice", tool_path_msg(TIPS[[0, 1, 1]], AXES[[0, 1, 1]]),
         "tool path poses 1 and 2 are the same tool pose"),
        ("one pose", tool_path_msg(TIPS[:1], AXES[:1]), "tool path: one pose at the current set-point is no motion"),
    ]


@pytest.mark.parametrize("name, msg, match", refusal_cases(), ids=[c[0] for c in refusal_cases()])
def test_a_bad_tool_path_is_refused_with_the_reason(h, name, msg, match):
    refused(h, msg, match)


def test_a_tool_path_at_the_current_set_point_is_no_motion(h):
    """One pose where the drives were last sent (a target/pose at its q) is refused: nothing to plan."""
    q0 = solve_q(*to_base(TIPS[0], AXES[0]))
    box = h.collect(JointTrajectory, "actuator/command")
    h.publish("target/pose", pose_msg(q0, stamp_sec=3))
    assert h.spin_until(lambda: any(c.header.stamp.sec == 3 for c in box), 5.0)
    refused(h, tool_path_msg(TIPS[:1], AXES[:1]), "one pose at the current set-point is no motion")


def test_a_tool_path_leaving_the_stroke_between_its_poses_is_refused_there(h):
    """Poses inside the stroke whose spline leaves it between poses 1 and 2 (Zo 1.08, 1.19, 1.185, 1.08): the
    planner's refusal, with its s and the two poses it falls between."""
    qs = [[0.15, 0.0, 0.2, 0.0, z] for z in (1.08, 1.19, 1.185, 1.08)]
    tips, axes = zip(*(tool_fk(q) for q in qs))
    msg = refused(h, tool_path_msg(np.array(tips), np.array(axes), frame="base_link"), "between poses 1 and 2")
    assert "leg r" in msg and "outside" in msg and "s = 1." in msg, msg


def test_a_tool_path_into_a_collision_is_refused_at_its_first_pose(h):
    """With a spindle too fat for any pose (bodies.spindle_radius 0.5 m) the first pose is refused, naming the pair
    in the words of core.clearance.collision_reason."""
    try:
        assert set_params(h, [Parameter("bodies.spindle_radius", value=0.5)])[0].successful
        msg = refused(h, tool_path_msg(), "tool path pose 0: clearance: ")
        assert "below limits.min_clearance 5 mm" in msg and "spindle" in msg, msg
    finally:
        assert set_params(h, [Parameter("bodies.spindle_radius", value=SETTINGS.bodies.spindle_radius)])[0].successful


def test_the_refused_point_is_a_value_not_read_back_from_a_text():
    """solve_targets' refusal carries the point's index and reason as values, for the core's batch errors (an
    off-constraint pose) and for the node's limit checks alike; a tool path's planner refusal is placed by its s
    among the poses, with the latest commanded set-point before pose 0 when the path starts there."""
    from upu5dof_ros.core.errors import PathRefusedError
    from upu5dof_ros.core.pose import q_to_position_quaternion
    from upu5dof_ros.nodes.inverse.tool_path import ToolTargets
    from upu5dof_ros.nodes.common.targets import PointRejected, solve_targets, solver_for
    q = np.array([HOME, HOME + [0.02, 0, 0, 0, 0], [0.15, 0.0, 0.2, 0.0, 2.0]])
    pos, quat = q_to_position_quaternion(GEOM, q)
    off = pos.copy()
    off[1, 0] += 0.01                                                       # point 1 off the 5-DoF constraint
    for positions, index, reason in ((off, 1, "off the 5-DoF constraint"), (pos, 2, "unreachable: leg r1")):
        with pytest.raises(PointRejected) as caught:
            solve_targets(SETTINGS, solver_for(SETTINGS), positions, quat, first=10)
        assert caught.value.index == 10 + index and reason in caught.value.reason
        assert str(caught.value) == f"point {10 + index}: {caught.value.reason}"
    targets = ToolTargets(SETTINGS, TIPS, AXES, None)
    for s, offset, where in ((1.25, 0, "tool path between poses 1 and 2: "), (2.0, 0, "tool path pose 2: "),
                             (0.5, 1, "tool path between the current set-point and pose 0: "),
                             (0.0, 1, "tool path at the current set-point: "), (3.0, 1, "tool path pose 2: ")):
        targets.offset = offset
        assert targets.refusal(PathRefusedError("why", s)) == f"{where}path refused at s = {s:g}: why"
    assert targets.refusal(PathRefusedError("why")) == "tool path: why"
