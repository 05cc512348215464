"""motion.online_filter: ruckig through DDS, in the simulator: the inverse node commands the
simulated machine on a timer, each command Ruckig's next state towards the latest target. A step target becomes a
motion within the drives' velocity, acceleration and jerk limits that ends at the target; a lost input (and a refused
target) bring the drives to rest within the same limits, continuously, instead of holding or jumping. The limits
are checked on the commands themselves (finite differences over the filter's period) and the simulator follows them
without hitting a stop."""
import time
from pathlib import Path

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from helpers import independent_actuators
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from ros_harness import inverse_with_simulator
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from upu5dof_ros.config import load_settings, read_parameter_file
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.nodes.common.messages import fill_pose

EXAMPLE = Path(__file__).resolve().parent.parent / "msg_config" / "upu5dof_dynamics_example.yaml"
SETTINGS = load_settings(EXAMPLE)
PARAMS = [Parameter(k, value=v) for k, v in read_parameter_file(EXAMPLE).items()]
#: input_timeout 0.1 s: a lost input is noticed while the drives are still on their way to its last target.
FILTER = [Parameter("motion.online_filter", value="ruckig"), Parameter("input_timeout", value=0.1),
          Parameter("controller.fields", value=["positions", "velocities", "accelerations", "effort"])]
LIM = SETTINGS.actuator_limits
V, A, J = (LIM.array(n) for n in ("velocity", "acceleration", "jerk"))
DT = 1.0 / SETTINGS.motion_rate
START = np.array(SETTINGS.home)
STEP = START + np.array([0.0, 0.0, 0.0, 0.0, 0.04])          # Zo 4 cm up: every leg about 4 cm longer
G = SETTINGS.geometry


@pytest.fixture(scope="module")
def h():
    yield from inverse_with_simulator(PARAMS + FILTER, PARAMS)


def pose(q, k):
    ps = PoseStamped()
    ps.header.frame_id, ps.header.stamp = "base_link", Time(sec=1000 + k)
    fill_pose(ps.pose, *q_to_position_quaternion(G, q))
    return ps


def stream(h, targets, period=0.005):
    """Publish target/pose for each q in turn, one every `period` s of spinning."""
    for k, q in enumerate(targets):
        h.publish("target/pose", pose(q, k))
        h.spin_for(period)


def stream_until(h, q, cond, what, timeout=15.0, period=0.005):
    """Publish target/pose q every `period` s of spinning until cond() holds (the harness' one executor runs both
    nodes' 1 kHz timers and this loop: on a slow machine the filter ticks at a few hundred Hz, so the phases of these
    tests wait for the filter's state, not for wall time)."""
    deadline, k = time.monotonic() + timeout, 0
    while not cond():
        assert time.monotonic() < deadline, f"{what}: not within {timeout} s"
        h.publish("target/pose", pose(q, 2000 + k))
        h.spin_for(period)
        k += 1


def latest(box):
    """The latest command's point (positions, velocities as arrays)."""
    point = command(box[-1]).points[0]
    return np.array(point.positions), np.array(point.velocities)


def moving_faster_than(box, start, speed):
    return lambda: len(box) > start and np.abs(latest(box)[1]).max() > speed


def command(raw):
    return deserialize_message(raw, JointTrajectory) if isinstance(raw, bytes) else raw


def commands(box, start):
    points = [command(c).points[0] for c in box[start:]]
    pos = np.array([p.positions for p in points])
    vel = np.array([p.velocities for p in points])
    acc = np.array([p.accelerations for p in points])
    return pos, vel, acc


def assert_within_limits(pos, vel, acc):
    """The commands as the filter's states one period apart: within every limit, each consistent with the next."""
    assert np.all(np.abs(vel) <= V * (1 + 1e-9)) and np.all(np.abs(acc) <= A * (1 + 1e-9))
    jerk = np.diff(acc, axis=0) / DT
    assert np.all(np.abs(jerk) <= J * (1 + 1e-6)), np.abs(jerk).max(axis=0) / J
    # a jerk-limited profile is cubic per period: the trapezoid rule on v is exact to J dt^2 / 12
    np.testing.assert_allclose(np.diff(pos, axis=0), (vel[1:] + vel[:-1]) / 2 * DT, atol=(J * DT**3 / 12).max() * 1.01)


def settle(h, box, timeout=10.0):
    """Spin until the latest command received is at rest (the harness' executor also runs both nodes' timers, so
    on a busy machine the commands arrive behind them)."""
    assert h.spin_until(lambda: box and not np.any(command(box[-1]).points[0].velocities), timeout), \
        "no command at rest"


def sim_flags(diags, start):
    return [d.status[0].message for d in diags[start:] if d.status and "upu5dof_sim" in d.status[0].name
            and (" stop" in d.status[0].message or "stopped" in d.status[0].message)]


def test_a_step_target_becomes_a_motion_within_the_limits_that_the_simulator_follows(h):
    box = h.sent
    joints = h.collect(JointState, "joint_states")
    diags = h.collect(DiagnosticArray, "/diagnostics")
    x0, x1 = independent_actuators(G, np.array([START, STEP]))
    h.publish("sim/set_state", JointState(name=list(SETTINGS.joint_names), position=x0.tolist()))
    stream(h, [START] * 40)                                 # the filter starts where the drives are
    n, nd = len(box), len(diags)
    def arrived():                                          # the step target (the motion takes ~0.3 s of ticks)
        return len(box) > n and np.abs(latest(box)[0] - x1).max() < 1e-9 and not np.any(latest(box)[1])
    stream_until(h, STEP, arrived, "the step target reached at rest")
    settle(h, box)
    pos, vel, acc = commands(box, n)
    assert len(pos) > 200
    assert_within_limits(pos, vel, acc)
    assert np.abs(pos[0] - x0).max() < 1e-3                 # no jump to the target ...
    np.testing.assert_allclose(pos[-1], x1, atol=1e-9)      # ... it is reached, at rest
    assert np.abs(vel[-1]).max() == 0.0
    assert np.max(np.abs(vel) / V) > 0.5                    # brisk: 4 cm needs 6 cm to reach 0.2 m/s at 1 m/s^2
    js = [np.array(j.position) for j in joints[-5:]]
    assert np.abs(js[-1] - x1).max() < 1e-3                 # the simulated drives followed
    assert not sim_flags(diags, nd)


def test_a_lost_input_brings_the_drives_to_rest_within_the_limits(h):
    box = h.sent
    joints = h.collect(JointState, "joint_states")
    diags = h.collect(DiagnosticArray, "/diagnostics")
    stream(h, [START] * 100)                                 # back at the start, at rest
    settle(h, box)
    # a far target (Zo 6 cm up) until the drives are on their way, then nothing: the input is lost (0.1 s later)
    # while they still move
    far = START + [0.0, 0.0, 0.0, 0.0, 0.06]
    n, nd = len(box), len(diags)
    stream_until(h, far, moving_faster_than(box, n, 0.03), "on the way to the far target")
    moving = len(box)                                       # the input stops here
    h.spin_for(0.1 + 0.5)                                   # timeout, then braking (~0.2 s of ticks), then at rest
    settle(h, box)
    pos, vel, acc = commands(box, n)
    assert_within_limits(pos, vel, acc)
    assert len(box) > moving + 100                          # commands went on after the input stopped ...
    assert np.abs(vel).max() > 0.02                         # (it was moving: ~j t^2 / 2 after 0.1 s)
    assert np.abs(vel[-1]).max() == 0.0 and np.abs(acc[-1]).max() == 0.0    # ... to rest, within the limits
    x_far = independent_actuators(G, far[None])[0]
    assert np.abs(pos[-1] - x_far).max() > 0.01             # braked on the way, not taken to the lost target
    last = len(box)
    h.spin_for(0.3)
    assert len(box) == last                                 # at rest: nothing more is sent
    rest = np.array(joints[-1].velocity)
    # the simulated drives settle (within 2 % of their speed limit: the slow tilt mode of the simulated servo rings)
    assert np.all(np.abs(rest) < 0.02 * V) and not sim_flags(diags, nd)
    def said_at_rest():
        status = [d.status[0] for d in diags if d.status and "upu5dof_inverse" in d.status[0].name]
        return bool(status) and dict((v.key, v.value) for v in status[-1].values).get("online_filter") == \
            "at rest (no target within input_timeout)"
    assert h.spin_until(said_at_rest, 3.0)                  # /diagnostics at 1 Hz


def test_a_refused_target_brakes_the_drives_to_rest(h):
    box = h.sent
    far = START + [0.0, 0.0, 0.0, 0.0, 0.06]
    stream(h, [START] * 100)
    settle(h, box)
    n = len(box)
    stream_until(h, far, moving_faster_than(box, n, 0.01), "on the way to the far target")     # on its way ...
    out_of_reach = START + [0.0, 0.0, 0.0, 0.0, 1.0]         # legs far beyond their stroke: refused
    for k in range(20):                                     # ... refused ones arrive: it brakes (and keeps braking)
        h.publish("target/pose", pose(out_of_reach, 500 + k))
        h.spin_for(0.005)
    h.spin_for(0.5)
    settle(h, box)
    pos, vel, acc = commands(box, n)
    assert_within_limits(pos, vel, acc)
    assert np.abs(vel[-1]).max() == 0.0
    assert np.abs(vel).max() > 0.005                        # (it was moving)
    assert np.abs(pos[-1] - independent_actuators(G, far[None])[0]).max() > 0.01     # braked on the way
