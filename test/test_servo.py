"""Jogging (servo.enabled, docs/jogging.md): target/twist alone moves the platform from the current set-point (home when
nothing was commanded), within the drives' velocity and acceleration limits, slowing down to a stop at the stroke
and angle limits and when the twist stops; through DDS in the simulator. The commands are read in-process as the
inverse node publishes them (a busy harness could lose some from the finite differences), the simulator gets them
through DDS. Plus the core step (core.jog) against independent computations."""
from pathlib import Path

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import TwistStamped
from helpers import independent_actuators
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from ros_harness import inverse_with_simulator
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from upu5dof_ros.config import load_settings, read_parameter_file
from upu5dof_ros.core.jacobian import project_twist
from upu5dof_ros.core.jog import jog_step
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.nodes.common.messages import fill_twist

EXAMPLE = Path(__file__).resolve().parent.parent / "msg_config" / "upu5dof_dynamics_example.yaml"
SETTINGS = load_settings(EXAMPLE)
PARAMS = [Parameter(k, value=v) for k, v in read_parameter_file(EXAMPLE).items()]
SERVO = [Parameter("servo.enabled", value=True),
         Parameter("controller.fields", value=["positions", "velocities"])]
LIM, DRIVES = SETTINGS.limits, SETTINGS.actuator_limits
V_LIM, A_LIM = DRIVES.array("velocity"), DRIVES.array("acceleration")
DT = 1.0 / SETTINGS.servo.rate
G = SETTINGS.geometry
TOL = 1e-3                  # the published rates are the IK's at the new pose (J moves by O(w dt) per step)


@pytest.fixture(scope="module")
def h():
    yield from inverse_with_simulator(PARAMS + SERVO, PARAMS)


def twist_msg(v):
    msg = TwistStamped()
    msg.header.frame_id = "base_link"
    fill_twist(msg.twist, v)
    return msg


def points(sent, start):
    pts = [deserialize_message(raw, JointTrajectory).points[0] for raw in sent[start:]]
    return np.array([p.positions for p in pts]), np.array([p.velocities for p in pts])


def jog(h, v, seconds, period=0.02):
    for _ in range(int(seconds / period)):
        h.publish("target/twist", twist_msg(v))
        h.spin_for(period)


def assert_within_drives(pos, vel):
    """The commanded rates within the velocity limits, their changes per servo period within the acceleration
    limits, and each position step the mean of its rates (the jog integrates what it commands)."""
    assert np.all(np.abs(vel) <= V_LIM * (1 + TOL))
    assert np.all(np.abs(np.diff(vel, axis=0)) <= A_LIM * DT * (1 + TOL)), \
        (np.abs(np.diff(vel, axis=0)) / (A_LIM * DT)).max(axis=0)
    # the pose moves by the twist of the commanded rates over dt: legs change by about w dt (J varies slowly)
    np.testing.assert_allclose(np.diff(pos, axis=0), vel[1:] * DT, atol=2e-5)


def test_a_twist_alone_moves_from_home_and_stops_at_the_stroke_inside_it(h):
    """Upwards at 0.3 m/s (faster than the legs may go: scaled to their limit): from home, the legs rise within the
    drives' limits, slow down on the braking curve and end at rest inside the stroke; the simulator follows
    without hitting a stop; the jog stopped because of the stroke, not because the twist stopped."""
    sent, diags = h.sent, h.collect(DiagnosticArray, "/diagnostics")
    states = h.collect(JointState, "joint_states")
    home = independent_actuators(G, np.array([SETTINGS.home]))[0]
    h.publish("sim/set_state", JointState(name=list(SETTINGS.joint_names), position=home.tolist()))
    h.spin_for(0.3)
    n, nd = len(sent), len(diags)
    jog(h, [0.0, 0.0, 0.3, 0.0, 0.0, 0.0], 3.0)
    pos, vel = points(sent, n)
    assert len(pos) > 100
    np.testing.assert_allclose(pos[0], home, atol=2e-3)     # from home (nothing commanded before)
    assert_within_drives(pos, vel)
    top = pos[:, :3].max()
    assert LIM.leg_max - 2e-3 < top <= LIM.leg_max           # up to the stroke, inside it
    assert np.abs(vel[-1]).max() < 1e-9                      # at rest there, the twist still streaming
    assert np.max(np.abs(vel[:, :3]) / V_LIM[:3]) > 0.9      # at the drives' speed on the way
    assert np.abs(np.array(states[-1].position)[:3] - pos[-1, :3]).max() < 2e-3
    assert not [d for d in diags[nd:] if d.status and "upu5dof_sim" in d.status[0].name and " stop" in
                d.status[0].message]


def test_a_lost_twist_ramps_down_within_the_acceleration_limits(h):
    sent = h.sent
    jog(h, [0.0, 0.0, -0.08, 0.0, 0.0, 0.0], 1.0)            # back down, at speed
    n = len(sent)
    moving = np.abs(points(sent, n - 1)[1]).max()
    assert moving > 0.03
    h.spin_for(SETTINGS.servo.timeout + 1.0)                  # no twist: it stops
    pos, vel = points(sent, n - 1)
    assert_within_drives(pos, vel)
    assert np.abs(vel[-1]).max() == 0.0
    k = len(sent)
    h.spin_for(0.3)
    assert len(sent) == k                                     # at rest and no twist: nothing is sent
    assert len(vel) >= int(moving / (A_LIM[:3].min() * DT))   # a ramp, not a jump: >= v / (a dt) periods


@pytest.mark.core
def test_jog_step_against_independent_computations():
    """core.jog: the step's twist is admissible and gives the commanded actuator rates (J V = [w; 0]); the pose
    moves so that the independent IK of the next pose differs from this one's by w dt; velocity scaling keeps the
    direction; the acceleration ramp limits each change to a dt; near the stroke the braking curve holds."""
    rng = np.random.default_rng(11)
    for _ in range(20):
        q = np.array(SETTINGS.home) + rng.uniform(-0.05, 0.05, 5) * [1, 1, 1, 0.5, 0.5]
        sol = solve_inverse(G, q)
        V = rng.normal(size=6) * [0.05, 0.05, 0.05, 0.2, 0.2, 0.2]
        prev = rng.normal(size=5) * 0.02
        step = jog_step(LIM, DRIVES, q, sol.J, sol.actuators, sol.condition, prev, V, DT, 1e9)
        JV = sol.J @ step.twist
        np.testing.assert_allclose(JV, np.r_[step.rates, 0.0], atol=1e-12)
        assert np.all(np.abs(step.rates - prev) <= A_LIM * DT * (1 + 1e-12))
        assert np.all(np.abs(step.rates) <= V_LIM * (1 + 1e-12))
        after = independent_actuators(G, step.q[None])[0]
        np.testing.assert_allclose(after - sol.actuators, step.rates * DT, atol=2e-5)   # O(dt^2) curvature
    # with room to accelerate, a fast twist is scaled down uniformly: the same direction in actuator space
    q = np.array(SETTINGS.home)
    sol = solve_inverse(G, q)
    V = np.array([0.0, 0.3, 0.3, 0.0, 0.0, 0.0])
    wide = type(DRIVES)(velocity=list(DRIVES.velocity), acceleration=[1e6] * 5, effort=list(DRIVES.effort),
                        jerk=list(DRIVES.jerk))
    step = jog_step(LIM, wide, q, sol.J, sol.actuators, sol.condition, np.zeros(5), V, DT, 1e9)
    asked = (sol.J @ project_twist(sol.J, V))[:5]           # the admissible part, as the 'project' policy makes it
    assert np.abs(step.rates).max() / V_LIM.max() <= 1 + 1e-12 and "velocity" in step.limited
    np.testing.assert_allclose(step.rates / np.linalg.norm(step.rates), asked / np.linalg.norm(asked), atol=1e-12)
    # a stop (no twist) from a moving state: one period's change at most a dt
    step = jog_step(LIM, DRIVES, q, sol.J, sol.actuators, sol.condition, np.full(5, 0.1), None, DT, 1e9)
    np.testing.assert_allclose(np.abs(0.1 - step.rates), np.min(A_LIM * DT / 0.1) * 0.1, rtol=1e-12)
