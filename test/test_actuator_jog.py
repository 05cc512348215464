"""Joint-space jogging: actuator rates in a sensor_msgs/JointState's velocity field on
target/actuator_jog, by joint name in any order (the actuators not named at rate 0), jogged within the same limits as
a twist (V = J^-1 [w; 0] into core.jog's step: uniform velocity scaling, stroke/angle braking, the acceleration
ramp, the conditioning and the clearance slowdown) with the same servo.timeout; unknown names, NaN and other bad
messages refused with the reason."""
import dataclasses

import numpy as np
import pytest
from helpers import GEOM, Trajectory, independent_actuators, pose_elementary
from jog_harness import (A_LIM, DT, HOME, SETTINGS, V_LIM, jog_msg, jog_node, points, reset, settle, statuses,
                         stream, stream_until)

from upu5dof_ros.core.clearance import ClearanceModel
from upu5dof_ros.core.errors import InputRejected
from upu5dof_ros.core.jog import JogClearance
from upu5dof_ros.core.jog_command import JogCommand
from upu5dof_ros.core.kernels import JIT
from upu5dof_ros.core.rates import twist_from_rates
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.nodes.inverse.servo import JogInput, Jogger, actuator_jog

ERROR = b"\x02"
NAMES = SETTINGS.joint_names


@pytest.mark.core
def test_actuator_rates_become_the_twist_that_moves_the_actuators_so():
    """For a motion q(t), its actuator rates (finite differences of independent leg lengths) as a command give its
    twist (finite differences of the elementary pose): V = J^-1 [w; 0]."""
    rng = np.random.default_rng(91)
    for _ in range(20):
        q0 = HOME + rng.uniform(-0.2, 0.2, 5) * [1, 1, 1, 0.5, 0.5]
        tr = Trajectory(GEOM, q0, rng.normal(size=5) * 0.1, np.zeros(5))
        sol = solve_inverse(GEOM, q0)
        V = JogCommand("actuators", tr.actuator_rates()).twist(pose_elementary(GEOM, q0)[1], sol.J)
        np.testing.assert_allclose(V, tr.twist(), atol=1e-8)


def run(command, steps, settings=SETTINGS, start=None, clearance=None):
    jogger, q, out = Jogger(), start, []
    for _ in range(steps):
        q = jogger.step(settings, q, command, None, clearance).q
        out.append((q, jogger.rates.copy()))
    return np.array([o[0] for o in out]), np.array([o[1] for o in out])


@pytest.mark.core
def test_the_jog_reaches_the_asked_rates_ramped_and_holds_the_others():
    """lambda and r2 asked: the rates ramp up by at most a dt per period to exactly what was asked, the actuators
    not named stay (independent IK of the poses), each named one moves by its rate x dt."""
    w = np.array([0.0, 0.05, 0.0, 0.0, -0.1])
    q, rates = run(JogCommand("actuators", w), 60 if JIT else 20)
    assert np.all(np.abs(np.diff(np.vstack([np.zeros(5), rates]), axis=0)) <= A_LIM * DT * (1 + 1e-12))
    np.testing.assert_allclose(rates[-1], w, atol=1e-15)
    act = independent_actuators(GEOM, np.vstack([HOME, q]))
    np.testing.assert_allclose(act[:, [0, 2, 3]], act[0, [0, 2, 3]] + np.zeros((len(act), 3)), atol=2e-5)
    np.testing.assert_allclose(np.diff(act, axis=0), rates * DT, atol=2e-5)


@pytest.mark.core
def test_rates_beyond_the_drives_are_scaled_uniformly():
    """r1 at 1 m/s and r3 at -0.5 m/s: five times the legs' 0.2 m/s, so both are scaled by 0.2, the ratio kept."""
    w = np.array([1.0, 0.0, -0.5, 0.0, 0.0])
    _, rates = run(JogCommand("actuators", w), 40 if JIT else 25)
    np.testing.assert_allclose(rates[-1], w * V_LIM[0] / 1.0, atol=1e-12)


@pytest.mark.core
def test_the_actuator_jog_stops_at_the_stroke_and_before_a_collision():
    """The three legs up at their limit speed: at rest at the end, at the stroke, inside it; r1 alone: the platform
    tilts, at rest at the beta limit (no drive sets beta: braked with the angles' acceleration). Towards leg 1's
    cylinder with the fat spindle (test_clearance_jog's case, as actuator rates): the clearance never below
    limits.min_clearance, at rest."""
    lim = SETTINGS.limits
    q, rates = run(JogCommand("actuators", np.array([0.2, 0.2, 0.2, 0, 0])), 200 if JIT else 150)
    legs = independent_actuators(GEOM, q)[:, :3]
    assert lim.leg_max - 2e-3 < legs.max() <= lim.leg_max and not np.any(rates[-1])
    q, rates = run(JogCommand("actuators", np.array([0.2, 0, 0, 0, 0])), 250 if JIT else 150)
    assert lim.beta[1] - 2e-3 < q[:, 1].max() <= lim.beta[1] and not np.any(rates[-1])
    assert independent_actuators(GEOM, q)[:, 0].max() < lim.leg_max
    fat = dataclasses.replace(SETTINGS.bodies, spindle_length=0.45, spindle_radius=0.08)
    p1 = np.array([0.455, -0.294, -0.329, -0.239, 1.078])
    near = HOME + 0.8 * (p1 - HOME)
    towards = twist_from_rates(GEOM, near, (p1 - near) / np.abs(p1 - near).max() * 0.3)
    w = (solve_inverse(GEOM, near).J @ towards)[:5]
    model = ClearanceModel(GEOM, fat)
    rule = JogClearance(model, SETTINGS.limits_min_clearance, SETTINGS.servo.clearance_slowdown)
    q, rates = run(JogCommand("actuators", w), 300 if JIT else 60, start=near, clearance=rule)
    d = np.array([model.distance(x) for x in q])
    assert d.min() >= SETTINGS.limits_min_clearance and d[0] > d[-1]
    if JIT:
        assert d[-1] - SETTINGS.limits_min_clearance < 1e-4 and np.abs(rates[-1]).max() < 1e-4


@pytest.mark.parametrize("fields, reason", [
    (dict(name=["r9"], velocity=[0.1]), r"unknown joint\(s\) 'r9' \(joint_names: r1, r2, r3, alpha, lambda\)"),
    (dict(name=["r1", "Lambda"], velocity=[0.1, 0.1]), r"unknown joint\(s\) 'Lambda'"),
    (dict(name=["r1"], velocity=[float("nan")]), "velocity contains NaN or Inf"),
    (dict(name=["r1", "r2"], velocity=[0.1, float("inf")]), "velocity contains NaN or Inf"),
    (dict(name=["r1", "r2"], velocity=[0.1]), "has 1 velocities for 2 names"),
    (dict(name=["r1", "r1"], velocity=[0.1, 0.1]), "names 'r1' more than once"),
    (dict(name=[], velocity=[]), "names no joint"),
    (dict(name=["r1"], velocity=[0.1], position=[1.1]), "takes velocities only: position has 1"),
    (dict(name=["r1"], velocity=[0.1], effort=[5.0]), "takes velocities only: .* effort 1 values"),
    (dict(name=["alpha"], velocity=[1e300]), r"velocity of alpha \(1e\+300\) exceeds limits.max_speed = 100"),
])
def test_bad_messages_are_refused_with_the_reason(fields, reason):
    with pytest.raises(InputRejected, match=reason):
        actuator_jog(SETTINGS, jog_msg(fields.pop("name"), fields.pop("velocity"), **fields))


def test_the_names_in_any_order_and_servo_off():
    cmd = actuator_jog(SETTINGS, jog_msg(["lambda", "r1", "alpha"], [0.3, -0.1, 0.2]))
    assert cmd.kind == "actuators"
    np.testing.assert_array_equal(cmd.value, [-0.1, 0.0, 0.0, 0.2, 0.3])
    off = JogInput()
    with pytest.raises(InputRejected, match="servo.enabled is false"):
        off.take_actuators(dataclasses.replace(SETTINGS, servo=dataclasses.replace(SETTINGS.servo, enabled=False)),
                           jog_msg(["r1"], [0.1]), 0.0)
    assert off.command is None


# -- through the inverse node ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def h():
    yield from jog_node()


def test_the_node_moves_the_named_actuators_at_the_asked_rates_and_stops_at_the_timeout(h):
    """lambda and r2 (in that order) streamed: the set-points' rates reach [0, 0.05, 0, 0, -0.1] (the inverse
    solution's at each new pose, O(w dt) from the step's), the others' positions stay; the stream stopped, the
    rates ramp down from servo.timeout after the last message on, within the acceleration limits, to rest; then
    nothing is sent."""
    reset(h)
    n = len(h.sent)
    msg = jog_msg(["lambda", "r2"], [-0.1, 0.05])
    stream(h, "target/actuator_jog", msg, 0.6)
    last = h.node.jog_input.received
    settle(h)
    pos, vel, t = points(h, n)
    steady = np.abs(vel - [0, 0.05, 0, 0, -0.1]).max(axis=1) < 1e-5
    assert steady.sum() > 20
    np.testing.assert_allclose(pos[:, [0, 2, 3]], pos[0, [0, 2, 3]] + np.zeros((len(pos), 3)), atol=1e-4)
    assert np.all(np.abs(np.diff(vel, axis=0)) <= A_LIM * DT * (1 + 1e-3))
    down = np.flatnonzero(t > last)
    first = down[np.argmax(np.abs(vel[down, 4]) < 0.1 - 1e-5)]       # the first set-point of the ramp down
    assert SETTINGS.servo.timeout <= t[first] - last <= SETTINGS.servo.timeout + 0.1, t[first] - last
    assert not np.any(vel[-1]) and h.node.jog_status.state == "stopped"
    k = len(h.sent)
    h.spin_for(0.3)
    assert len(h.sent) == k


def test_the_node_scales_rates_beyond_the_drives_uniformly(h):
    reset(h)
    n = len(h.sent)
    stream(h, "target/actuator_jog", jog_msg(["r3", "r1"], [-0.5, 1.0]), 0.5)
    _, vel, _ = points(h, n)
    np.testing.assert_allclose(vel[-1], [0.2, 0, -0.1, 0, 0], atol=1e-4)
    assert h.node.jog_status.state == "slowing_velocity"


@pytest.mark.parametrize("names, velocities, reason", [
    (["r9"], [0.1], "unknown joint(s) 'r9'"),
    (["r1", "alpha"], [0.1, float("nan")], "velocity contains NaN or Inf"),
])
def test_the_node_refuses_unknown_names_and_nan_with_the_reason(h, names, velocities, reason):
    """ERROR on /diagnostics with the reason, servo/status 'refused', nothing sent; a jog under way stops."""
    reset(h)
    stream(h, "target/actuator_jog", jog_msg(["r2"], [0.05]), 0.4)
    n, nd = len(h.sent), len(h.diags)
    assert stream_until(h, "target/actuator_jog", jog_msg(names, velocities), lambda: any(
        level == ERROR and f"rejected: target/actuator_jog: {reason}" in msg for level, msg in statuses(h, nd)), 3.0)
    settle(h)
    _, vel, _ = points(h, n - 1)
    assert np.abs(vel[0]).max() > 0.04 and not np.any(vel[-1])        # ramped down from the jog under way
    assert h.node.jog_status.state == "refused"
    k = len(h.sent)
    stream(h, "target/actuator_jog", jog_msg(names, velocities), 0.3)
    assert len(h.sent) == k
