"""upu5dof_inverse through real DDS: plans (target/trajectory) in chunks and their bad points, the mass model's
dynamic efforts, and the package YAML through the parameter services."""
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import AccelStamped, Transform, Twist, TwistStamped, WrenchStamped
from helpers import GEOM, Trajectory, independent_actuators
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.nodes.common.node_base import SUBSCRIBER_CHECK_PERIOD
from upu5dof_ros.nodes.inverse.node import InverseNode
from upu5dof_ros.nodes.common.messages import duration, fill_transform, fill_twist

from inverse_harness import (HOME, QD, QDD, expect_rejection, fresh, h, pose_msg, send_pose,  # noqa: F401
                             set_params, stamped)


def big_plan(n, bad_at=None):
    """n points along a small smooth motion around HOME, 1 ms apart; point bad_at (if any) outside the leg limits."""
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = "base_link"
    s = np.sin(np.linspace(0.0, np.pi, n))[:, None]
    qs = HOME + s * np.array([0.05, 0.03, 0.04, 0.02, 0.03])
    if bad_at is not None:
        qs[bad_at, 4] = 2.0
    for k, q in enumerate(qs):
        pos, qx = q_to_position_quaternion(GEOM, q)
        msg.points.append(MultiDOFJointTrajectoryPoint(time_from_start=duration(1e-3 * (k + 1)),
                                                       transforms=[fill_transform(Transform(), pos, qx)]))
    return msg, qs


def test_big_plan_solved_in_chunks_while_streamed_poses_are_served(h):
    """Regression: a 10 000-point plan blocked the node for 2-3 s. Now it is solved a chunk at a
    time in the batch kernel: a pose sent after the plan gets its command before the plan's output, and every plan
    point equals the independent IK."""
    msg, qs = big_plan(10_000)
    box = h.collect(JointTrajectory, "actuator/command")
    n = len(box)
    h.publish("target/trajectory", msg)
    h.publish("target/pose", pose_msg(HOME, stamp_sec=99))
    assert h.spin_until(lambda: any(len(m.points) == 10_000 for m in box[n:]), 30.0)
    order = [len(m.points) for m in box[n:]]
    assert order.index(1) < order.index(10_000), order
    plan_out = next(m for m in box[n:] if len(m.points) == 10_000)
    got = np.array([p.positions for p in plan_out.points])
    np.testing.assert_allclose(got, independent_actuators(GEOM, qs), atol=1e-12)
    assert abs(plan_out.points[-1].time_from_start.sec + plan_out.points[-1].time_from_start.nanosec * 1e-9
               - 10.0) < 1e-9


def test_bad_point_deep_in_a_plan_names_it_and_publishes_nothing(h):
    msg, _ = big_plan(3000, bad_at=2345)
    expect_rejection(h, msg, "point 2345: unreachable: leg r", topic="target/trajectory")


def test_plan_above_max_trajectory_points_refused(h):
    msg, _ = big_plan(6)
    try:
        assert set_params(h, [Parameter("max_trajectory_points", value=5)])[0].successful
        expect_rejection(h, msg, "trajectory has 6 points, more than max_trajectory_points = 5",
                         topic="target/trajectory")
    finally:
        set_params(h, [Parameter("max_trajectory_points", value=10000)])


def test_unreadable_plan_bytes_rejected(h):
    """The plan subscription takes raw bytes (nodes.common.cdr): bytes that are not a MultiDOFJointTrajectory are
    refused
    with the reason, and the node serves the next pose."""
    from rclpy.serialization import serialize_message
    good = serialize_message(big_plan(3)[0])
    pub = h.publisher(MultiDOFJointTrajectory, "target/trajectory")
    diags = h.collect(DiagnosticArray, "/diagnostics")
    n = len(diags)
    pub.publish(good[:len(good) // 2])
    assert h.spin_until(lambda: any("unreadable message: message ends early" in d.status[0].message
                                    for d in diags[n:] if d.status), 5.0)
    cmd = send_pose(h, pose_msg(HOME))
    np.testing.assert_allclose(cmd.points[0].positions, independent_actuators(GEOM, HOME), atol=1e-12)


def test_huge_velocity_in_a_plan_refused_at_its_point(h):
    """The plan path applies the same magnitude bound as target/twist (targets.magnitude), naming the point."""
    msg, _ = big_plan(400)
    msg.points[321].velocities = [fill_twist(Twist(), [0.0, 0.0, 1e300, 0.0, 0.0, 0.0])]
    expect_rejection(h, msg, "point 321: velocity: |linear| + e |angular| = 1e+300 m/s exceeds limits.max_speed",
                     topic="target/trajectory")


EXAMPLE_MASS = Path(__file__).resolve().parent.parent / "msg_config" / "upu5dof_dynamics_example.yaml"


def example_mass_parameters():
    """The example mass model as parameter overrides (what --params-file upu5dof_dynamics_example.yaml gives)."""
    from upu5dof_ros.config import read_parameter_file
    return [Parameter(k, value=v) for k, v in read_parameter_file(EXAMPLE_MASS).items()]


def test_mass_model_gives_dynamic_efforts_and_their_parts_in_diagnostics(h):
    """With the example mass model the command carries the dynamic efforts (the core's inverse_dynamics, itself
    checked against physics in test_dynamics), /diagnostics their static, gravity and inertial parts; an
    unphysical inertia set at run time is refused and the model in use stays."""
    from upu5dof_ros.config import load_settings
    from upu5dof_ros.core.dynamics import inverse_dynamics
    node = InverseNode(namespace="/dyn", parameter_overrides=example_mass_parameters())
    h.executor.add_node(node)
    try:
        mass = node.settings.mass
        assert mass.platform_mass > 0 and mass == load_settings(EXAMPLE_MASS).mass     # the overrides arrived whole
        tr = Trajectory(GEOM, HOME, QD, QDD)
        h.publish("/dyn/target/twist", stamped(TwistStamped, "twist", tr.twist()))
        h.publish("/dyn/target/accel", stamped(AccelStamped, "accel", tr.accel()))
        h.publish("/dyn/target/wrench", stamped(WrenchStamped, "wrench", np.array([10.0, -5, 20, 1, 2, -1])))
        h.spin_for(0.2)
        diags = h.collect(DiagnosticArray, "/diagnostics")
        box = h.collect(JointTrajectory, "/dyn/actuator/command")
        h.spin_for(2 * SUBSCRIBER_CHECK_PERIOD)             # the node's subscriber-count cache sees us
        h.publish("/dyn/target/pose", pose_msg(HOME))
        cmd = h.wait_new(box, 0)[-1]
        expected = inverse_dynamics(GEOM, mass, HOME, tr.twist(), tr.accel(), [10.0, -5, 20, 1, 2, -1],
                                    tolerance=1e-6)
        np.testing.assert_allclose(cmd.points[0].effort, expected.total[:5], rtol=1e-9, atol=1e-9)
        assert np.abs(expected.inertial).max() > 1e-3 and np.abs(expected.gravity).max() > 10.0
        def mine():
            return [d for d in diags if d.status[0].name.startswith("upu5dof_inverse") and
                    any(v.key == "efforts_gravity" for v in d.status[0].values)]
        assert h.spin_until(lambda: mine(), 3.0)
        values = {v.key: v.value for v in mine()[-1].status[0].values}
        for part in ("static", "gravity", "inertial"):
            np.testing.assert_allclose([float(x) for x in values[f"efforts_{part}"].split()],
                                       getattr(expected, part), rtol=1e-5, atol=1e-6)
        req = SetParameters.Request(parameters=[Parameter("dynamics.platform.inertia", value=[
            1.0, 1.0, 5.0, 0.0, 0.0, 0.0]).to_parameter_msg()])
        res = h.call(SetParameters, "/dyn/upu5dof_inverse/set_parameters", req).results[0]
        assert not res.successful and "triangle inequality" in res.reason
        assert node.settings.mass == mass
    finally:
        h.executor.remove_node(node)
        node.destroy_node()


def test_the_package_yaml_loads_through_the_parameter_services(h):
    """Regression: loading the package's own msg_config/upu5dof.yaml through SetParameters (what
    `ros2 param load` does) failed; every value of it is now accepted, the fixed-at-start-up one included."""
    from upu5dof_ros.config import read_parameter_file
    values = read_parameter_file(Path(__file__).resolve().parent.parent / "msg_config" / "upu5dof.yaml")
    results = set_params(h, [Parameter(k, value=v) for k, v in values.items()])
    assert len(results) == len(values) > 50
    assert [r.reason for r in results if not r.successful] == []
