"""controller/joint_trajectory and controller/commands through real DDS, judged by joint_trajectory_controller's own
validation (ported in jtc_validation.py from ros2_controllers, jazzy, ed360c97) and by independent kinematics."""
import numpy as np
import pytest
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Transform, Twist, TwistStamped, WrenchStamped
from helpers import GEOM, PAPER_WRENCH, Trajectory, independent_actuators
from jtc_validation import JtcParams, validate_trajectory_msg
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray
from test_inverse_node import (HOME, QD, QDD, fresh, h, pose_msg, send_pose, set_params,  # noqa: F401 (fixtures)
                               stamped)
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.nodes.common.node_base import SUBSCRIBER_CHECK_PERIOD
from upu5dof_ros.nodes.common.messages import duration, fill_transform, fill_twist

JOINTS = ["r1", "r2", "r3", "alpha", "lambda"]
POSITION_JTC = JtcParams(joints=JOINTS)


@pytest.fixture
def params(h):
    """Set parameters for one test; the defaults come back afterwards."""
    changed = []

    def apply(**values):
        ps = [Parameter(name.replace("__", "."), value=v) for name, v in values.items()]
        changed.extend(p.name for p in ps)
        results = set_params(h, ps)
        assert all(r.successful for r in results), [r.reason for r in results]
    yield apply
    defaults = {"controller.fields": ["positions"], "controller.time_from_start": 0.02,
                "controller.commands": "positions", "max_trajectory_points": 10000}
    set_params(h, [Parameter(n, value=defaults[n]) for n in set(changed)])


def streamed(h, topic, msg_type, twist=None):
    """Publish the twist (if any), then HOME; the newest message on topic after it."""
    box = h.collect(msg_type, topic)
    if twist is not None:
        h.publish("target/twist", stamped(TwistStamped, "twist", twist))
    h.spin_for(2 * SUBSCRIBER_CHECK_PERIOD)          # twist stored; the node's subscriber-count cache expired
    n = len(box)
    send_pose(h, pose_msg(HOME, stamp_sec=3))
    return h.wait_new(box, n)[-1]


def test_actuator_command_is_refused_by_jtc_but_controller_trajectory_is_accepted(h):
    """Regression: actuator/command ends in the past (past stamp, time_from_start 0) and carries
    effort, so a JTC refuses it; controller/joint_trajectory with the defaults is accepted: stamp 0, positions only,
    time_from_start = controller.time_from_start."""
    V = Trajectory(GEOM, HOME, QD, QDD).twist()
    box = h.collect(JointTrajectory, "actuator/command")
    out = streamed(h, "controller/joint_trajectory", JointTrajectory, V)
    now = 1e9                                              # any clock after the stamp of 3 s
    lenient = JtcParams(joints=JOINTS, allow_nonzero_velocity_at_trajectory_end=True)
    assert "is not zero" in validate_trajectory_msg(box[-1], POSITION_JTC, now)       # the three reasons
    assert "ends in the past" in validate_trajectory_msg(box[-1], lenient, now)
    assert "effort" in validate_trajectory_msg(box[-1], lenient, 0.0)
    assert validate_trajectory_msg(out, POSITION_JTC, now) is None
    assert (out.header.stamp.sec, out.header.stamp.nanosec) == (0, 0) and list(out.joint_names) == JOINTS
    (p,) = out.points
    assert (p.time_from_start.sec, p.time_from_start.nanosec) == (0, 20_000_000)
    assert len(p.velocities) == len(p.accelerations) == len(p.effort) == 0
    np.testing.assert_allclose(p.positions, independent_actuators(GEOM, HOME), atol=1e-12)


def test_streamed_velocities_need_nonzero_end_velocity_allowed(h, params):
    """With velocities selected a moving set-point is refused by a default JTC and accepted with
    allow_nonzero_velocity_at_trajectory_end: true (docs/nodes.md "Driving ros2_control controllers"); the rates are
    J V (finite differences)."""
    params(controller__fields=["positions", "velocities"], controller__time_from_start=0.5)
    tr = Trajectory(GEOM, HOME, QD, QDD)
    out = streamed(h, "controller/joint_trajectory", JointTrajectory, tr.twist())
    assert "is not zero" in validate_trajectory_msg(out, POSITION_JTC, 0.0)
    velocity_jtc = JtcParams(joints=JOINTS, command_interfaces=("velocity",),
                             allow_nonzero_velocity_at_trajectory_end=True)
    assert validate_trajectory_msg(out, velocity_jtc, 0.0) is None
    p = out.points[0]
    assert (p.time_from_start.sec, p.time_from_start.nanosec) == (0, 500_000_000)
    np.testing.assert_allclose(p.velocities, tr.actuator_rates(), atol=1e-8)
    assert len(p.accelerations) == len(p.effort) == 0


def test_effort_only_for_an_effort_interface(h, params):
    params(controller__fields=["positions", "effort"])
    h.publish("target/wrench", stamped(WrenchStamped, "wrench", PAPER_WRENCH))
    h.spin_for(0.2)
    out = streamed(h, "controller/joint_trajectory", JointTrajectory)
    assert "effort" in validate_trajectory_msg(out, POSITION_JTC, 0.0)
    assert validate_trajectory_msg(out, JtcParams(joints=JOINTS, command_interfaces=("effort",)), 0.0) is None
    np.testing.assert_allclose(out.points[0].effort, solve_inverse(GEOM, HOME, wrench=PAPER_WRENCH).efforts[:5],
                               rtol=1e-9)


@pytest.mark.parametrize("what", ["positions", "velocities", "effort"])
def test_controller_commands_for_forward_command_controller(h, params, what):
    """controller/commands carries controller.commands in joint_names order."""
    params(controller__commands=what)
    tr = Trajectory(GEOM, HOME, QD, QDD)
    out = streamed(h, "controller/commands", Float64MultiArray, tr.twist())
    expected = {"positions": independent_actuators(GEOM, HOME), "velocities": tr.actuator_rates(),
                "effort": solve_inverse(GEOM, HOME, tr.twist()).efforts[:5]}[what]
    assert len(out.data) == 5
    np.testing.assert_allclose(out.data, expected, atol=1e-8)


@pytest.mark.parametrize("name, value, match", [
    ("controller.fields", ["positions", "torque"], "controller.fields must be distinct names"),
    ("controller.fields", [], "controller.fields must be distinct names"),
    ("controller.commands", "torque", "controller.commands must be one of"),
    ("controller.time_from_start", -1.0, ""),
])
def test_bad_controller_parameters_refused(h, name, value, match):
    kind = Parameter.Type.STRING_ARRAY if isinstance(value, list) else Parameter.Type.from_parameter_value(value)
    (res,) = set_params(h, [Parameter(name, kind, value)])
    assert not res.successful and match in res.reason


def plan(qs, stamp=Time(), dt=0.1):
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id, msg.header.stamp = "base_link", stamp
    for k, q in enumerate(qs):
        pt = MultiDOFJointTrajectoryPoint(time_from_start=duration(dt * (k + 1)))
        pos, qx = q_to_position_quaternion(GEOM, q)
        pt.transforms = [fill_transform(Transform(), pos, qx)]
        pt.velocities = [fill_twist(Twist(), np.zeros(6) if k == len(qs) - 1 else
                                    Trajectory(GEOM, q, QD, QDD).twist())]
        msg.points.append(pt)
    return msg


def test_plan_keeps_its_times_and_is_accepted(h, params):
    """A multi-point target/trajectory goes to controller/joint_trajectory with its own stamp (0 = now) and
    time_from_start values, and comes to rest at its end: a default JTC accepts it even with velocities."""
    params(controller__fields=["positions", "velocities"])
    qs = [HOME + k * np.array([0.01, 0.01, 0.01, 0.005, 0.005]) for k in range(4)]
    box = h.collect(JointTrajectory, "controller/joint_trajectory")
    h.spin_for(2 * SUBSCRIBER_CHECK_PERIOD)          # the node's cached "anyone subscribed?" answer expires
    n = len(box)
    h.publish("target/trajectory", plan(qs))
    out = h.wait_new(box, n)[-1]
    assert validate_trajectory_msg(out, POSITION_JTC, 1e9) is None
    assert len(out.points) == 4 and (out.header.stamp.sec, out.header.stamp.nanosec) == (0, 0)
    for k, (p, q) in enumerate(zip(out.points, qs)):
        assert p.time_from_start.sec == 0 and abs(p.time_from_start.nanosec - 100_000_000 * (k + 1)) <= 1
        np.testing.assert_allclose(p.positions, independent_actuators(GEOM, q), atol=1e-12)
        expected = np.zeros(5) if k == 3 else Trajectory(GEOM, q, QD, QDD).actuator_rates()
        np.testing.assert_allclose(p.velocities, expected, atol=1e-8)
