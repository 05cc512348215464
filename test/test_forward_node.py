"""upu5dof_forward through real DDS, and the IK -> FK loopback (inverse node's command piped into the forward node)."""
import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.srv import SelfTest
from geometry_msgs.msg import AccelStamped, PoseArray, PoseStamped, TwistStamped
from helpers import GEOM, Trajectory
from ros_harness import Harness
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint, MultiDOFJointTrajectory

from upu5dof_ros.core.forward import forward_displacement
from upu5dof_ros.core.inverse import actuator_positions
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.nodes.forward.node import ForwardNode
from upu5dof_ros.nodes.inverse.node import InverseNode
from upu5dof_ros.nodes.common.messages import duration, fill_pose, fill_twist

HOME = np.array([0.15, 0.0, 0.2, 0.0, 1.1])
NAMES = ["r1", "r2", "r3", "alpha", "lambda"]


@pytest.fixture(scope="module")
def h():
    rclpy.init()
    fwd = ForwardNode()
    inv = InverseNode(cli_args=["--ros-args", "-r", "actuator/command:=actuator/trajectory"])
    harness = Harness(fwd, inv)
    yield harness
    harness.close()
    rclpy.shutdown()


@pytest.fixture(autouse=True)
def fresh(h):
    h.call(Trigger, "/upu5dof_forward/reset", Trigger.Request())
    h.call(Trigger, "/upu5dof_inverse/reset", Trigger.Request())


def joint_state(act, vel=None, order=(4, 2, 0, 3, 1), extra=True, stamp=3):
    msg = JointState()
    msg.header.stamp = Time(sec=stamp)
    msg.name = [NAMES[k] for k in order] + (["gripper"] if extra else [])
    msg.position = [float(act[k]) for k in order] + ([9.9] if extra else [])
    if vel is not None:
        msg.velocity = [float(vel[k]) for k in order] + ([0.0] if extra else [])
    return msg


def pose_of(msg):
    p, o = msg.position, msg.orientation
    return np.array([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w])


def vec6(t):
    return np.array([t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z])


def send_state(h, msg, timeout=5.0):
    box = h.collect(PoseStamped, "platform/pose")
    n = len(box)
    h.publish("joint_states", msg)
    return h.wait_new(box, n, timeout)[-1]


def expect_rejection(h, topic, msg, match):
    poses, diags = h.collect(PoseStamped, "platform/pose"), h.collect(DiagnosticArray, "/diagnostics")
    n_p, n_d = len(poses), len(diags)
    h.publish(topic, msg)

    def seen():
        return any(d.status[0].level == b"\x02" and match in d.status[0].message for d in diags[n_d:]
                   if "upu5dof_forward" in d.status[0].name)
    assert h.spin_until(seen, 5.0), f"no ERROR diagnostics containing {match!r}"
    h.spin_for(0.1)
    assert len(poses) == n_p


def test_joint_state_gives_pose_twist_and_all_modes(h):
    tr = Trajectory(GEOM, HOME, [0.1, -0.05, 0.08, 0.02, -0.01], np.zeros(5))
    twists, modes = h.collect(TwistStamped, "platform/twist"), h.collect(PoseArray, "platform/assembly_modes")
    n_t, n_m = len(twists), len(modes)
    out = send_state(h, joint_state(actuator_positions(GEOM, HOME), tr.actuator_rates(), stamp=11))
    assert out.header.stamp.sec == 11 and out.header.frame_id == "base_link"
    pos, quat = pose_of(out.pose)
    ref_pos, ref_quat = q_to_position_quaternion(GEOM, HOME)
    np.testing.assert_allclose(pos, ref_pos, atol=1e-9)
    np.testing.assert_allclose(quat, ref_quat, atol=1e-9)
    assert h.spin_until(lambda: len(twists) > n_t and len(modes) > n_m)
    np.testing.assert_allclose(vec6(twists[-1].twist), tr.twist(), atol=1e-8)   # finite-difference twist
    assert len(modes[-1].poses) == forward_displacement(GEOM, actuator_positions(GEOM, HOME)).count


def test_nan_velocities_from_joint_state_broadcaster_give_the_pose_without_a_twist(h):
    """Regression: position-only hardware makes joint_state_broadcaster send NaN velocities and efforts;
    the whole message was refused. Now the pose is published, the twist left out, and diagnostics say why."""
    twists, diags = h.collect(TwistStamped, "platform/twist"), h.collect(DiagnosticArray, "/diagnostics")
    n_t = len(twists)
    msg = joint_state(actuator_positions(GEOM, HOME), np.full(5, np.nan), stamp=21)
    msg.effort = [float("nan")] * len(msg.name)
    out = send_state(h, msg)
    pos, _ = pose_of(out.pose)
    np.testing.assert_allclose(pos, q_to_position_quaternion(GEOM, HOME)[0], atol=1e-9)
    assert h.spin_until(lambda: any("no velocity for r1, r2, r3, alpha, lambda (NaN)" in d.status[0].message
                                    for d in diags if "upu5dof_forward" in d.status[0].name), 3.0)
    assert len(twists) == n_t
    vel = np.full(5, 0.01)
    vel[3] = np.nan                                                 # one missing rate is enough to drop the twist
    send_state(h, joint_state(actuator_positions(GEOM, HOME), vel, stamp=22))
    h.spin_for(0.2)
    assert len(twists) == n_t


@pytest.mark.parametrize("msg, match", [
    (JointState(name=NAMES, position=[1.1, 1e300, 1.1, 0.1, 0.1]), "r2 = 1e+300 m is implausible"),
    (joint_state([1.1, 1.1, 1.1, 0.1, 0.1], order=(0, 1, 2, 3), extra=False), "lacks joint(s) lambda"),
    (JointState(name=NAMES, position=[1.1, 1.1, 1.1, 0.1]), "has 4 values for 5 names"),
    (JointState(name=NAMES, position=[1.1, 1.1, 1.1, 0.1, 0.1], velocity=[0.0]), "velocity has 1 values"),
    (JointState(name=NAMES, position=[1.1, 1.1, 1.1, 0.1, 0.1], velocity=[0.0, float("inf"), 0, 0, 0]),
     "velocity contains NaN or Inf"),
    (JointState(name=NAMES, position=[1.1, np.nan, 1.1, 0.1, 0.1]), "NaN or Inf"),
    (JointState(name=NAMES, position=[0.1, 0.1, 3.0, 0.2, 0.1]), "no forward-kinematics solution"),
    (JointState(name=NAMES, position=[1.2, 1.1, 1.2, 0.0, 0.0]), "continuum"),
    (JointState(name=NAMES), "no positions"),
])
def test_bad_joint_states_rejected_then_next_served(h, msg, match):
    expect_rejection(h, "joint_states", msg, match)
    send_state(h, joint_state(actuator_positions(GEOM, HOME)))


def test_branch_jump_is_an_error_until_reset(h):
    send_state(h, joint_state(actuator_positions(GEOM, HOME)))
    far = np.array([-0.3, 0.3, -0.3, 0.15, 1.2])                          # all its modes are far from HOME
    expect_rejection(h, "joint_states", joint_state(actuator_positions(GEOM, far)), "branch jump")
    h.call(Trigger, "/upu5dof_forward/reset", Trigger.Request())
    pos, _ = pose_of(send_state(h, joint_state(actuator_positions(GEOM, far))).pose)
    np.testing.assert_allclose(pos, q_to_position_quaternion(GEOM, far)[0], atol=1e-9)


def test_other_branch_never_chosen_along_a_motion(h):
    """Streaming a smooth motion, every published pose is the commanded branch (not the mirror-like one)."""
    t = np.linspace(0, 1, 25)
    qs = np.column_stack([0.15 + 0.1 * t, 0.1 * np.sin(3 * t), 0.2 - 0.1 * t, 0.05 * t, 1.1 + 0.05 * t])
    for q in qs:
        pos, _ = pose_of(send_state(h, joint_state(actuator_positions(GEOM, q))).pose)
        np.testing.assert_allclose(pos, q_to_position_quaternion(GEOM, q)[0], atol=1e-9)


def test_non_monotonic_actuator_trajectory_rejected(h):
    msg = JointTrajectory(joint_names=NAMES)
    act = actuator_positions(GEOM, HOME).tolist()
    msg.points = [JointTrajectoryPoint(positions=act, time_from_start=duration(t)) for t in (0.5, 0.5)]
    expect_rejection(h, "actuator/trajectory", msg, "is not after point 0")


def test_ik_fk_loopback_returns_pose_twist_and_acceleration(h):
    """target/pose + twist + accel -> inverse node -> actuator/command (remapped to actuator/trajectory) ->
    forward node -> platform/trajectory, platform/pose, platform/twist and platform/accel equal the targets."""
    tr = Trajectory(GEOM, HOME, [0.1, -0.05, 0.08, 0.02, -0.01], [-0.05, 0.04, 0.02, -0.01, 0.01])
    V, A = tr.twist(), tr.accel()
    tw = TwistStamped()
    tw.header.frame_id = "base_link"
    fill_twist(tw.twist, V)
    ac = AccelStamped()
    fill_twist(ac.accel, A)
    h.publish("target/twist", tw)
    h.publish("target/accel", ac)
    h.spin_for(0.2)
    plans, accels = h.collect(MultiDOFJointTrajectory, "platform/trajectory"), h.collect(AccelStamped, "platform/accel")
    n_p, n_a = len(plans), len(accels)
    target = PoseStamped()
    target.header.stamp, target.header.frame_id = Time(sec=5, nanosec=77), "base_link"
    pos, quat = q_to_position_quaternion(GEOM, HOME)
    fill_pose(target.pose, pos, quat)
    h.publish("target/pose", target)
    out = h.wait_new(plans, n_p)[-1]
    assert out.header.stamp.sec == 5 and out.header.stamp.nanosec == 77
    pt = out.points[0]
    tf = pt.transforms[0]
    np.testing.assert_allclose([tf.translation.x, tf.translation.y, tf.translation.z], pos, atol=1e-9)
    np.testing.assert_allclose([tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w], quat, atol=1e-9)
    np.testing.assert_allclose(vec6(pt.velocities[0]), V, atol=1e-9)
    np.testing.assert_allclose(vec6(pt.accelerations[0]), A, atol=1e-8)
    assert h.spin_until(lambda: len(accels) > n_a)
    np.testing.assert_allclose(vec6(accels[-1].accel), A, atol=1e-8)


def test_self_test_service_passes(h):
    res = h.call(SelfTest, "/upu5dof_forward/self_test", SelfTest.Request(), timeout=20)
    assert res.passed == b"\x01" and all(s.level == b"\x00" for s in res.status)


def test_platform_joint_states_draw_a_closed_mechanism(h):
    """platform/joint_states carries every URDF joint; loaded with yourdfpy (independent of the package), the
    printed URDF at those values puts each SPS rod end on its platform ball joint (1e-9 m) and the platform link
    at platform/pose: what robot_state_publisher will draw."""
    import io

    yourdfpy = pytest.importorskip("yourdfpy")
    from helpers import independent_actuators, pose_elementary
    from upu5dof_ros.config import load_settings
    from upu5dof_ros.core.pose import matrix_from_quaternion
    from upu5dof_ros.description import urdf
    from upu5dof_ros.nodes.common.node_base import SUBSCRIBER_CHECK_PERIOD

    settings = load_settings()
    robot = yourdfpy.URDF.load(io.StringIO(urdf(settings)), build_scene_graph=True, load_meshes=False)
    box = h.collect(JointState, "platform/joint_states")
    h.wait_for_subscribers("platform/joint_states", JointState)
    h.spin_for(2 * SUBSCRIBER_CHECK_PERIOD)          # the node's cached "anyone subscribed?" answer expires
    for q in (HOME, HOME + np.array([0.1, -0.05, 0.08, 0.02, -0.03])):
        n = len(box)
        pose = send_state(h, joint_state(independent_actuators(GEOM, q), stamp=11))
        js = h.wait_new(box, n)[-1]
        assert js.header.stamp.sec == 11 and js.header.frame_id == "base_link"
        assert set(js.name) == set(robot.actuated_joint_names) and len(js.name) == len(js.position)
        robot.update_cfg(dict(zip(js.name, js.position)))
        position, quat = pose_of(pose.pose)
        T = robot.get_transform("platform", "base_link")
        np.testing.assert_allclose(T[:3, 3], position, atol=1e-9)
        np.testing.assert_allclose(T[:3, :3], matrix_from_quaternion(quat), atol=1e-9)
        o, R = pose_elementary(GEOM, q)
        for i, leg in ((0, 1), (2, 3)):
            tip = robot.get_transform(f"sps{leg}_rod", "base_link")[:3, 3]
            np.testing.assert_allclose(tip, o + R @ GEOM.platform_joints[i], atol=1e-9)
