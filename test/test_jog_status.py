"""The jogger's state on servo/status: one vocabulary (core.jog.JOG_STATES), each state named
from a step by core.jog.jog_state, every one listed in docs/jogging.md, and each reached through the inverse node
and published (std_msgs/String, when it changes, latched): moving, slowing at the velocity, conditioning, stroke
and clearance limits, halted at the stroke, the singularity and the clearance, held, timed out, refused, stopped."""
import re
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from helpers import GEOM
from jog_harness import SETTINGS, V_LIM, jog_node, reset, settle, statuses, stream, stream_until, twist_msg
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from upu5dof_ros.core.clearance import ClearanceModel
from upu5dof_ros.core.jog import HALTED_SHARE, JOG_STATES, jog_state
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.core.rates import twist_from_rates
from upu5dof_ros.nodes.common.messages import fill_pose

DOCS = Path(__file__).resolve().parent.parent / "docs" / "jogging.md"
LATCHED = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
FAST, SLOW, STILL = V_LIM * 0.5, V_LIM * 0.1 * HALTED_SHARE, np.zeros(5)
#: The fat spindle and the jog into leg 1's cylinder of test_clearance_jog.
HOME = np.array(SETTINGS.home)
P1 = np.array([0.455, -0.294, -0.329, -0.239, 1.078])
NEAR = HOME + 0.8 * (P1 - HOME)
TOWARDS = twist_from_rates(GEOM, NEAR, (P1 - NEAR) / np.abs(P1 - NEAR).max() * 0.3)
FAT = [Parameter("bodies.spindle_length", value=0.45), Parameter("bodies.spindle_radius", value=0.08)]


@pytest.mark.core
@pytest.mark.parametrize("limited, rates, commanded, refused, state", [
    ((), STILL, False, False, "stopped"),                      # nothing asked, at rest
    ((), STILL, True, False, "stopped"),                       # a zero twist, at rest
    (("acceleration",), FAST, True, False, "moving"),          # ramping up: the acceleration limit is no slowdown
    (("acceleration",), FAST, False, False, "timeout"),        # the command is stale: ramping down
    (("velocity",), FAST, True, False, "slowing_velocity"),
    (("velocity",), SLOW, True, False, "slowing_velocity"),    # the velocity limit never halts
    (("velocity", "condition"), FAST, True, False, "slowing_condition"),
    (("condition",), SLOW, True, False, "halted_singularity"),
    (("velocity", "condition", "stroke/angle limit"), FAST, True, False, "slowing_limit"),
    (("stroke/angle limit", "acceleration"), SLOW, True, False, "halted_limit"),
    (("stroke/angle limit", "clearance"), FAST, True, False, "slowing_clearance"),
    (("velocity", "clearance"), STILL, True, False, "halted_clearance"),
    (("hold", "clearance"), STILL, True, False, "hold"),
    (("hold",), STILL, True, False, "hold"),                   # the safety net
    (("velocity",), FAST, False, True, "refused"),             # refused, ramping down ...
    ((), STILL, False, True, "refused"),                       # ... and at rest until a command is taken
])
def test_jog_state_names_each_case(limited, rates, commanded, refused, state):
    assert jog_state(limited, rates, V_LIM, commanded, refused) == state


def test_docs_list_every_state_once():
    text = DOCS.read_text(encoding="utf-8")
    listed = re.findall(r"^\| `([a-z_]+)` \| ", text.split("## States", 1)[1].split("\n## ", 1)[0], re.M)
    assert listed == list(JOG_STATES)


# -- through the inverse node ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def h():
    for harness in jog_node():
        harness.delivered = []
        harness.client.create_subscription(String, "servo/status", lambda m: harness.delivered.append(m.data),
                                           LATCHED)
        yield harness


def seen(h, start):
    return [s for _, s in h.states[start:]]


def wait_state(h, topic, msg, state, timeout=10.0):
    assert stream_until(h, topic, msg, lambda: h.node.jog_status.state == state, timeout), \
        (state, seen(h, 0)[-8:])


def test_each_state_is_reached_and_published(h):
    """Every state of JOG_STATES, reached through the node (below) and delivered on servo/status in the order it was
    published (in-process), after the latched 'stopped' of the start."""
    stroke_and_back(h)
    conditioning(h)
    collision(h)
    assert h.spin_until(lambda: h.delivered == ["stopped", *seen(h, 0)], 3.0), (h.delivered, seen(h, 0))
    assert set(h.delivered) == set(JOG_STATES), set(JOG_STATES) - set(h.delivered)


def stroke_and_back(h):
    """Latched 'stopped' at start; a slow v_z moves; a fast one is scaled to the drives' velocity, brakes at the
    stroke and halts there; up to a lost twist's ramp down ('timeout') and the stop; a refused twist."""
    assert h.spin_until(lambda: h.delivered, 5.0) and h.delivered[0] == "stopped", h.delivered   # latched
    n = len(h.states)
    wait_state(h, "target/twist", twist_msg([0, 0, 0.01, 0, 0, 0]), "moving")
    wait_state(h, "target/twist", twist_msg([0, 0, 0.3, 0, 0, 0]), "slowing_velocity")
    wait_state(h, "target/twist", twist_msg([0, 0, 0.3, 0, 0, 0]), "halted_limit")
    assert max(h.node.jogger.sol.ik.legs) > SETTINGS.limits.leg_max - 1e-3
    settle(h)
    stream(h, "target/twist", twist_msg([0, 0, -0.1, 0, 0, 0]), 0.4)
    settle(h)
    states = seen(h, n)
    assert states[:4] == ["moving", "slowing_velocity", "slowing_limit", "halted_limit"], states
    assert states[-3:] == ["moving", "timeout", "stopped"], states
    wait_state(h, "target/twist", twist_msg([0, 0, 0.01, 0, 0, 0], "world"), "refused")


def conditioning(h):
    """servo.slowdown_condition below the present condition number: slowing; limits.max_condition just above it
    (the factor 1e-4): halted at the singularity, where the pose hardly moves."""
    reset(h)
    n = len(h.states)
    try:
        assert h.node.set_parameters([Parameter("servo.slowdown_condition", value=1.0)])[0].successful
        wait_state(h, "target/twist", twist_msg([0, 0, 0.01, 0, 0, 0]), "slowing_condition")
        settle(h)
        c, q = h.node.jogger.sol.condition, h.node.jogger.sol.q.copy()
        assert h.node.set_parameters([Parameter("limits.max_condition", value=c * (1 + 1e-4))])[0].successful
        wait_state(h, "target/twist", twist_msg([0, 0, 0.01, 0, 0, 0]), "halted_singularity")
        stream(h, "target/twist", twist_msg([0, 0, 0.01, 0, 0, 0]), 0.3)
        assert h.node.jog_status.state == "halted_singularity"
        assert np.abs(h.node.jogger.sol.q - q).max() < 1e-6
    finally:
        h.node.set_parameters([Parameter("limits.max_condition", value=SETTINGS.limits.max_condition),
                               Parameter("servo.slowdown_condition", value=SETTINGS.servo.slowdown_condition)])
        reset(h)
    states = seen(h, n)
    assert states.index("slowing_condition") < states.index("halted_singularity"), states


def collision(h):
    """The fat spindle, from NEAR towards leg 1 (as test_clearance_jog): slowing in the clearance band, halted at
    limits.min_clearance; then limits.min_clearance raised above the present clearance: a step closer is held."""
    reset(h)
    n, nd = len(h.states), len(h.diags)
    towards = twist_msg(TOWARDS)
    try:
        assert h.node.set_parameters([*FAT, Parameter("constraint_policy", value="project")])[0].successful
        pose = PoseStamped()
        pose.header.frame_id = "base_link"
        fill_pose(pose.pose, *q_to_position_quaternion(GEOM, NEAR))
        h.publish("target/pose", pose)
        assert h.spin_until(lambda: h.node._last_q is not None and np.allclose(h.node._last_q, NEAR), 3.0)
        wait_state(h, "target/twist", towards, "slowing_clearance")
        wait_state(h, "target/twist", towards, "halted_clearance", 25.0)
        settle(h)
        d = ClearanceModel(GEOM, h.node.settings.bodies).distance(h.node.jogger.sol.q)
        assert d - SETTINGS.limits_min_clearance < 1e-4
        assert h.node.set_parameters([Parameter("limits.min_clearance", value=d + 0.01),
                                      Parameter("servo.clearance_slowdown", value=d + 0.05)])[0].successful
        wait_state(h, "target/twist", towards, "hold")
        assert h.spin_until(lambda: any("jog held: clearance:" in msg for _, msg in statuses(h, nd)), 3.0)
    finally:
        h.node.set_parameters([Parameter("limits.min_clearance", value=SETTINGS.limits_min_clearance),
                               Parameter("servo.clearance_slowdown", value=SETTINGS.servo.clearance_slowdown)])
        settle(h)
        reset(h)
        h.node.set_parameters([Parameter("bodies.spindle_length", value=SETTINGS.bodies.spindle_length),
                               Parameter("bodies.spindle_radius", value=SETTINGS.bodies.spindle_radius),
                               Parameter("constraint_policy", value="reject")])
    states = seen(h, n)
    assert states.index("slowing_clearance") < states.index("halted_clearance") < states.index("hold"), states
