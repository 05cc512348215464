"""Calibration: both nodes on a calibrated machine, through real DDS, started with a parameter file that
`upu5dof calibrate` wrote (the calibration.* block): upu5dof_forward publishes the calibrated machine's measured
frame and the calibrated URDF's joint values; upu5dof_inverse commands the readings that put the measured frame at
a target pose, refuses a pose off the calibrated 5-D pose set under 'reject' and projects it under 'project'.
The expected values come from the independent true machine (test/machine_truth.py) built from the same parameters."""
import io

import numpy as np
import pytest
import rclpy
import yaml
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from machine_truth import TrueMachine
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from ros_harness import Harness
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from upu5dof_ros.cli_calibrate import calibrated_file
from upu5dof_ros.config import load_settings
from upu5dof_ros.core.calibration import parameters as table
from upu5dof_ros.core.calibration.model import CalibratedModel
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.nodes.forward.node import ForwardNode
from upu5dof_ros.nodes.inverse.node import InverseNode
from upu5dof_ros.nodes.common.messages import fill_pose

NAMES = ["r1", "r2", "r3", "alpha", "lambda"]
HOME = np.array([0.15, 0.0, 0.2, 0.0, 1.1])


def truth_of(model: CalibratedModel) -> TrueMachine:
    """The independent machine with the calibrated model's screws, frame, balls and offsets."""
    axes, points = model.screws
    H = np.eye(4)
    H[:3] = model.home
    base_balls, home_balls = model.balls
    Hi = np.linalg.inv(H)
    return TrueMachine(axes=axes.copy(), points=points.copy(), home=H, base_balls=base_balls.copy(),
                       platform_balls=(Hi[:3, :3] @ home_balls.T).T + Hi[:3, 3], offsets=model.offsets.copy())


@pytest.fixture(scope="module")
def machine(tmp_path_factory):
    rng = np.random.default_rng(19)
    p = np.where(np.array([u == "rad" for u in table.UNITS]), np.radians(0.1), 1e-3) * rng.standard_normal(table.SIZE)
    model = CalibratedModel(Geometry(), p)
    path = tmp_path_factory.mktemp("cal") / "calibrated.yaml"
    path.write_text(yaml.safe_dump(calibrated_file(None, model)))
    assert load_settings(path).calibration is not None
    return path, model, truth_of(model)


@pytest.fixture(scope="module")
def h(machine):
    path = str(machine[0])
    rclpy.init()
    harness = Harness(ForwardNode(cli_args=["--ros-args", "--params-file", path]),
                      InverseNode(cli_args=["--ros-args", "--params-file", path]))
    yield harness
    harness.close()
    rclpy.shutdown()


def true_frame(truth: TrueMachine, readings, q):
    """The true machine's measured frame for readings, in the mode nearest the nominal pose q."""
    o = solve_inverse(Geometry(), q).ik.o
    return min(truth.forward(readings), key=lambda T: np.linalg.norm(T[:3, 3] - o))


def readings_at(q):
    return solve_inverse(Geometry(), q).actuators


def test_forward_node_publishes_the_calibrated_measured_frame(h, machine):
    _, _, truth = machine
    poses = h.collect(PoseStamped, "platform/pose")
    joints = h.collect(JointState, "platform/joint_states")
    for k, q in enumerate([HOME, HOME + [0.05, -0.04, 0.03, 0.02, -0.03]]):
        act = readings_at(q)
        n, m = len(poses), len(joints)
        h.publish("joint_states", JointState(name=NAMES, position=act.tolist(), header=_header(k + 1)))
        msg = h.wait_new(poses, n)[-1].pose
        T = true_frame(truth, act, q)
        np.testing.assert_allclose([msg.position.x, msg.position.y, msg.position.z], T[:3, 3], atol=1e-9)
        R = Rotation.from_quat([msg.orientation.x, msg.orientation.y, msg.orientation.z, msg.orientation.w])
        np.testing.assert_allclose(R.as_matrix(), T[:3, :3], atol=1e-9)
        js = h.wait_new(joints, m)[-1]
        values = dict(zip(js.name, js.position))
        assert [values[n] for n in NAMES] == pytest.approx(act.tolist(), abs=1e-12)   # URDF values are readings
        assert np.isfinite(list(values.values())).all()


def test_calibrated_urdf_puts_the_platform_frame_at_the_true_measured_frame(machine):
    yourdfpy = pytest.importorskip("yourdfpy")
    from upu5dof_ros.description import calibrated_joint_values, urdf
    path, model, truth = machine
    settings = load_settings(path)
    robot = yourdfpy.URDF.load(io.StringIO(urdf(settings)), build_scene_graph=True, load_meshes=False)
    for q in (HOME, HOME + [-0.1, 0.05, 0.1, -0.03, 0.05]):
        act = readings_at(q)
        T = true_frame(truth, act, q)
        modes = model.forward(act)
        k = modes.nearest(T[:3, 3])
        robot.update_cfg(calibrated_joint_values(settings, act, modes.passive[k]))
        np.testing.assert_allclose(robot.get_transform(settings.platform_frame, settings.base_frame), T, atol=1e-9)
        a = (T[:3, :3] @ truth.platform_balls.T).T + T[:3, 3]       # the true platform balls
        for i, leg in ((0, 1), (1, 3)):
            tip = robot.get_transform(f"sps{leg}_rod", settings.base_frame)[:3, 3]
            np.testing.assert_allclose(tip, a[i], atol=1e-9)


def _header(sec):
    msg = PoseStamped().header
    msg.stamp, msg.frame_id = Time(sec=sec), "base_link"
    return msg


def _target(T, stamp=1):
    msg = PoseStamped(header=_header(stamp))
    fill_pose(msg.pose, T[:3, 3], Rotation.from_matrix(T[:3, :3]).as_quat())
    return msg


def _policy(h, name):
    req = SetParameters.Request(parameters=[Parameter("constraint_policy", value=name).to_parameter_msg()])
    assert h.call(SetParameters, "/upu5dof_inverse/set_parameters", req).results[0].successful


def test_inverse_node_commands_the_readings_of_a_true_pose_and_refuses_one_off_the_pose_set(h, machine):
    _, _, truth = machine
    cmds = h.collect(JointTrajectory, "actuator/command")
    diags = h.collect(DiagnosticArray, "/diagnostics")
    _policy(h, "reject")
    q = HOME + [0.04, 0.03, -0.05, 0.01, 0.02]
    act = readings_at(q)
    T = true_frame(truth, act, q)                      # a pose the built machine reaches with these readings
    n = len(cmds)
    h.publish("target/pose", _target(T))
    cmd = h.wait_new(cmds, n)[-1]
    got = dict(zip(cmd.joint_names, cmd.points[0].positions))
    np.testing.assert_allclose([got[k] for k in NAMES], act, atol=1e-9)
    # 0.1 mm off the pose set: refused under 'reject' with the reason, projected under 'project'
    off = T.copy()
    off[:3, 3] += [1e-4, 0.0, 0.0]
    n, nd = len(cmds), len(diags)
    h.publish("target/pose", _target(off, 2))
    assert h.spin_until(lambda: any(d.status and "off the calibrated machine's 5-D pose set" in d.status[0].message
                                    for d in diags[nd:]), 5.0)
    h.spin_for(0.1)
    assert len(cmds) == n
    _policy(h, "project")
    h.publish("target/pose", _target(off, 3))
    cmd = h.wait_new(cmds, n)[-1]
    readings = np.array([dict(zip(cmd.joint_names, cmd.points[0].positions))[k] for k in NAMES])
    reached = true_frame(truth, readings, q)
    assert 0.0 < np.linalg.norm(reached[:3, 3] - off[:3, 3]) <= 1.0e-4 + 1e-9
    _policy(h, "reject")


def test_a_calibration_changed_at_run_time_takes_effect_and_a_bad_one_is_refused(h, machine):
    """`ros2 param set /upu5dof_forward calibration.offsets ...`: the next platform/pose is the new machine's (the
    independent truth of the changed parameters); a value of the wrong length is refused with its reason and the
    machine stays as it was."""
    path, model, _ = machine
    p = model.errors.copy()
    p[table.SLICES["offsets"]] += [2e-3, -1e-3, 1e-3, 2e-3, -2e-3]
    changed = CalibratedModel(Geometry(), p)
    poses = h.collect(PoseStamped, "platform/pose")
    act = readings_at(HOME)

    def set_offsets(value):
        req = SetParameters.Request(parameters=[Parameter("calibration.offsets", value=value).to_parameter_msg()])
        return h.call(SetParameters, "/upu5dof_forward/set_parameters", req).results[0]

    try:
        assert set_offsets([float(x) for x in p[table.SLICES["offsets"]]]).successful
        n = len(poses)
        h.publish("joint_states", JointState(name=NAMES, position=act.tolist(), header=_header(20)))
        got = h.wait_new(poses, n)[-1].pose.position
        T = true_frame(truth_of(changed), act, HOME)
        np.testing.assert_allclose([got.x, got.y, got.z], T[:3, 3], atol=1e-9)
        bad = set_offsets([1e-3, 0.0])
        assert not bad.successful and "calibration.offsets" in bad.reason
    finally:
        assert set_offsets([float(x) for x in model.errors[table.SLICES["offsets"]]]).successful
