"""The clocks and stamps a ROS stack relies on, through real DDS: the simulator steps whatever
use_sim_time says, stamps with wall time unless it publishes /clock, keeps its state and time across parameter
changes and resets (time never runs backwards), the forward node's /tf can be switched off, and a pose-only stream is
healthy on /diagnostics. Each test here failed on the code as it was before these fixes."""
import time
from pathlib import Path

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import Log
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from ros_harness import Harness
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from upu5dof_ros.config import load_settings, read_parameter_file
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.nodes.sim.node import SimNode

EXAMPLE = Path(__file__).resolve().parent.parent / "msg_config" / "upu5dof_dynamics_example.yaml"
SETTINGS = load_settings(EXAMPLE)
MASS_PARAMS = [Parameter(k, value=v) for k, v in read_parameter_file(EXAMPLE).items()]
HOME_X = solve_inverse(SETTINGS.geometry, np.array(SETTINGS.home)).actuators
#: An actuator state away from home, held by a position command (r2 4 cm longer, alpha and lambda turned).
AWAY_X = HOME_X + np.array([0.0, 0.04, 0.0, 0.05, -0.04])
assert np.abs(AWAY_X - HOME_X).max() >= 0.05


@pytest.fixture(scope="module")
def h():
    rclpy.init()
    harness = Harness()
    yield harness
    harness.close()
    rclpy.shutdown()


def stamp_s(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def clock_s(msg: Clock) -> float:
    return msg.clock.sec + msg.clock.nanosec * 1e-9


class Running:
    """A node added to the harness' executor for the length of a with-block."""

    def __init__(self, h, node):
        self.h, self.node = h, node

    def __enter__(self):
        self.h.executor.add_node(self.node)
        return self.node

    def __exit__(self, *exc):
        self.h.executor.remove_node(self.node)
        self.node.destroy_node()


def set_params(h, node_name: str, params):
    req = SetParameters.Request(parameters=[p.to_parameter_msg() for p in params])
    return h.call(SetParameters, f"{node_name}/set_parameters", req).results


def test_use_sim_time_with_its_own_clock_still_steps_and_publishes(h):
    """Regression: with use_sim_time (the usual `/**: use_sim_time: true` bring-up) and sim.publish_clock, the
    stepping timer waited for the /clock that only the simulator itself publishes: nothing came out at all."""
    sim = SimNode(namespace="/simtime", parameter_overrides=MASS_PARAMS + [
        Parameter("use_sim_time", value=True), Parameter("sim.publish_clock", value=True)])
    with Running(h, sim):
        states, clocks = h.collect(JointState, "/simtime/joint_states"), h.collect(Clock, "/clock")
        assert h.spin_until(lambda: len(states) >= 30 and len(clocks) >= 30, 6.0), (len(states), len(clocks))
        t = [clock_s(c) for c in clocks]
        assert np.all(np.diff(t) > 0.0)
        # outputs are stamped with the simulated time they publish, which the node's own clock follows
        assert stamp_s(states[-1]) == pytest.approx(sim.machine.t, abs=0.05)
        assert sim.get_clock().now().nanoseconds * 1e-9 == pytest.approx(sim.machine.t, abs=0.1)


def test_without_clock_outputs_are_stamped_with_wall_time(h):
    """Regression: with the defaults (no /clock) joint_states carried the simulated time (seconds after 1970)
    among nodes on wall time, so robot_state_publisher would stamp TF near 1970."""
    sim = SimNode(namespace="/walltime", parameter_overrides=MASS_PARAMS)
    with Running(h, sim):
        states = h.collect(JointState, "/walltime/joint_states")
        assert h.spin_until(lambda: len(states) >= 20, 5.0)
        now = time.time()
        got = np.array([stamp_s(s) for s in states])
        assert np.all(np.abs(got - now) < 5.0), (got[-1], now)
        assert np.all(np.diff(got) >= 0.0)
        # a trajectory stamped in that time base starts then: 0.3 s from now, on the simulated clock too
        from builtin_interfaces.msg import Duration, Time
        from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint
        ns = sim.get_clock().now().nanoseconds + 300_000_000
        msg = JointTrajectory(joint_names=list(SETTINGS.joint_names), points=[
            JointTrajectoryPoint(positions=AWAY_X.tolist(), time_from_start=Duration(sec=0, nanosec=500_000_000))])
        msg.header.stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        t_sent = sim.machine.t
        h.publish("/walltime/controller/joint_trajectory", msg)
        assert h.spin_until(lambda: sim.spline is not None, 3.0)
        assert sim.spline.knots[0] == pytest.approx(t_sent + 0.3, abs=0.05)
        assert sim.spline.knots[-1] - sim.spline.knots[0] == pytest.approx(0.5, abs=1e-9)


def rosout_lines(h, node_name: str):
    box = h.collect(Log, "/rosout")
    return lambda: [(r.level, r.msg) for r in box if r.name.endswith(node_name)]


def test_parameter_changes_keep_the_state_and_time_never_runs_backwards(h):
    """Regression: any parameter change (even marker_rate) rebuilt the machine at home and restarted its time at
    0, so /clock jumped backwards. Now gains, limits, rates and markers apply to the running machine; a new
    geometry resets it to home with a WARN, and the time goes on; so does ~/reset."""
    name = "/keep/upu5dof_sim"
    sim = SimNode(namespace="/keep", parameter_overrides=MASS_PARAMS + [Parameter("sim.publish_clock", value=True)])
    with Running(h, sim):
        states, clocks = h.collect(JointState, "/keep/joint_states"), h.collect(Clock, "/clock")
        first_clock = len(clocks)                          # (the box also holds earlier tests' simulators)
        logs = rosout_lines(h, "keep.upu5dof_sim")
        assert h.spin_until(lambda: len(states) > 5, 5.0)
        h.publish("/keep/sim/set_state", JointState(name=list(SETTINGS.joint_names), position=AWAY_X.tolist()))
        assert h.spin_until(lambda: np.abs(sim.machine.positions - AWAY_X).max() < 1e-3, 3.0)
        h.publish("/keep/controller/commands", Float64MultiArray(data=AWAY_X.tolist()))
        assert h.spin_until(lambda: sim.command is not None, 3.0)
        h.spin_for(0.2)
        assert np.abs(sim.machine.positions - AWAY_X).max() < 1e-3
        t_before = sim.machine.t
        kp = [0.8 * k for k in SETTINGS.sim.kp]
        res = set_params(h, name, [Parameter("marker_rate", value=5.0), Parameter("sim.kp", value=kp),
                                   Parameter("limits.max_condition", value=900.0),
                                   Parameter("sim.publish_rate", value=50.0)])
        assert all(r.successful for r in res), [r.reason for r in res]
        h.spin_for(0.5)
        assert sim.machine.t > t_before + 0.2                              # the time went on
        assert np.abs(sim.machine.positions - AWAY_X).max() < 1e-3          # still where it was put (home: 5 cm)
        assert list(sim.machine.settings.kp) == kp and sim.machine.limits.max_condition == 900.0
        assert sim.steps_per_publish == round(SETTINGS.sim.rate / 50.0)
        # structural: a new geometry needs a new machine; it says so, and the time still goes on
        t_before = sim.machine.t
        res = set_params(h, name, [Parameter("geometry.platform_side", value=0.62)])
        assert all(r.successful for r in res), [r.reason for r in res]
        assert h.spin_until(lambda: any(lv == 30 and "reset to home" in msg for lv, msg in logs()), 3.0), logs()
        assert sim.machine.t >= t_before and sim.machine.geom.platform_side == 0.62
        home = solve_inverse(sim.machine.geom, np.array(SETTINGS.home)).actuators
        assert np.abs(sim.machine.positions - home).max() < 2e-3
        h.call(Trigger, f"{name}/reset", Trigger.Request())
        n = len(clocks)
        assert h.spin_until(lambda: len(clocks) > n + 10, 3.0)
        t = np.array([clock_s(c) for c in clocks[first_clock:]])
        assert np.all(np.diff(t) > 0.0), "the simulated time went backwards on /clock"
        own = np.array([stamp_s(s) for s in states])
        assert np.all(np.diff(own) > 0.0), "joint_states stamps went backwards"
        # the time base cannot change under a running stack
        res = set_params(h, name, [Parameter("sim.publish_clock", value=False)])
        assert not res[0].successful and "fixed at start-up" in res[0].reason
        # ... while setting it to what it is passes (the package's YAML loads through the parameter services)
        assert set_params(h, name, [Parameter("sim.publish_clock", value=True)])[0].successful


def test_forward_node_tf_can_be_switched_off(h):
    """tf.publish: false (robot_state_publisher owns the tree from platform/joint_states): no /tf publisher, and
    an INFO line that says why."""
    from upu5dof_ros.nodes.forward.node import ForwardNode
    from upu5dof_ros.nodes.common.tf_output import TF_OFF, TFMessage
    logs = rosout_lines(h, "notf.upu5dof_forward")
    node = ForwardNode(namespace="/notf", parameter_overrides=[Parameter("tf.publish", value=False)])
    with Running(h, node):
        assert node.get_parameter("tf.publish").value is False and node.settings.tf_publish is False
        assert h.spin_until(lambda: any(msg == TF_OFF for _, msg in logs()), 3.0), logs()
        assert node.tf.pub is None
        assert all(i.node_name != "upu5dof_forward" or i.node_namespace != "/notf"
                   for i in h.client.get_publishers_info_by_topic("/tf"))
        if TFMessage is None:
            return                            # PyPI install: no tf2_msgs, so nothing to switch on
        res = set_params(h, "/notf/upu5dof_forward", [Parameter("tf.publish", value=True)])
        assert res[0].successful and node.tf.pub is not None


def test_pose_only_stream_is_ok_and_a_stopped_stream_warns(h):
    """Regression: /diagnostics stayed WARN forever for a pose-only stream (no twist/accel/wrench ever sent), the
    most common use. Now that is OK with a note; a twist that was streaming and stopped still warns."""
    from geometry_msgs.msg import PoseStamped, TwistStamped

    from upu5dof_ros.core.pose import q_to_position_quaternion
    from upu5dof_ros.nodes.inverse.node import InverseNode
    from upu5dof_ros.nodes.common.messages import fill_pose
    node = InverseNode(namespace="/poseonly", parameter_overrides=[Parameter("input_timeout", value=0.2)])
    diags = h.collect(DiagnosticArray, "/diagnostics")

    def send_pose():
        msg = PoseStamped()
        msg.header.frame_id = "base_link"
        pos, quat = q_to_position_quaternion(SETTINGS.geometry, np.array(SETTINGS.home))
        fill_pose(msg.pose, pos, quat)
        h.publish("/poseonly/target/pose", msg)

    with Running(h, node):
        send_pose()
        assert h.spin_until(lambda: node.status.accepted > 0, 3.0)
        before = len(diags)
        node.publish_diagnostics()
        assert h.spin_until(lambda: len(diags) > before, 2.0)
        st = [s for s in (d.status[0] for d in diags[before:]) if s.name.startswith("upu5dof_inverse")][-1]
        assert st.level == b"\x00", st.message
        assert "no twist, accel or wrench received" in st.message
        twist = TwistStamped()
        twist.header.frame_id = "base_link"
        h.publish("/poseonly/target/twist", twist)
        assert h.spin_until(lambda: "twist" in node._latest, 2.0)
        h.spin_for(0.4)                                   # the twist stream stopped: older than input_timeout
        send_pose()
        n = node.status.accepted
        assert h.spin_until(lambda: node.status.accepted > n, 3.0)
        before = len(diags)
        node.publish_diagnostics()
        assert h.spin_until(lambda: len(diags) > before, 2.0)
        st = [s for s in (d.status[0] for d in diags[before:]) if s.name.startswith("upu5dof_inverse")][-1]
        assert st.level == b"\x01" and "no twist within input_timeout" in st.message, st.message
        assert "no accel" not in st.message and "no wrench" not in st.message   # never sent: not a warning
