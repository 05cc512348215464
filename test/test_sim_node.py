"""upu5dof_sim through real DDS: the closed loop inverse node -> simulator -> forward node on simulated time,
stroke ends, /clock, bad input, the singular stop, services."""
from pathlib import Path

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Transform, Twist
from rclpy.parameter import Parameter
from ros_harness import Harness
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint, MultiDOFJointTrajectory, \
    MultiDOFJointTrajectoryPoint

from upu5dof_ros.config import load_settings, read_parameter_file
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.core.rates import accel_from_rates, twist_from_rates
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.nodes.common import messages as m
from upu5dof_ros.nodes.forward.node import ForwardNode
from upu5dof_ros.nodes.inverse.node import InverseNode
from upu5dof_ros.nodes.sim.node import SimNode
from upu5dof_ros.core.trajectories import demo_trajectory

EXAMPLE = Path(__file__).resolve().parent.parent / "msg_config" / "upu5dof_dynamics_example.yaml"
SETTINGS = load_settings(EXAMPLE)
GEOM, LIMITS, NAMES = SETTINGS.geometry, SETTINGS.limits, list(SETTINGS.joint_names)
MASS_PARAMS = [Parameter(k, value=v) for k, v in read_parameter_file(EXAMPLE).items()]
LEAD = 0.05                                   # controller.time_from_start in the loop, and the targets' look-ahead


@pytest.fixture(scope="module")
def h():
    rclpy.init()
    # limits.check_clearance off: the stroke-end and singular-stop tests drive the machine violently, and through
    # the folded poses where bodies may interpenetrate the simulator's collision stop would end them first (issue
    # 27; with a 0.15 m spindle, r1 at leg_max from home puts r2's cylinder 30 mm into it; that stop is tested in
    # test_clearance_nodes)
    harness = Harness(SimNode(namespace="/solo", parameter_overrides=MASS_PARAMS + [
        Parameter("limits.check_clearance", value=False)]))
    yield harness
    harness.close()
    rclpy.shutdown()


@pytest.fixture(autouse=True)
def fresh(h):
    h.call(Trigger, "/solo/upu5dof_sim/reset", Trigger.Request())
    yield


def sim_diagnostics(h):
    """The simulator's diagnostics received so far (the /solo node: the other tests' simulators come and go)."""
    box = h.collect(DiagnosticArray, "/diagnostics")
    return lambda: [d.status[0] for d in box if d.status and d.status[0].name.startswith("upu5dof_sim")]


def test_joint_states_like_joint_state_broadcaster(h):
    states = h.collect(JointState, "/solo/joint_states")
    assert h.spin_until(lambda: len(states) >= 20, 5.0)
    msg = states[-1]
    assert list(msg.name) == NAMES and len(msg.position) == len(msg.velocity) == len(msg.effort) == 5
    home = solve_inverse(GEOM, np.array(SETTINGS.home)).actuators
    assert np.abs(np.array(msg.position) - home).max() < 1e-3          # held at home (gravity sag only)
    assert all(np.isfinite(x) for x in (*msg.position, *msg.velocity, *msg.effort))
    t = [s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in states[-10:]]
    # without /clock, stamped with the node's (wall) clock at sim.publish_rate (a regression: it was simulated time)
    import time
    assert abs(t[-1] - time.time()) < 5.0 and np.all(np.diff(t) > 0.0)
    np.testing.assert_allclose(np.mean(np.diff(t)), 1.0 / SETTINGS.sim.publish_rate, rtol=0.2)


def test_stroke_end_command_stops_at_the_stop_and_says_so(h):
    states, status = h.collect(JointState, "/solo/joint_states"), sim_diagnostics(h)
    cmd = solve_inverse(GEOM, np.array(SETTINGS.home)).actuators.copy()
    cmd[0] = LIMITS.leg_max + 0.02
    h.publish("/solo/controller/commands", Float64MultiArray(data=cmd.tolist()))
    assert h.spin_until(lambda: states and states[-1].position[0] == LIMITS.leg_max, 5.0)
    assert h.spin_until(lambda: any("r1 at its upper stop" in s.message for s in status()), 3.0)

    def resting(window=50):                  # 0.5 s of states at sim.publish_rate 100 Hz: at the stop, at rest
        last = states[-window:]
        return len(last) == window and all(
            s.position[0] == LIMITS.leg_max and abs(s.velocity[0]) < 1e-9 for s in last)
    # the saturated drive hits the stop at ~7 m/s; the impulse rings through the other legs for about a second and
    # lifts r1 off the stop by up to 15 mm on the way (a fixed 0.3 s after the first contact landed in that ringing
    # on a busy machine): judged once the ringing is over
    assert h.spin_until(resting, 10.0), [round(s.position[0], 5) for s in states[-50:]]
    assert max(s.position[0] for s in states) <= LIMITS.leg_max          # never through the stop


@pytest.mark.parametrize("msg, match", [
    (Float64MultiArray(data=[1.0, 1.1, 1.2, 0.1]), "controller/commands has 4 values"),
    (Float64MultiArray(data=[1.0, 1.1, float("nan"), 0.1, 0.2]), "contains NaN or Inf"),
    (JointTrajectory(joint_names=["a", "b", "c", "d", "e"], points=[JointTrajectoryPoint(positions=[0.0] * 5)]),
     "joint_names"),
    (JointTrajectory(joint_names=NAMES, points=[JointTrajectoryPoint(positions=[1.1] * 5)]), "time_from_start"),
    (JointState(name=NAMES, position=[2.0, 1.1, 1.2, 0.1, 0.2]), "sim/set_state"),
])
def test_bad_input_is_refused_and_the_simulation_goes_on(h, msg, match):
    topic = {Float64MultiArray: "controller/commands", JointTrajectory: "controller/joint_trajectory",
             JointState: "sim/set_state"}[type(msg)]
    states, status = h.collect(JointState, "/solo/joint_states"), sim_diagnostics(h)
    before = len(states)
    h.publish(f"/solo/{topic}", msg)
    assert h.spin_until(lambda: any(s.level == b"\x02" and match in s.message for s in status()), 5.0), match
    assert h.spin_until(lambda: len(states) > before + 10, 3.0)           # still stepping and publishing
    assert all(np.isfinite(states[-1].position))


def test_singular_target_stops_the_simulation_with_an_error(h):
    """Driven onto the singular slice alpha = lambda = 0, the simulation stops before it (ERROR on /diagnostics)
    and keeps publishing its last, finite state; ~/reset starts it again."""
    states, status = h.collect(JointState, "/solo/joint_states"), sim_diagnostics(h)
    cmd = solve_inverse(GEOM, np.array(SETTINGS.home)).actuators.copy()
    cmd[3] = cmd[4] = 0.0
    h.publish("/solo/controller/commands", Float64MultiArray(data=cmd.tolist()))
    assert h.spin_until(lambda: any(s.level == b"\x02" and "simulation stopped" in s.message for s in status()), 5.0)
    n = len(states)
    assert h.spin_until(lambda: len(states) > n + 5, 2.0)
    frozen = np.array([s.position for s in states[-5:]])
    assert np.isfinite(frozen).all() and np.ptp(frozen, axis=0).max() == 0.0
    h.call(Trigger, "/solo/upu5dof_sim/reset", Trigger.Request())
    n = len(states)
    assert h.spin_until(lambda: len(states) > n + 5, 2.0)
    assert abs(states[-1].position[3] - SETTINGS.home[0]) < 1e-3


def test_clock_drives_a_use_sim_time_node_faster_than_real_time(h):
    """sim.publish_clock with real_time_factor 3: a use_sim_time node's clock follows the simulated time."""
    sim = SimNode(namespace="/fast", parameter_overrides=MASS_PARAMS + [
        Parameter("sim.publish_clock", value=True), Parameter("sim.real_time_factor", value=3.0)])
    listener = rclpy.create_node("sim_time_listener", parameter_overrides=[Parameter("use_sim_time", value=True)])
    for n in (sim, listener):
        h.executor.add_node(n)
    try:
        clocks = h.collect(Clock, "/clock")
        assert h.spin_until(lambda: len(clocks) > 5, 5.0)
        h.spin_for(1.0)
        t_sim = sim.machine.t
        t_listener = listener.get_clock().now().nanoseconds * 1e-9
        assert 2.0 < t_sim < 4.0                              # about 3 s in 1 s of wall time (plus the start)
        assert abs(t_listener - t_sim) <= 0.05
    finally:
        for n in (sim, listener):
            h.executor.remove_node(n)
            n.destroy_node()


def test_closed_loop_tracks_the_demo_trajectory(h):
    """inverse node (example mass model, positions + velocities + accelerations + effort) -> simulator (position
    mode with feed-forward) -> forward node, all on simulated time; targets sent LEAD ahead on /clock. After the
    first second the forward node's pose stays within 5 mm and 10 mrad of the target (docs/simulator.md)."""
    loop = [Parameter("use_sim_time", value=True)]
    inverse = InverseNode(namespace="/loop", parameter_overrides=MASS_PARAMS + loop + [
        Parameter("controller.fields", value=["positions", "velocities", "accelerations", "effort"]),
        Parameter("controller.time_from_start", value=LEAD)])
    sim = SimNode(namespace="/loop", parameter_overrides=MASS_PARAMS + [Parameter("sim.publish_clock", value=True)])
    forward = ForwardNode(namespace="/loop", parameter_overrides=MASS_PARAMS + loop)
    nodes = (inverse, sim, forward)
    for n in nodes:
        h.executor.add_node(n)
    try:
        q0, qd0, _ = demo_trajectory(LEAD)
        start = solve_inverse(GEOM, q0, twist_from_rates(GEOM, q0, qd0))
        sim.machine.set_state(start.actuators, start.velocity)
        sim.reference = start.actuators.copy()
        t0 = sim.machine.t
        target_pub = h.publisher(MultiDOFJointTrajectory, "/loop/target/trajectory")

        def send(clock: Clock) -> None:
            t = clock.clock.sec + clock.clock.nanosec * 1e-9 - t0 + LEAD
            q, qd, qdd = demo_trajectory(t)
            pos, quat = q_to_position_quaternion(GEOM, q)
            point = MultiDOFJointTrajectoryPoint(
                transforms=[m.fill_transform(Transform(), pos, quat)],
                velocities=[m.fill_twist(Twist(), twist_from_rates(GEOM, q, qd))],
                accelerations=[m.fill_twist(Twist(), accel_from_rates(GEOM, q, qd, qdd))])
            msg = MultiDOFJointTrajectory(joint_names=["platform"], points=[point])
            msg.header.frame_id = "base_link"
            target_pub.publish(msg)

        h.client.create_subscription(Clock, "/clock", send, 10)
        poses = h.collect(PoseStamped, "/loop/platform/pose")

        def after_first_second():
            return sum(p.header.stamp.sec + p.header.stamp.nanosec * 1e-9 - t0 >= 1.0 for p in poses)
        # 3.5 s of simulated time and 150 poses after its first second (the harness' one executor runs three nodes
        # and this client: on a slow machine simulated time runs behind the wall clock, and fewer poses per second)
        assert h.spin_until(lambda: sim.machine.t - t0 >= 3.5 and after_first_second() > 150, 30.0), \
            (sim.machine.t - t0, after_first_second())
        errors = []
        for p in poses:
            t = p.header.stamp.sec + p.header.stamp.nanosec * 1e-9 - t0
            if t < 1.0:
                continue
            pos, quat = q_to_position_quaternion(GEOM, demo_trajectory(t)[0])
            o = p.pose.orientation
            errors.append((np.linalg.norm(np.array([p.pose.position.x, p.pose.position.y, p.pose.position.z]) - pos),
                           2 * np.arccos(min(1.0, abs(np.dot([o.x, o.y, o.z, o.w], quat))))))
        errors = np.array(errors)
        assert len(errors) > 150, len(errors)                 # about 100 Hz of simulated time, 2.5 s
        assert errors[:, 0].max() < 5e-3 and errors[:, 1].max() < 1e-2, errors.max(axis=0)
        assert sim.machine.stopped is None
    finally:
        for n in nodes:
            h.executor.remove_node(n)
            n.destroy_node()


def test_external_wrench_loads_the_servos(h):
    """target/wrench on the platform: the held machine settles where each position servo supplies the efforts of
    weight and load, kp (x_ref - x) = gravity(x) + static(x, W): the fixed point computed here from the inverse
    dynamics and the statics (Eq. 12b) at the forward-kinematics pose of x."""
    from geometry_msgs.msg import WrenchStamped

    from upu5dof_ros.core.dynamics import inverse_dynamics
    from upu5dof_ros.core.motion import track_motion
    states = h.collect(JointState, "/solo/joint_states")
    assert h.spin_until(lambda: len(states) > 30, 5.0)
    wrench = np.array([300.0, -200.0, -800.0, 20.0, -30.0, 10.0])
    msg = WrenchStamped()
    msg.header.frame_id = "base_link"
    m.fill_wrench(msg.wrench, wrench[:3], wrench[3:])
    h.publish("/solo/target/wrench", msg)
    h.spin_for(3.0)
    x_ref, kp = solve_inverse(GEOM, np.array(SETTINGS.home)).actuators, np.array(SETTINGS.sim.kp)
    x, q = x_ref.copy(), np.array(SETTINGS.home)
    for _ in range(40):
        q = track_motion(GEOM, x, q).mode.q
        x = x_ref - inverse_dynamics(GEOM, SETTINGS.mass, q, np.zeros(6), np.zeros(6), wrench).total[:5] / kp
    # the platform's slow tilt mode (about 2 Hz, damping ratio a few %: docs/simulator.md) still rings a little:
    # the mean over its last two periods
    got = np.array([st.position for st in states[-96:]]).mean(axis=0)
    assert np.abs(got - x_ref).max() > 1e-4                                 # it gave way
    np.testing.assert_allclose(got, x, rtol=0, atol=0.05 * np.abs(x - x_ref).max())


@pytest.mark.parametrize("interface", ["velocity", "effort"])
def test_velocity_and_effort_interfaces(h, interface):
    """velocity: r2 driven at 0.01 m/s for a second lengthens by 1 cm, the others hold; effort: the gravity
    efforts of the inverse dynamics hold the machine at rest."""
    from upu5dof_ros.core.dynamics import inverse_dynamics
    sim = SimNode(namespace=f"/{interface}", parameter_overrides=MASS_PARAMS + [
        Parameter("sim.command_interface", value=interface)])
    h.executor.add_node(sim)
    try:
        states = h.collect(JointState, f"/{interface}/joint_states")
        assert h.spin_until(lambda: len(states) > 5, 5.0)
        x0 = sim.machine.positions.copy()
        if interface == "velocity":
            cmd = np.array([0.0, 0.01, 0.0, 0.0, 0.0])
        else:
            sim.machine.set_state(x0, np.zeros(5))
            cmd = inverse_dynamics(GEOM, SETTINGS.mass, sim.machine.q, np.zeros(6), np.zeros(6)).gravity[:5]
        h.publish(f"/{interface}/controller/commands", Float64MultiArray(data=cmd.tolist()))
        assert h.spin_until(lambda: sim.drives.direct is not None, 5.0)
        if interface == "effort":
            # at rest where the efforts were computed, now that they act (until then the drives held x0 by their
            # servo, sagging under gravity: on a slow machine the command came late enough to matter)
            sim.machine.set_state(x0, np.zeros(5))
        t0 = sim.machine.t
        assert h.spin_until(lambda: sim.machine.t > t0 + 1.2, 5.0)
        moved = sim.machine.positions - x0
        if interface == "velocity":
            assert abs(moved[1] - 0.01 * (sim.machine.t - sim.command_t)) < 2e-4
            assert np.abs(np.delete(moved, 1)).max() < 2e-4
        else:
            assert np.abs(moved).max() < 1e-6 and np.abs(sim.machine.rates).max() < 1e-6
    finally:
        h.executor.remove_node(sim)
        sim.destroy_node()


def test_multi_point_trajectory_is_followed_to_its_end(h):
    """A three-point controller/joint_trajectory (positions and velocities: cubic segments) ends held at its last
    point."""
    from builtin_interfaces.msg import Duration
    home = solve_inverse(GEOM, np.array(SETTINGS.home)).actuators
    target = home + [0.02, -0.01, 0.015, 0.03, -0.02]
    points = [JointTrajectoryPoint(positions=(home + f * (target - home)).tolist(),
                                   velocities=([0.0] * 5 if f == 1.0 else ((target - home) / 1.0).tolist()),
                                   time_from_start=Duration(sec=int(t), nanosec=int((t % 1) * 1e9)))
              for f, t in ((0.25, 0.3), (0.75, 0.8), (1.0, 1.1))]
    ff = __import__("upu5dof_ros.core.dynamics", fromlist=["x"]).inverse_dynamics(
        GEOM, SETTINGS.mass, np.array(SETTINGS.home), np.zeros(6), np.zeros(6)).gravity[:5]
    for p in points:
        p.effort = ff.tolist()
    h.publish("/solo/controller/joint_trajectory", JointTrajectory(joint_names=NAMES, points=points))
    states = h.collect(JointState, "/solo/joint_states")
    h.spin_for(2.0)
    np.testing.assert_allclose(states[-1].position, target, atol=2e-4)
    assert np.abs(states[-1].velocity).max() < 1e-3
