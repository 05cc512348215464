"""The forward node's following error: measured joint_states against the inverse node's
actuator/setpoint, joints matched by name, the set-point in effect at the measurement's stamp; beyond
limits.following_error ERROR on /diagnostics naming the actuator and its error, and with
motion.stop_on_following_error a stop request on emergency_stop, which the inverse node latches."""
import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from ros_harness import Harness
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from upu5dof_ros.core.inverse import actuator_positions
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.nodes.forward.node import ForwardNode
from upu5dof_ros.nodes.inverse.node import InverseNode
from upu5dof_ros.nodes.common.messages import fill_pose

GEOM = Geometry(1.0, 0.6)
HOME = np.array([0.15, 0.0, 0.2, 0.0, 1.1])
X_HOME = actuator_positions(GEOM, HOME)
NAMES = ["r1", "r2", "r3", "alpha", "lambda"]
TIMEOUT = 0.5                                              # input_timeout: a set-point older than this is no reference


@pytest.fixture(scope="module")
def h():
    rclpy.init()
    harness = Harness(ForwardNode(), InverseNode())
    yield harness
    harness.close()
    rclpy.shutdown()


@pytest.fixture(autouse=True)
def fresh(h):
    set_stop_flag(h, False)
    h.spin_until(lambda: h.nodes[1].stop.state != "braking", 5.0)
    for node in ("upu5dof_forward", "upu5dof_inverse"):
        assert h.call(Trigger, f"/{node}/reset", Trigger.Request()).success
    yield


def set_stop_flag(h, value):
    req = SetParameters.Request(parameters=[Parameter("motion.stop_on_following_error", value=value)
                                            .to_parameter_msg()])
    assert h.call(SetParameters, "/upu5dof_forward/set_parameters", req).results[0].successful


def joints(x, stamp, order=(0, 1, 2, 3, 4)):
    msg = JointState(name=[NAMES[k] for k in order], position=[float(x[k]) for k in order])
    msg.header.stamp = Time(sec=int(stamp), nanosec=int(round((stamp % 1) * 1e9)))
    return msg


def send_setpoint(h, x, stamp):
    """actuator/setpoint (names in another order than joint_names: matched by name), seen by the forward node."""
    monitor = h.nodes[0].following
    n = len(monitor._setpoints)
    h.publish("actuator/setpoint", joints(x, stamp, order=(4, 3, 2, 1, 0)))
    assert h.spin_until(lambda: len(monitor._setpoints) > n or len(monitor._setpoints) == monitor._setpoints.maxlen,
                        5.0)


def measure(h, x, stamp):
    """joint_states x, stamped; returns the forward node's (level, message) once it has served the message."""
    poses = h.collect(PoseStamped, "platform/pose")
    n = len(poses)
    h.publish("joint_states", joints(x, stamp))
    h.wait_new(poses, n)
    return h.nodes[0].status.summary()[:2]


def forward_errors(diags, start):
    return [d.status[0].message for d in diags[start:] if d.status and "upu5dof_forward" in d.status[0].name
            and d.status[0].level == b"\x02"]


def test_a_measurement_beyond_the_limit_raises_error_naming_the_actuator_and_its_error(h):
    diags, stops = h.collect(DiagnosticArray, "/diagnostics"), h.collect(Bool, "emergency_stop")
    nd = len(diags)
    send_setpoint(h, X_HOME, 100.0)
    assert measure(h, X_HOME + [0.004, -0.004, 0.0, 0.019, -0.019], 100.01)[0] != "ERROR"  # within 5 mm, 20 mrad
    level, message = measure(h, X_HOME - [0.0, 0.006, 0.0, 0.0, 0.0], 100.02)                # r2 6 mm behind
    assert level == "ERROR" and message == "following error (set-point - measured): r2 6 mm (limit 5 mm)"
    assert h.spin_until(lambda: message in forward_errors(diags, nd), 3.0)                   # at once, not at 1 Hz
    level, message = measure(h, X_HOME + [0.0, 0.0, 0.0, 0.03, 0.0], 100.03)
    assert message == "following error (set-point - measured): alpha -30 mrad (limit 20 mrad)"
    values = dict(h.nodes[0].status.summary()[2])
    np.testing.assert_allclose([float(v) for v in values["following_error"].split()], [0, 0, 0, -0.03, 0], atol=1e-9)
    assert values["following_error_excursions"] == 1                                        # one excursion so far
    assert measure(h, X_HOME, 100.04)[0] != "ERROR"                                          # back: the alarm ends
    h.spin_for(0.2)
    assert not stops                                                                         # no stop requested


def test_the_set_point_compared_is_the_one_in_effect_at_the_measurements_stamp(h):
    send_setpoint(h, X_HOME, 200.0)
    send_setpoint(h, X_HOME + [0.01, 0.0, 0.0, 0.0, 0.0], 201.0)
    assert measure(h, X_HOME, 200.5)[0] != "ERROR"                       # 200.5 s: the first one was in effect
    assert measure(h, X_HOME, 201.5)[1].endswith("r1 10 mm (limit 5 mm)")      # 201.5 s: the second one
    assert measure(h, X_HOME + [0.01, 0.0, 0.0, 0.0, 0.0], 50.0)[0] != "ERROR"    # older than all: the latest


def test_an_old_set_point_is_no_reference(h):
    send_setpoint(h, X_HOME, 300.0)
    assert measure(h, X_HOME + [0.01, 0.0, 0.0, 0.0, 0.0], 300.1)[0] == "ERROR"
    monitor = h.nodes[0].following
    h.spin_until(lambda: monitor.reference((300, 0)) is None, TIMEOUT + 2.0)   # input_timeout passed
    assert measure(h, X_HOME + [0.01, 0.0, 0.0, 0.0, 0.0], 300.2)[0] != "ERROR"  # (a plan, or a stream long ended)


def test_with_stop_on_following_error_the_inverse_node_stops(h):
    inverse, stops = h.nodes[1], h.collect(Bool, "emergency_stop")
    set_stop_flag(h, True)
    target = PoseStamped()
    target.header.frame_id = "base_link"
    fill_pose(target.pose, *q_to_position_quaternion(GEOM, HOME))
    monitor = h.nodes[0].following
    n = len(monitor._setpoints)
    h.publish("target/pose", target)                                  # the inverse node's set-point, to the forward
    assert h.spin_until(lambda: len(monitor._setpoints) > n, 5.0)
    for k in range(3):                                                # one excursion: one request
        measure(h, X_HOME + [0.0, 0.0, 0.012, 0.0, 0.0], 400.0 + k)
    assert h.spin_until(lambda: inverse.stop.state == "holding", 5.0)
    assert inverse.stop.cause == "emergency_stop"
    h.spin_for(0.2)
    assert [s.data for s in stops] == [True]
    assert h.nodes[0].status.summary()[1].endswith("r3 -12 mm (limit 5 mm)")
