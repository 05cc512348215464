"""Jogging near a collision (MoveIt Servo's collision check): core.jog slows a jog that closes in on
another body through servo.clearance_slowdown to a stop at limits.min_clearance, never below it, holds a step that
would still cross it (naming the pair), and does not slow a jog away from it; through the inverse node, the jog's
set-points on platform/clearance do the same. The collision is built with a long, fat spindle (as in
test_clearance_nodes): P1, tilted towards leg 1, puts leg 1's cylinder into it."""
import dataclasses
import time

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped
from helpers import GEOM
from rclpy.parameter import Parameter
from ros_harness import Harness
from std_msgs.msg import Float64

from upu5dof_ros.config import load_settings
from upu5dof_ros.core.clearance import ClearanceModel, clearance
from upu5dof_ros.core.jog import JogClearance, clearance_scale, jog_step
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.core.rates import twist_from_rates
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.nodes.common.messages import fill_pose, fill_twist

SETTINGS = load_settings()
LIM, DRIVES, DT = SETTINGS.limits, SETTINGS.actuator_limits, 1.0 / SETTINGS.servo.rate
D_MIN, D_SLOW = SETTINGS.limits_min_clearance, SETTINGS.servo.clearance_slowdown
FAT = dataclasses.replace(SETTINGS.bodies, spindle_length=0.45, spindle_radius=0.08)
HOME = np.array(SETTINGS.home)
P1 = np.array([0.455, -0.294, -0.329, -0.239, 1.078])
NEAR = HOME + 0.8 * (P1 - HOME)                            # about 41 mm from leg 1's cylinder: inside the band
#: The twist from NEAR towards P1, alpha at 0.3 rad/s (faster than the drives: the velocity scaling acts first).
TOWARDS = twist_from_rates(GEOM, NEAR, (P1 - NEAR) / np.abs(P1 - NEAR).max() * 0.3)


def run(q, twist, steps, rule, rates=None):
    """`steps` jog steps from q (at rest unless `rates`) along a constant twist: (clearances of the poses, the
    steps)."""
    rates = np.zeros(5) if rates is None else rates
    out = []
    for _ in range(steps):
        sol = solve_inverse(GEOM, q)
        step = jog_step(LIM, DRIVES, q, sol.J, sol.actuators, sol.condition, rates, twist, DT,
                        SETTINGS.servo.slowdown_condition, rule)
        q, rates = step.q, step.rates
        out.append(step)
    return np.array([clearance(GEOM, FAT, s.q).distance for s in out]), out


@pytest.mark.parametrize("d, expected", [(0.1, 1.0), (D_SLOW, 1.0), (0.5 * (D_MIN + D_SLOW), 0.5), (D_MIN, 0.0),
                                         (0.0, 0.0), (-0.01, 0.0), (D_MIN + 0.1 * (D_SLOW - D_MIN), 0.1)])
def test_clearance_scale_is_the_linear_band(d, expected):
    assert clearance_scale(d, D_MIN, D_SLOW) == pytest.approx(expected, abs=1e-12)
    assert clearance_scale(d, D_MIN, D_MIN) == (1.0 if d > D_MIN else 0.0)          # no band: a step at d_min


def test_a_jog_into_a_collision_slows_down_to_a_stop_at_min_clearance():
    """From NEAR towards P1: without the rule the jog runs into leg 1 (the test's premise); with it the clearance
    falls monotonically to limits.min_clearance and stays at or above it, the jog slows down inside the band
    (its speed over the distance left to d_min is bounded) and ends at rest; 'clearance' says why."""
    assert D_MIN < clearance(GEOM, FAT, NEAR).distance < D_SLOW
    free, free_steps = run(NEAR, TOWARDS, 60, None)
    assert free.min() < 0.0
    rule = JogClearance(ClearanceModel(GEOM, FAT), D_MIN, D_SLOW)
    d, steps = run(NEAR, TOWARDS, 400, rule)
    assert np.all(np.diff(d) <= 1e-12) and d.min() >= D_MIN
    assert d[-1] - D_MIN < 1e-5                                  # came up to it ...
    assert np.abs(steps[-1].rates).max() < 1e-6                  # ... and stopped there
    np.testing.assert_allclose([s.clearance for s in steps], d, rtol=1e-12)
    assert all("clearance" in s.limited for s in steps[5:])
    # the speed falls with the distance left: the actuator rates' largest share of their limits per mm left to
    # d_min, which a jog at constant speed would make grow without bound
    def share(steps):
        return np.array([np.max(np.abs(s.rates) / DRIVES.array("velocity")) for s in steps])
    speed = share(steps)
    assert np.all(speed[:25] <= share(free_steps)[:25] + 1e-12) and speed[25] < 0.7 * share(free_steps)[25]
    band = d < D_MIN + 0.2 * (D_SLOW - D_MIN)
    assert band.sum() > 50
    assert np.max(speed[band]) < 0.5 * speed.max()
    ratio = speed[band] / (d[band] - D_MIN + 1e-12)
    assert ratio.max() < 2.0 * ratio[:5].max()


def test_a_step_that_would_cross_min_clearance_is_held_and_names_the_pair():
    """Moving fast just outside d_min (rates from a jog without the rule, too fast to brake within the
    acceleration limits): the step is not taken, the pose is held at rest, and the collision it would have come
    to names the pair."""
    _, free = run(NEAR, TOWARDS, 60, None)
    model = ClearanceModel(GEOM, FAT)
    k = next(i for i, s in enumerate(free) if model.distance(free[i + 1].q) < D_MIN)   # the last pose above it
    q, rates = free[k].q, free[k].rates
    rule = JogClearance(model, D_MIN, D_SLOW)
    sol = solve_inverse(GEOM, q)
    step = jog_step(LIM, DRIVES, q, sol.J, sol.actuators, sol.condition, rates, TOWARDS, DT,
                    SETTINGS.servo.slowdown_condition, rule)
    assert step.limited == ("hold", "clearance")
    np.testing.assert_array_equal(step.q, q)
    assert not np.any(step.rates) and not np.any(step.twist)
    assert step.collision is not None and step.collision.pair == ("r1_cylinder", "spindle")
    assert step.collision.distance < D_MIN
    assert step.clearance == pytest.approx(model.distance(q), rel=1e-12)


def test_a_jog_away_is_not_slowed_even_below_min_clearance():
    """Below d_min (the rule tightened after the pose was reached) only steps away are taken: the reverse twist
    moves at the unslowed speed, and the clearance grows."""
    model = ClearanceModel(GEOM, FAT)
    d_here = model.distance(NEAR)
    rule = JogClearance(model, d_here + 0.01, d_here + 0.05)
    d, steps = run(NEAR, -TOWARDS, 30, rule)
    free_d, free = run(NEAR, -TOWARDS, 30, None)
    assert np.all(np.diff(np.r_[d_here, d]) > 0.0)
    np.testing.assert_allclose(d, free_d, rtol=1e-12)                       # the same steps as without the rule
    assert all("clearance" not in s.limited and "hold" not in s.limited for s in steps)
    _, towards = run(NEAR, TOWARDS, 3, rule)                                # closing in: held at once
    assert all(s.limited == ("hold", "clearance") for s in towards)


# -- through the inverse node ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def h():
    from upu5dof_ros.nodes.inverse.node import InverseNode
    rclpy.init()
    # 'project': the streamed twist, admissible at NEAR, is off the constraint at the poses the jog moves through
    # (checked at the present set-point under the node's constraint_policy, docs/jogging.md)
    node = InverseNode(parameter_overrides=[Parameter("servo.enabled", value=True),
                                            Parameter("constraint_policy", value="project"),
                                            Parameter("bodies.spindle_length", value=0.45),
                                            Parameter("bodies.spindle_radius", value=0.08)])
    harness = Harness(node)
    harness.sent = []                 # platform/clearance as published, in-process (its Float64 is reused)
    publish = node.clearance_pub.publish
    node.clearance_pub.publish = lambda msg: (harness.sent.append(msg.data), publish(msg))
    harness.collect(Float64, "platform/clearance")
    assert harness.spin_until(lambda: node.wanted(node.clearance_pub))
    yield harness
    harness.close()
    rclpy.shutdown()


def test_the_node_jog_stops_at_min_clearance(h):
    """target/pose at NEAR, then target/twist towards P1 streamed: every jog set-point's clearance (platform/
    clearance) falls to limits.min_clearance and never below; /diagnostics notes the slowdown."""
    node, sent = h.nodes[0], h.sent
    pose = PoseStamped()
    pose.header.frame_id = "base_link"
    fill_pose(pose.pose, *q_to_position_quaternion(GEOM, NEAR))
    n = len(sent)
    h.publish("target/pose", pose)
    assert h.spin_until(lambda: len(sent) > n)
    assert sent[-1] == pytest.approx(clearance(GEOM, FAT, NEAR).distance, rel=1e-9)
    n = len(sent)
    twist = TwistStamped()
    twist.header.frame_id = "base_link"
    fill_twist(twist.twist, TOWARDS)
    diags = h.collect(DiagnosticArray, "/diagnostics")
    deadline = time.monotonic() + 20.0
    while time.monotonic() < deadline and not (len(sent) > n + 50 and sent[-1] - D_MIN < 1e-4):
        h.publish("target/twist", twist)                     # streamed, as a teleop device does (within the timeout)
        h.spin_for(0.02)
    d = np.array(sent[n:])
    assert len(d) > 50 and d[-1] - D_MIN < 1e-4, d[-5:]
    assert d.min() >= D_MIN and np.all(np.diff(d) <= 1e-12)
    assert d[0] == pytest.approx(clearance(GEOM, FAT, NEAR).distance, abs=2e-3), (len(d), d[:8])
    assert h.spin_until(lambda: any("jog slowed by" in s.message and "clearance" in s.message
                                    for dd in diags for s in dd.status if "upu5dof_inverse" in s.name), 3.0)
    assert node.jogger.collision is None                      # slowed down to it: no step needed holding
