"""The inverse node's stop in the simulator: ~/stop, emergency_stop and motion.input_timeout bring
the drives to rest within the acceleration and jerk limits (checked on the commands: finite differences over the
period), the simulated drives follow, and no command follows until ~/reset; after it, targets are accepted again.
Every wait is on state, with a deadline."""
import math
import time
from pathlib import Path

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Transform, Twist
from helpers import independent_actuators
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from ros_harness import inverse_with_simulator
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from upu5dof_ros.config import load_settings, read_parameter_file
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.core.rates import twist_from_rates
from upu5dof_ros.nodes.common import messages as m

EXAMPLE = Path(__file__).resolve().parent.parent / "msg_config" / "upu5dof_dynamics_example.yaml"
SETTINGS = load_settings(EXAMPLE)
PARAMS = [Parameter(k, value=v) for k, v in read_parameter_file(EXAMPLE).items()]
FILTER = [Parameter("motion.online_filter", value="ruckig"),
          Parameter("controller.fields", value=["positions", "velocities", "accelerations", "effort"])]
LIM = SETTINGS.actuator_limits
V, A, J = (LIM.array(n) for n in ("velocity", "acceleration", "jerk"))
DT = 1.0 / SETTINGS.motion_rate
G = SETTINGS.geometry
START = np.array(SETTINGS.home)
FAR = START + [0.0, 0.0, 0.0, 0.0, 0.08]                   # Zo 8 cm up: every leg about 8 cm longer
INVERSE = "/upu5dof_inverse"


@pytest.fixture(scope="module")
def h():
    yield from inverse_with_simulator(PARAMS + FILTER, PARAMS)


@pytest.fixture(autouse=True)
def fresh(h):
    """Each test from rest at START, running (the previous test's stop reset), the filter on."""
    inverse = h.nodes[0]
    assert h.spin_until(lambda: inverse.stop.state != "braking", 10.0)
    set_params(h, FILTER + [Parameter("motion.input_timeout", value=0.0),
                            Parameter("controller.time_from_start", value=0.02)])
    assert h.call(Trigger, f"{INVERSE}/reset", Trigger.Request()).success
    h.publish("sim/set_state", JointState(name=list(SETTINGS.joint_names),
                                          position=independent_actuators(G, START[None])[0].tolist()))
    stream(h, [START] * 30)
    settle(h)
    yield


def set_params(h, params):
    req = SetParameters.Request(parameters=[p.to_parameter_msg() for p in params])
    assert all(r.successful for r in h.call(SetParameters, f"{INVERSE}/set_parameters", req).results)


def pose(h, q):
    """target/pose at q, stamped with the node's clock now (the stream's own times)."""
    ps = PoseStamped()
    sec, nanosec = divmod(h.nodes[0].get_clock().now().nanoseconds, 1_000_000_000)
    ps.header.frame_id, ps.header.stamp = "base_link", Time(sec=sec, nanosec=nanosec)
    m.fill_pose(ps.pose, *q_to_position_quaternion(G, q))
    return ps


def stream(h, targets, period=0.005):
    for q in targets:
        h.publish("target/pose", pose(h, q))
        h.spin_for(period)


def stream_until(h, q, cond, what, timeout=15.0, period=0.005):
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"{what}: not within {timeout} s"
        h.publish("target/pose", pose(h, q(time.monotonic()) if callable(q) else q))
        h.spin_for(period)


def point(raw):
    return (deserialize_message(raw, JointTrajectory) if isinstance(raw, bytes) else raw).points[0]


def commands(h, start, stop=None):
    pts = [point(c) for c in h.sent[start:stop]]
    return [np.array([getattr(p, f) for p in pts]) for f in ("positions", "velocities", "accelerations")]


def speed(h):
    return np.abs(point(h.sent[-1]).velocities).max() if h.sent else 0.0


def settle(h, timeout=10.0):
    assert h.spin_until(lambda: h.sent and not np.any(point(h.sent[-1]).velocities), timeout), "no command at rest"


def holding(h, timeout=10.0, keep=None):
    """Spin (publishing `keep` targets, which a stop refuses) until the stop holds."""
    inverse, deadline = h.nodes[0], time.monotonic() + timeout
    while inverse.stop.state != "holding":
        assert time.monotonic() < deadline, f"the stop did not come to hold ({inverse.stop.state})"
        if keep is not None:
            h.publish("target/pose", pose(h, keep))
        h.spin_for(0.005)


def braking_start(h):
    """The index in h.sent of the stop's first braking set-point."""
    first = h.nodes[0].stop.samples.position[0].tolist()
    return next(i for i in range(len(h.sent) - 1, -1, -1) if list(point(h.sent[i]).positions) == first)


def inverse_status(diags, start=0):
    return [d.status[0] for d in diags[start:] if d.status and "upu5dof_inverse" in d.status[0].name]


def values(status):
    return {v.key: v.value for v in status.values}


def assert_braking_within_limits(pos, vel, acc):
    """Commands one period apart (the first one the state the stop started from): within the acceleration and
    jerk limits, each consistent with the next, the last at rest."""
    assert np.all(np.abs(acc) <= A * (1 + 1e-9))
    assert np.all(np.abs(np.diff(acc, axis=0)) / DT <= J * (1 + 1e-6)), np.abs(np.diff(acc, axis=0)).max(axis=0) / DT
    assert np.all(np.abs(np.diff(vel, axis=0)) / DT <= A * (1 + 1e-6))
    np.testing.assert_allclose(np.diff(pos, axis=0), (vel[1:] + vel[:-1]) / 2 * DT, rtol=0,
                               atol=(J * DT**3 / 12).max() * 1.01)
    assert not vel[-1].any() and not acc[-1].any()


def feasible_stop_time(v, a):
    """An upper bound of the time-optimal stop (a feasible one: ramp a to 0, then brake from what is left)."""
    v_r = np.abs(v + a * np.abs(a) / (2 * J))
    return float(np.max(np.abs(a) / J + v_r / A + A / J))


def test_stop_brakes_the_moving_drives_to_rest_within_the_limits_then_nothing_until_reset(h):
    joints, diags = h.collect(JointState, "joint_states"), h.collect(DiagnosticArray, "/diagnostics")
    stream_until(h, FAR, lambda: speed(h) > 0.1, "on the way to the far target")
    nd = len(diags)
    reply = h.call(Trigger, f"{INVERSE}/stop", Trigger.Request())
    assert reply.success and reply.message.startswith("stopping: braking (the last set-point")
    early = h.call(Trigger, f"{INVERSE}/reset", Trigger.Request())     # refused while braking
    assert not early.success and "still braking to rest" in early.message
    holding(h, keep=FAR)
    pos, vel, acc = commands(h, braking_start(h) - 1)    # the filter's last command, then the braking
    assert len(pos) > 50 and np.abs(vel[0]).max() > 0.1
    assert_braking_within_limits(pos, vel, acc)
    assert len(pos) - 1 <= math.ceil(feasible_stop_time(vel[0], acc[0]) / DT) + 1   # no slower than a feasible stop
    assert np.abs(pos[-1] - independent_actuators(G, FAR[None])[0]).max() > 0.01     # braked on the way
    last, nj = len(h.sent), len(joints)
    stream(h, [FAR] * 60)                                 # 0.3 s of targets: every one refused, nothing sent
    assert len(h.sent) == last
    # the simulated drives came to rest where the braking ended (their slow tilt mode rings within 2 % of V)
    assert h.spin_until(lambda: len(joints) > nj + 10 and np.all(np.abs(joints[-1].velocity) < 0.02 * V), 5.0)
    assert np.abs(np.array(joints[-1].position) - pos[-1]).max() < 2e-3
    def says_stopped():
        s = inverse_status(diags, nd)
        return bool(s) and s[-1].level == b"\x02" and s[-1].message == "stopped (~/stop): call ~/reset" and \
            values(s[-1])["stop"] == "holding" and int(values(s[-1])["rejected"]) >= 60
    assert h.spin_until(says_stopped, 3.0)
    assert "target/pose: stopped (~/stop): call ~/reset" == values(inverse_status(diags)[-1])["last_rejection"]
    assert not [s.message for s in diags[nd:] if s.status and "upu5dof_sim" in s.status[0].name
                and "stop" in s.status[0].message]
    reply = h.call(Trigger, f"{INVERSE}/reset", Trigger.Request())
    assert reply.success and "the stop (~/stop)" in reply.message
    stream_until(h, START, lambda: len(h.sent) > last + 20, "targets accepted after the reset")
    after = commands(h, last)[0]
    assert np.abs(after[0] - pos[-1]).max() <= V.max() * DT * 1.01          # on from where the drives rest


def test_emergency_stop_true_stops_false_does_nothing(h):
    inverse, diags = h.nodes[0], h.collect(DiagnosticArray, "/diagnostics")
    h.publish("emergency_stop", Bool(data=False))
    h.spin_for(0.2)
    assert inverse.stop.state == "running"
    h.publish("emergency_stop", Bool(data=True))
    holding(h, keep=START)
    i = braking_start(h)
    assert len(h.sent) == i + 1                           # at rest: one set-point, at rest, to hold
    pos, vel, _ = commands(h, i - 1)
    np.testing.assert_array_equal(pos[1], pos[0])
    assert not vel.any()
    assert h.spin_until(lambda: any(s.message == "stopped (emergency_stop): call ~/reset"
                                    for s in inverse_status(diags)), 3.0)
    h.publish("emergency_stop", Bool(data=False))         # not a reset
    stream(h, [START] * 20)
    assert len(h.sent) == i + 1 and inverse.stop.state == "holding"


def test_input_timeout_stops_a_stream_that_ends_even_without_the_online_filter(h):
    inverse, diags = h.nodes[0], h.collect(DiagnosticArray, "/diagnostics")
    set_params(h, [Parameter("motion.online_filter", value="none"), Parameter("motion.input_timeout", value=0.2)])
    h.publish("target/pose", pose(h, START))              # one target is no stream: nothing is armed
    h.spin_for(0.6)
    assert inverse.stop.state == "running"
    stream(h, [START + [0.0, 0.0, 0.0, 0.0, 0.001 * k] for k in range(20)])   # a stream, then nothing
    n = len(h.sent)
    holding(h, timeout=5.0)
    age = float(inverse.stop.where.removeprefix("at rest at the last set-point (").removesuffix(" s old)"))
    assert 0.2 <= age < 1.0                                # after motion.input_timeout of silence
    assert inverse.stop.cause == "no target within motion.input_timeout = 0.2 s"
    # the stream's last set-point was reached (controller.time_from_start) long before: held there, at rest
    assert len(h.sent) == n + 1
    pos, vel, acc = commands(h, n - 1)
    np.testing.assert_array_equal(pos[1], pos[0])
    assert not vel[1].any() and not acc[1].any()
    h.publish("target/pose", pose(h, START))
    assert h.spin_until(lambda: any("stopped (no target within motion.input_timeout = 0.2 s): call ~/reset" in
                                    values(s)["last_rejection"] for s in inverse_status(diags)), 3.0)
    assert len(h.sent) == n + 1
    assert h.call(Trigger, f"{INVERSE}/reset", Trigger.Request()).success
    stream(h, [START] * 5)
    assert len(h.sent) > n + 1 and inverse.stop.state == "running"


def test_a_pose_only_stream_is_braked_from_the_rate_of_its_positions(h):
    """Without the online filter a pose-only stream commands velocity 0; the stop brakes from the rate of its
    positions over their stamps (controller.time_from_start 0.1 s: the last set-point still being reached)."""
    set_params(h, [Parameter("motion.online_filter", value="none"),
                   Parameter("controller.time_from_start", value=0.1)])
    t0 = time.monotonic()

    def ramp(t):                                                 # Zo at 5 cm/s: the legs at ~5 cm/s
        return START + [0.0, 0.0, 0.0, 0.0, 0.05 * (t - t0)]
    stream_until(h, ramp, lambda: time.monotonic() - t0 > 0.3, "a ramp")
    assert h.call(Trigger, f"{INVERSE}/stop", Trigger.Request()).success
    holding(h)
    pos, vel, acc = commands(h, braking_start(h))
    assert 0.03 < np.abs(vel[0]).max() < 0.08                   # it was moving: braked from its rate, not held
    assert_braking_within_limits(pos, vel, acc)
    assert pos[-1][0] > pos[0][0] + 1e-4                        # on along the ramp's direction while braking


def test_a_plan_is_braked_from_its_state_when_the_stop_comes_not_from_its_end(h):
    """A 1 s target/trajectory on its way: the braking starts where the plan is at that moment (its velocity), not
    at its end."""
    set_params(h, [Parameter("motion.online_filter", value="none")])     # (a plan bypasses the filter anyway)
    duration, k = 1.0, np.linspace(0.0, 1.0, 101)
    s, sd = 3 * k**2 - 2 * k**3, (6 * k - 6 * k**2) / duration            # smoothstep from START to FAR
    msg = MultiDOFJointTrajectory(joint_names=["platform"])
    msg.header.frame_id = "base_link"
    for u, ud, t in zip(s, sd, k * duration):
        q, qd = START + u * (FAR - START), ud * (FAR - START)
        p, quat = q_to_position_quaternion(G, q)
        msg.points.append(MultiDOFJointTrajectoryPoint(
            transforms=[m.fill_transform(Transform(), p, quat)],
            velocities=[m.fill_twist(Twist(), twist_from_rates(G, q, qd))],
            time_from_start=m.duration(t + 0.01)))
    plans = h.collect(JointTrajectory, "controller/joint_trajectory")
    n_plans = len(plans)
    h.publish("target/trajectory", msg)
    assert h.spin_until(lambda: any(len(p.points) == 101 for p in plans[n_plans:]), 10.0)   # on the controller
    h.spin_for(0.4)
    assert h.call(Trigger, f"{INVERSE}/stop", Trigger.Request()).success
    holding(h)
    inverse = h.nodes[0]
    assert inverse.stop.where.startswith("the plan at ")
    pos, vel, acc = commands(h, braking_start(h))
    x0, x1 = independent_actuators(G, np.array([START, FAR]))
    assert np.abs(vel[0]).max() > 0.02                           # moving: the plan's rate, 0.12 m/s at its middle
    assert np.all((pos[0] - x0)[:3] * (x1 - x0)[:3] > 0) and np.abs(pos[0] - x1).max() > 0.01   # between its ends
    assert_braking_within_limits(pos, vel, acc)
