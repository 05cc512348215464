"""upu5dof_inverse through real DDS: every topic, bad inputs, parameters and services."""

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.srv import SelfTest
from geometry_msgs.msg import AccelStamped, Transform, Twist, TwistStamped, WrenchStamped
from helpers import GEOM, PAPER_WRENCH, Trajectory
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint
from visualization_msgs.msg import MarkerArray

from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.inverse import actuator_positions
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.nodes.inverse.node import InverseNode
from upu5dof_ros.nodes.common.messages import duration, fill_transform, fill_twist

from inverse_harness import (HOME, QD, QDD, expect_rejection, fresh, h, pose_msg, send_pose,  # noqa: F401
                             set_params, stamped)


def test_pose_with_twist_accel_wrench_gives_every_output(h):
    tr = Trajectory(GEOM, HOME, QD, QDD)
    V, A = tr.twist(), tr.accel()
    setp, cons = h.collect(JointState, "actuator/setpoint"), h.collect(WrenchStamped, "constraint/wrench")
    markers = h.collect(MarkerArray, "markers")
    n_s, n_c = len(setp), len(cons)
    for topic, msg in (("target/twist", stamped(TwistStamped, "twist", V)),
                       ("target/accel", stamped(AccelStamped, "accel", A)),
                       ("target/wrench", stamped(WrenchStamped, "wrench", PAPER_WRENCH))):
        h.publish(topic, msg)
    h.spin_for(0.2)
    cmd = send_pose(h, pose_msg(HOME, stamp_sec=42))
    assert cmd.header.stamp.sec == 42 and cmd.header.stamp.nanosec == 500 and cmd.header.frame_id == "base_link"
    assert cmd.joint_names == ["r1", "r2", "r3", "alpha", "lambda"]
    p = cmd.points[0]
    np.testing.assert_allclose(p.positions, actuator_positions(GEOM, HOME), atol=1e-12)
    np.testing.assert_allclose(p.velocities, tr.actuator_rates(), atol=1e-8)       # finite differences
    np.testing.assert_allclose(p.accelerations, tr.actuator_accels(), atol=1e-7)
    ref = solve_inverse(GEOM, HOME, V, A, PAPER_WRENCH)
    np.testing.assert_allclose(p.effort, ref.efforts[:5], rtol=1e-9)
    assert h.spin_until(lambda: len(setp) > n_s and len(cons) > n_c)
    js = setp[-1]
    assert js.header.stamp.sec == 42 and list(js.name) == cmd.joint_names
    np.testing.assert_allclose(js.position, p.positions)
    # in platform_frame (RViz draws it at o), platform axes, about o (it was once base_link, drawn at O)
    assert cons[-1].header.frame_id == "platform"
    w = cons[-1].wrench
    R = np.asarray(ref.ik.R)
    F = R @ [w.force.x, w.force.y, w.force.z]
    np.testing.assert_allclose(F, ref.efforts[5] * ref.line.c, atol=1e-12 * np.linalg.norm(F))
    np.testing.assert_allclose(R @ [w.torque.x, w.torque.y, w.torque.z], np.cross(ref.line.Q - ref.ik.o, F),
                               atol=1e-12 * np.linalg.norm(F))
    assert h.spin_until(lambda: len(markers) > 0)
    assert {mk.ns for mk in markers[-1].markers} >= {"base", "platform", "legs", "constraint_force"}


def test_stale_inputs_are_zero_and_flagged(h):
    set_params(h, [Parameter("input_timeout", value=0.0)])
    try:
        h.publish("target/twist", stamped(TwistStamped, "twist", Trajectory(GEOM, HOME, QD, QDD).twist()))
        h.spin_for(0.1)
        cmd = send_pose(h, pose_msg(HOME))
        assert cmd.points[0].velocities == pytest.approx([0.0] * 5)
        diags = h.collect(DiagnosticArray, "/diagnostics")
        assert h.spin_until(lambda: any("no twist within input_timeout" in d.status[0].message for d in diags), 3)
    finally:
        set_params(h, [Parameter("input_timeout", value=0.5)])


def test_set_point_beyond_the_drives_is_answered_and_flagged(h):
    """A streamed set-point whose actuator rates exceed limits.actuator_velocity is still answered, with
    the rates it asks for, and /diagnostics warns that the drives cannot follow (naming the actuator and limit)."""
    from upu5dof_ros.config import load_settings
    limit = np.array(load_settings().actuator_limits.velocity)
    fast = Trajectory(GEOM, HOME, 20.0 * QD, QDD)
    expected = solve_inverse(GEOM, HOME, fast.twist()).velocity
    over = np.flatnonzero(np.abs(expected) > limit)
    assert over.size > 0                                    # the test's own premise: some drive is too slow
    h.publish("target/twist", stamped(TwistStamped, "twist", fast.twist()))
    h.spin_for(0.1)
    cmd = send_pose(h, pose_msg(HOME))
    np.testing.assert_allclose(cmd.points[0].velocities, expected, rtol=1e-9)      # answered, unchanged
    diags = h.collect(DiagnosticArray, "/diagnostics")
    name = ["r1", "r2", "r3", "alpha", "lambda"][over[0]]
    assert h.spin_until(lambda: any(d.status[0].level == b"\x01" and f"{name} velocity" in d.status[0].message
                                    and "above limits.actuator_velocity" in d.status[0].message
                                    for d in diags if d.status), 3)
    h.publish("target/twist", stamped(TwistStamped, "twist", Trajectory(GEOM, HOME, 0.1 * QD, QDD).twist()))
    h.spin_for(0.1)
    send_pose(h, pose_msg(HOME))
    assert not [f for f in h.nodes[0].status.flags if "above limits.actuator" in f]   # slow enough: no flag


def test_trajectory_one_output_point_per_input_point(h):
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = "base_link"
    msg.header.stamp = Time(sec=7)
    qs = [HOME + k * np.array([0.01, 0.01, 0.01, 0.005, 0.005]) for k in range(3)]
    for k, q in enumerate(qs):
        pt = MultiDOFJointTrajectoryPoint(time_from_start=duration(0.1 * (k + 1)))
        pos, qx = q_to_position_quaternion(GEOM, q)
        pt.transforms = [fill_transform(Transform(), pos, qx)]
        pt.velocities = [fill_twist(Twist(), Trajectory(GEOM, q, QD, QDD).twist())]
        msg.points.append(pt)
    box = h.collect(JointTrajectory, "actuator/command")
    n = len(box)
    h.publish("target/trajectory", msg)
    out = h.wait_new(box, n)[-1]
    assert out.header.stamp.sec == 7 and len(out.points) == 3
    for k, (pt, q) in enumerate(zip(out.points, qs)):
        assert pt.time_from_start.sec == 0 and abs(pt.time_from_start.nanosec - int(1e8 * (k + 1))) <= 1
        np.testing.assert_allclose(pt.positions, actuator_positions(GEOM, q), atol=1e-12)
        np.testing.assert_allclose(pt.velocities, Trajectory(GEOM, q, QD, QDD).actuator_rates(), atol=1e-8)


def bad_pose_cases():
    pos, qx = q_to_position_quaternion(GEOM, HOME)
    off = pos + [0.01, 0, 0]
    return [
        ("nan", pose_msg(HOME, position=[np.nan, 0, 1]), "NaN or Inf"),
        ("non-unit quaternion", pose_msg(HOME, quat=qx * 1.01), "unit quaternion is required"),
        ("zero quaternion", pose_msg(HOME, quat=[0, 0, 0, 0]), "unit quaternion is required"),
        ("wrong frame", pose_msg(HOME, frame="world"), "expected 'base_link'"),
        ("off constraint", pose_msg(HOME, position=off), "off the 5-DoF constraint"),
        ("unreachable", pose_msg([0.15, 0.0, 0.2, 0.0, 2.0]), "unreachable: leg r1"),
        ("angle limit", pose_msg([0.7, 0.0, 0.2, 0.0, 1.1]), "alpha = 0.700000 rad outside"),
        ("singular slice", pose_msg([0.0, 0.0, 0.0, 0.0, 1.15]), "near-singular pose"),
    ]


@pytest.mark.parametrize("name, msg, match", bad_pose_cases(), ids=[c[0] for c in bad_pose_cases()])
def test_bad_pose_rejected_then_next_valid_served(h, name, msg, match):
    expect_rejection(h, msg, match)
    cmd = send_pose(h, pose_msg(HOME))
    np.testing.assert_allclose(cmd.points[0].positions, actuator_positions(GEOM, HOME), atol=1e-12)


def test_inadmissible_twist_rejected_and_projected_under_policy(h):
    bad = Trajectory(GEOM, HOME, QD, QDD).twist() + [0.05, 0, 0, 0, 0, 0]
    h.publish("target/twist", stamped(TwistStamped, "twist", bad))
    h.spin_for(0.1)
    expect_rejection(h, pose_msg(HOME), "twist is off the 5-DoF constraint")
    assert set_params(h, [Parameter("constraint_policy", value="project")])[0].successful
    cmd = send_pose(h, pose_msg(HOME))
    np.testing.assert_allclose(cmd.points[0].velocities, Trajectory(GEOM, HOME, QD, QDD).actuator_rates(), atol=1e-8)
    diags = h.collect(DiagnosticArray, "/diagnostics")
    assert h.spin_until(lambda: any("twist projected" in d.status[0].message for d in diags), 3.0)


def test_off_constraint_pose_projected_under_policy(h):
    assert set_params(h, [Parameter("constraint_policy", value="project")])[0].successful
    pos, qx = q_to_position_quaternion(GEOM, HOME)
    cmd = send_pose(h, pose_msg(HOME, position=pos + [0.01, 0, 0]))
    np.testing.assert_allclose(cmd.points[0].positions, actuator_positions(GEOM, HOME), atol=1e-12)


@pytest.mark.parametrize("topic, msg, match", [
    ("target/twist", stamped(TwistStamped, "twist", [np.inf, 0, 0, 0, 0, 0]), "target/twist contains NaN or Inf"),
    ("target/wrench", stamped(WrenchStamped, "wrench", [0, 0, 0, 0, 0, 0], frame="tool"), "expected 'base_link'"),
])
def test_bad_motion_inputs_rejected(h, topic, msg, match):
    expect_rejection(h, msg, match, topic=topic)


@pytest.mark.parametrize("topic, msg, match", [
    ("target/wrench", stamped(WrenchStamped, "wrench", [-1.7e308] * 6), "exceeds limits.max_wrench"),
    ("target/twist", stamped(TwistStamped, "twist", [0.0, 0.0, 1e300, 0.0, 0.0, 0.0]), "exceeds limits.max_speed"),
    ("target/accel", stamped(AccelStamped, "accel", [0.0, 0.0, 0.0, 1e200, 0.0, 0.0]),
     "exceeds limits.max_acceleration"),
])
def test_huge_finite_inputs_are_rejected_not_published_as_nan(h, topic, msg, match):
    """Regression (a review of bad inputs): a -1.7e308 wrench gave NaN efforts, a v_z = 1e300 twist NaN accelerations.
    Now the huge input itself is rejected against its magnitude bound (limits.max_*), the next pose is served
    without it, and nothing non-finite is published. (The kernels' own finiteness check, for what passes the
    bounds, is tested in test_paths.)"""
    outputs = [h.collect(JointTrajectory, "actuator/command"), h.collect(JointState, "actuator/setpoint"),
               h.collect(WrenchStamped, "constraint/wrench")]
    expect_rejection(h, msg, match, topic=topic)
    cmd = send_pose(h, pose_msg(HOME))
    expected = solve_inverse(GEOM, HOME)              # the huge input was not stored: zero twist/accel/wrench used
    np.testing.assert_allclose(cmd.points[0].effort, expected.efforts[:5], atol=1e-9)
    np.testing.assert_allclose(cmd.points[0].velocities, 0.0, atol=1e-12)
    for box in outputs:
        for m in box:
            values = ([*p.positions, *p.velocities, *p.accelerations, *p.effort] for p in m.points) \
                if isinstance(m, JointTrajectory) else [[*m.position, *m.velocity, *m.effort]] \
                if isinstance(m, JointState) else [[m.wrench.force.x, m.wrench.force.y, m.wrench.force.z,
                                                    m.wrench.torque.x, m.wrench.torque.y, m.wrench.torque.z]]
            assert all(np.all(np.isfinite(v)) for v in values)


def test_magnitude_bound_follows_its_parameter(h):
    """limits.max_speed bounds |v| + e |omega| of a target twist: with the bound just above an admissible twist's
    size the twist is used (the command's rates are J V), with the bound just below it the twist is refused."""
    V = Trajectory(GEOM, HOME, QD, QDD).twist()
    size = np.linalg.norm(V[:3]) + GEOM.e * np.linalg.norm(V[3:])
    try:
        assert set_params(h, [Parameter("limits.max_speed", value=size * (1 - 1e-9))])[0].successful
        expect_rejection(h, stamped(TwistStamped, "twist", V), "exceeds limits.max_speed", topic="target/twist")
        assert set_params(h, [Parameter("limits.max_speed", value=size * (1 + 1e-9))])[0].successful
        h.publish("target/twist", stamped(TwistStamped, "twist", V))
        h.spin_for(0.2)
        cmd = send_pose(h, pose_msg(HOME))
        np.testing.assert_allclose(cmd.points[0].velocities, solve_inverse(GEOM, HOME, V).velocity, atol=1e-12)
    finally:
        set_params(h, [Parameter("limits.max_speed", value=100.0)])


def test_non_monotonic_trajectory_rejected(h):
    msg = MultiDOFJointTrajectory()
    pos, qx = q_to_position_quaternion(GEOM, HOME)
    for t in (0.2, 0.1):
        msg.points.append(MultiDOFJointTrajectoryPoint(transforms=[fill_transform(Transform(), pos, qx)],
                                                       time_from_start=duration(t)))
    expect_rejection(h, msg, "is not after point 0", topic="target/trajectory")


def test_parameter_changes_validated(h):
    try:
        res = set_params(h, [Parameter("limits.leg_min", value=1.5)])
        assert not res[0].successful and "leg_min < leg_max" in res[0].reason
        assert h.nodes[0].get_parameter("limits.leg_min").value == 1.0
        assert set_params(h, [Parameter("geometry.base_side", value=1.1)])[0].successful
        big = Geometry(1.1, 0.6)
        cmd = send_pose(h, pose_msg(HOME, geom=big))
        np.testing.assert_allclose(cmd.points[0].positions, actuator_positions(big, HOME), atol=1e-12)
    finally:
        set_params(h, [Parameter("geometry.base_side", value=1.0)])


def test_input_timeout_runs_on_the_node_clock(h):
    """Regression: input_timeout used time.monotonic(). Under use_sim_time with no /clock, ROS
    time stands still, so a twist received seconds of wall time ago is still within a 0.2 s input_timeout."""
    node = InverseNode(namespace="/simclock", parameter_overrides=[Parameter("use_sim_time", value=True),
                                                                   Parameter("input_timeout", value=0.2)])
    h.executor.add_node(node)
    try:
        twist = Trajectory(GEOM, HOME, QD, QDD).twist()
        h.publish("/simclock/target/twist", stamped(TwistStamped, "twist", twist))
        h.spin_for(0.6)                                         # three input_timeouts of wall time
        box = h.collect(JointTrajectory, "/simclock/actuator/command")
        n = len(box)
        h.publish("/simclock/target/pose", pose_msg(HOME))
        cmd = h.wait_new(box, n)[-1]
        assert np.max(np.abs(cmd.points[0].velocities)) > 1e-3     # the twist was used, not zero
    finally:
        h.executor.remove_node(node)
        node.destroy_node()


def test_integers_accepted_for_double_parameters(h):
    """Regression: `ros2 param set /upu5dof_inverse marker_rate 5` was refused (int for double)."""
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import DescribeParameters, GetParameters
    try:
        res = set_params(h, [Parameter("marker_rate", value=5), Parameter("limits.alpha", value=[-1, 1])])
        assert all(r.successful for r in res), [r.reason for r in res]
        got = h.call(GetParameters, "/upu5dof_inverse/get_parameters",
                     GetParameters.Request(names=["marker_rate", "limits.alpha"])).values
        assert got[0].type == ParameterType.PARAMETER_DOUBLE and got[0].double_value == 5.0
        assert list(got[1].double_array_value) == [-1.0, 1.0]
        assert not set_params(h, [Parameter("marker_rate", value="fast")])[0].successful   # still typed
    finally:
        set_params(h, [Parameter("marker_rate", value=20.0), Parameter("limits.alpha", value=[-0.6, 0.6])])
    desc = h.call(DescribeParameters, "/upu5dof_inverse/describe_parameters",
                  DescribeParameters.Request(names=["constraint_policy"])).descriptors[0]
    assert "reject" in desc.additional_constraints and "project" in desc.additional_constraints


def test_enable_service_stops_commands(h):
    assert h.call(SetBool, "/upu5dof_inverse/enable", SetBool.Request(data=False)).success
    box = h.collect(JointTrajectory, "actuator/command")
    diags = h.collect(DiagnosticArray, "/diagnostics")
    n = len(box)
    h.publish("target/pose", pose_msg(HOME))
    assert h.spin_until(lambda: any("disabled" in d.status[0].message for d in diags), 3.0)
    h.spin_for(0.3)
    assert len(box) == n
    h.call(SetBool, "/upu5dof_inverse/enable", SetBool.Request(data=True))
    send_pose(h, pose_msg(HOME))


def test_self_test_service_passes(h):
    res = h.call(SelfTest, "/upu5dof_inverse/self_test", SelfTest.Request(), timeout=20)
    assert res.passed == b"\x01" and len(res.status) == 3
    assert all(s.level == b"\x00" for s in res.status)


def test_diagnostics_values(h):
    send_pose(h, pose_msg(HOME))
    diags = h.collect(DiagnosticArray, "/diagnostics")
    n = len(diags)
    assert h.spin_until(lambda: len(diags) > n, 3.0)
    values = {v.key: v.value for v in diags[-1].status[0].values}
    for key in ("condition_number", "det_j", "stroke_margin_r1_m", "Fc_N", "Tc_Nm", "Tb_Nm", "rod_torsion_Nm",
                "accepted", "rejected", "rate_hz", "compute_time_us"):
        assert key in values
    assert float(values["condition_number"]) == pytest.approx(solve_inverse(GEOM, HOME).condition, rel=1e-5)


def test_inadmissible_acceleration_rejected(h):
    """A zero acceleration with a nonzero twist leaves the 5-DoF motion (row 6 of a_in != 0): refused under reject."""
    tr = Trajectory(GEOM, HOME, QD, QDD)
    h.publish("target/twist", stamped(TwistStamped, "twist", tr.twist()))
    h.publish("target/accel", stamped(AccelStamped, "accel", np.zeros(6)))
    h.spin_for(0.1)
    expect_rejection(h, pose_msg(HOME), "acceleration is off the 5-DoF constraint")


def test_disabled_is_one_rule_for_every_input(h):
    """Disabled through ~/enable: a pose, a one-point and a multi-point trajectory are each still checked and counted
    (a bad one still refused), nothing goes out on any output, and the latest commanded set-point stays what it was;
    enabled again, the next pose is commanded."""
    node = h.nodes[0]
    send_pose(h, pose_msg(HOME))
    before = node._last_q.copy()
    outputs = [h.collect(JointTrajectory, "actuator/command"),
               h.collect(JointTrajectory, "controller/joint_trajectory"),
               h.collect(JointState, "actuator/setpoint"), h.collect(WrenchStamped, "constraint/wrench")]
    assert h.call(SetBool, "/upu5dof_inverse/enable", SetBool.Request(data=False)).success
    h.spin_for(0.2)
    counts = [len(box) for box in outputs]
    away = HOME + [0.02, 0.01, 0.01, 0.005, 0.01]
    trajectories = []
    for qs in ([away], [HOME, away]):
        msg = MultiDOFJointTrajectory()
        msg.header.frame_id = "base_link"
        for k, q in enumerate(qs):
            pos, qx = q_to_position_quaternion(GEOM, q)
            msg.points.append(MultiDOFJointTrajectoryPoint(transforms=[fill_transform(Transform(), pos, qx)],
                                                           time_from_start=duration(0.1 * (k + 1))))
        trajectories.append(msg)
    accepted = node.status.accepted
    for topic, msg in (("target/pose", pose_msg(away)), ("target/trajectory", trajectories[0]),
                       ("target/trajectory", trajectories[1])):
        n = node.status.accepted
        h.publish(topic, msg)
        assert h.spin_until(lambda: node.status.accepted > n, 5.0), topic
    assert node.status.accepted == accepted + 3
    rejected = node.status.rejected                   # still checked (/diagnostics says disabled, WARN, meanwhile)
    h.publish("target/pose", pose_msg([0.7, 0.0, 0.2, 0.0, 1.1]))
    assert h.spin_until(lambda: node.status.rejected > rejected, 5.0)
    assert "alpha = 0.700000 rad outside" in node.status.last_rejection
    h.spin_for(0.2)
    assert [len(box) for box in outputs] == counts
    np.testing.assert_array_equal(node._last_q, before)
    h.call(SetBool, "/upu5dof_inverse/enable", SetBool.Request(data=True))
    cmd = send_pose(h, pose_msg(away))
    np.testing.assert_allclose(cmd.points[0].positions, actuator_positions(GEOM, away), atol=1e-12)


def test_every_declared_output_is_a_publisher_of_the_node(h):
    """nodes.common.publishers declares the inverse node's outputs once; the node has each as an attribute, on its topic
    with its type (the table and the node cannot drift apart)."""
    from upu5dof_ros.nodes.common.publishers import InverseTopics, topics
    node = h.nodes[0]
    published = {(p.topic_name.lstrip("/"), p.msg_type) for p in node.publishers}
    declared = topics(InverseTopics)
    assert len(declared) == 10
    for _, topic in declared:
        assert (topic.name, topic.msg_type) in published, topic
    names = {"command_pub", "setpoint_pub", "constraint_pub", "controller_pub", "commands_pub", "plan_command_pub",
             "plan_controller_pub", "clearance_pub", "servo_status_pub", "deflection_pub"}
    assert {(getattr(node, a).topic_name.lstrip("/"), getattr(node, a).msg_type) for a in names} == \
        {(t.name, t.msg_type) for _, t in declared}
