"""target/tool_path on a calibrated machine, through DDS: the inverse node (started with a parameter file that
`upu5dof calibrate` wrote) plans a tool path whose last set-point's readings put the tool tip, on the independent
true machine (test/machine_truth.py) built from the same parameters, on the commanded tip with the commanded axis;
the nominal closed form projected by the calibrated IK (what the node did before) would miss it by about the
calibration errors; an axis beyond the angle limits is refused with the pose index. The tip and axis of a measured
frame are computed here (the tool sits in the measured frame)."""
import numpy as np
import pytest
import rclpy
import yaml
from calibration_oracles import random_errors, true_mode, truth_of
from rclpy.parameter import Parameter
from ros_harness import Harness
from scipy.spatial.transform import Rotation
from std_srvs.srv import SetBool, Trigger

from upu5dof_ros.cli_calibrate import calibrated_file
from upu5dof_ros.config import load_settings
from upu5dof_ros.core.calibration.model import CalibratedModel
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.core.tool_kinematics import tool_inverse
from upu5dof_ros.nodes.inverse.node import InverseNode

from inverse_harness import set_params
from test_tool_path import AXES, OFFSET, TIPS, AXIS, planned, refused, to_base, tool_path_msg

#: The tip and axis on the true machine (m, rad): the solve meets them to ~1e-13, the true FK to ~1e-11.
TOL = 1e-9


@pytest.fixture(scope="module")
def machine(tmp_path_factory):
    model = CalibratedModel(Geometry(), random_errors(np.random.default_rng(28)))
    path = tmp_path_factory.mktemp("cal") / "calibrated.yaml"
    path.write_text(yaml.safe_dump(calibrated_file(None, model)))
    assert load_settings(path).calibration is not None
    return path, model, truth_of(model)


@pytest.fixture(scope="module")
def h(machine):
    rclpy.init()
    harness = Harness(InverseNode(cli_args=["--ros-args", "--params-file", str(machine[0])]))
    yield harness
    harness.close()
    rclpy.shutdown()


@pytest.fixture(autouse=True)
def fresh(h):
    h.call(SetBool, "/upu5dof_inverse/enable", SetBool.Request(data=True))
    set_params(h, [Parameter("constraint_policy", value="reject")])
    h.call(Trigger, "/upu5dof_inverse/reset", Trigger.Request())
    yield


def tool_of(T):
    """(tip, axis) of a measured frame T (4, 4)."""
    return T[:3, 3] + T[:3, :3] @ OFFSET, T[:3, :3] @ AXIS


def test_a_calibrated_tool_path_puts_the_true_tip_on_the_commanded_tip(h, machine):
    _, model, truth = machine
    cmd, out = planned(h, lambda: h.publish("target/tool_path", tool_path_msg()))
    readings = np.array(cmd.points[-1].positions)                      # at rest at the last pose
    np.testing.assert_allclose(out.points[-1].positions, readings, atol=1e-12)
    p, n = to_base(TIPS[-1], AXES[-1])
    modes = model.forward(readings)
    T = true_mode(truth, readings, modes.passive[modes.nearest(p)])    # the true machine from the nearest mode
    tip, axis = tool_of(T)
    assert np.linalg.norm(tip - p) <= TOL, tip - p
    assert np.linalg.norm(np.cross(axis, n)) <= TOL and axis @ n > 0.0
    # before: the nominal closed form's pose projected onto the calibrated pose set by the calibrated IK
    geom = Geometry()
    tool = load_settings(machine[0]).bodies.tool
    old = model.inverse(*q_to_position_quaternion(geom, tool_inverse(geom, tool, p, n)))
    R = Rotation.from_quat(old.quaternion).as_matrix()
    assert np.linalg.norm(old.position + R @ OFFSET - p) > 2e-5


def test_an_axis_beyond_the_angle_limits_is_refused_on_the_calibrated_machine(h):
    tips, tilted = TIPS.copy(), AXES.copy()
    tips[1] = [0.10, -0.10, 0.05]
    tilted[1] = [0.0, -np.sin(0.65), np.cos(0.65)]                      # 0.65 rad about the part's x
    message = refused(h, tool_path_msg(tips, tilted), "tool path pose 1: ")
    assert "beta = 0.6" in message and "outside [-0.6, 0.6] rad" in message, message
