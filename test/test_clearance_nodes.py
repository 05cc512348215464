"""limits.min_clearance in the nodes through real DDS: the inverse node refuses a target, a trajectory
point and a path whose clearance is below it (log + /diagnostics naming the pair, no command on any output),
publishes platform/clearance for what it commands, accepts everything with limits.check_clearance false, rebuilds
its model on a parameter change; the simulator stops at bodies that interpenetrate. The collisions are built with a
long, fat spindle (bodies.spindle_length 0.45 m, bodies.spindle_radius 0.08 m): home is far from every body, and
P1, tilted towards leg 1, puts leg 1's cylinder into the spindle."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Transform
from helpers import GEOM, independent_actuators
from nav_msgs.msg import Path as NavPath
from rclpy.parameter import Parameter
from ros_harness import Harness, Sent
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint
from visualization_msgs.msg import MarkerArray

from inverse_harness import set_params
from upu5dof_ros.config import load_settings, read_parameter_file
from upu5dof_ros.core.clearance import clearance
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.nodes.inverse.node import InverseNode
from upu5dof_ros.nodes.common.messages import duration, fill_pose, fill_transform
from upu5dof_ros.nodes.sim.node import SimNode

SETTINGS = load_settings()
FAT = dataclasses.replace(SETTINGS.bodies, spindle_length=0.45, spindle_radius=0.08)
FAT_PARAMS = [Parameter("bodies.spindle_length", value=0.45), Parameter("bodies.spindle_radius", value=0.08)]
HOME = np.array(SETTINGS.home)
P1 = np.array([0.455, -0.294, -0.329, -0.239, 1.078])      # r1_cylinder into the spindle by about 45 mm
NEAR = HOME + 0.8 * (P1 - HOME)                            # on the way there: about 41 mm
PAIR = "r1_cylinder and spindle"
OUTPUTS = ("command_pub", "plan_command_pub", "controller_pub", "plan_controller_pub", "commands_pub",
           "setpoint_pub", "clearance_pub")
EXAMPLE = Path(__file__).resolve().parent.parent / "msg_config" / "upu5dof_dynamics_example.yaml"
MASS_PARAMS = [Parameter(k, value=v) for k, v in read_parameter_file(EXAMPLE).items()]
ERROR = b"\x02"


@pytest.fixture(scope="module")
def h():
    rclpy.init()
    node = InverseNode(parameter_overrides=FAT_PARAMS)
    harness = Harness(node)
    harness.sent = {name: Sent(getattr(node, name)) for name in OUTPUTS}      # in-process: nothing is lost (counted
    # only: the node reuses some message objects; their values are read from the DDS copies)
    for msg_type, topic in ((JointTrajectory, "controller/joint_trajectory"), (Float64MultiArray,
                            "controller/commands"), (Float64, "platform/clearance"), (JointState, "actuator/setpoint"),
                           (MarkerArray, "markers")):
        harness.collect(msg_type, topic)              # subscribed: the node builds and sends these outputs
    assert harness.spin_until(lambda: all(node.wanted(getattr(node, n)) for n in (*OUTPUTS[2:], "marker_pub")
                                          if "plan" not in n))
    yield harness
    harness.close()
    rclpy.shutdown()


@pytest.fixture(autouse=True)
def fresh(h):
    h.call(Trigger, "/upu5dof_inverse/reset", Trigger.Request())
    yield


def pose_msg(q, sec=1):
    msg = PoseStamped()
    msg.header.stamp, msg.header.frame_id = Time(sec=sec), "base_link"
    fill_pose(msg.pose, *q_to_position_quaternion(GEOM, q))
    return msg


def trajectory_msg(qs):
    msg = MultiDOFJointTrajectory()
    msg.header.frame_id = "base_link"
    for k, q in enumerate(qs):
        pt = MultiDOFJointTrajectoryPoint(time_from_start=duration(0.5 * (k + 1)))
        pt.transforms = [fill_transform(Transform(), *q_to_position_quaternion(GEOM, q))]
        msg.points.append(pt)
    return msg


def path_msg(qs):
    msg = NavPath()
    msg.header.frame_id = "base_link"
    msg.poses = [pose_msg(q, 0) for q in qs]
    return msg


def counts(h):
    return {name: len(box) for name, box in h.sent.items()}


def refused(h, topic, msg, match, timeout=5.0):
    """Publish msg: an ERROR on /diagnostics containing every text of `match` comes, and no output is sent."""
    diags = h.collect(DiagnosticArray, "/diagnostics")
    before, n = counts(h), len(diags)
    h.publish(topic, msg)

    def seen():
        return next((d.status[0].message for d in diags[n:] if d.status and "upu5dof_inverse" in d.status[0].name
                     and d.status[0].level == ERROR and all(t in d.status[0].message for t in match)), None)
    assert h.spin_until(lambda: seen() is not None, timeout), (match, [d.status[0].message for d in diags[n:]])
    assert counts(h) == before, "a refused target produced output"    # the callback ended before its diagnostics
    return seen()


def accepted(h, topic, msg, output="command_pub", timeout=5.0):
    box = h.sent[output]
    n = len(box)
    h.publish(topic, msg)
    assert h.spin_until(lambda: len(box) > n, timeout), f"nothing on {output}"
    return box[n:]


def test_a_target_below_min_clearance_is_refused_naming_the_pair(h):
    c = clearance(GEOM, FAT, P1)
    assert c.distance < 0.0 and c.pair == ("r1_cylinder", "spindle")        # the test's own premise
    text = refused(h, "target/pose", pose_msg(P1), ("target/pose: clearance: ", PAIR,
                                                    "below limits.min_clearance 5 mm"))
    assert f"interpenetrate by {-c.distance * 1e3:.3f} mm" in text
    assert h.nodes[0].status.rejected == 1
    accepted(h, "target/pose", pose_msg(NEAR))                             # the next one is served


def test_platform_clearance_is_the_commanded_pose_clearance(h):
    """For an accepted target: platform/clearance is core.clearance of that pose (through DDS), and the markers
    draw the closest pair as a line as long as the distance."""
    box = h.collect(Float64, "platform/clearance")
    markers = h.collect(MarkerArray, "markers")
    n, nm = len(box), len(markers)
    accepted(h, "target/pose", pose_msg(NEAR))
    assert h.spin_until(lambda: len(box) > n)
    expected = clearance(GEOM, FAT, NEAR)
    assert 0.005 < expected.distance < 0.05
    assert box[-1].data == pytest.approx(expected.distance, rel=1e-9, abs=1e-12)

    def drawn():
        return next((mk for a in markers[nm:] for mk in a.markers if mk.ns == "clearance"), None)
    for _ in range(20):                             # markers are throttled to marker_rate: ask again until drawn
        if h.spin_until(lambda: drawn() is not None, 0.25):
            break
        h.publish("target/pose", pose_msg(NEAR))
    assert drawn() is not None
    mk = drawn()
    a, b = (np.array([p.x, p.y, p.z]) for p in mk.points)
    assert np.linalg.norm(a - b) == pytest.approx(expected.distance, rel=1e-9)
    assert " and ".join(expected.pair) in mk.text


def test_a_trajectory_is_refused_at_its_first_point_below_min_clearance(h):
    qs = [HOME, NEAR, P1, P1, HOME]
    refused(h, "target/trajectory", trajectory_msg(qs), ("target/trajectory: point 2: clearance: ", PAIR))
    accepted(h, "target/trajectory", trajectory_msg(qs[:2]), "plan_command_pub")   # the points before it: a plan


def test_a_one_point_trajectory_is_checked_like_a_pose(h):
    refused(h, "target/trajectory", trajectory_msg([P1]), ("target/trajectory: point 0: clearance: ", PAIR))
    box = h.collect(Float64, "platform/clearance")
    n = len(box)
    accepted(h, "target/trajectory", trajectory_msg([NEAR]), "clearance_pub")
    assert h.spin_until(lambda: len(box) > n)
    assert box[-1].data == pytest.approx(clearance(GEOM, FAT, NEAR).distance, rel=1e-9)


def test_a_path_through_a_collision_is_refused_on_diagnostics(h):
    """HOME -> NEAR -> P1: the planner (in the worker process) refuses the path at its first s below
    limits.min_clearance, before P1, and the reason reaches /diagnostics like the other path refusals."""
    text = refused(h, "target/path", path_msg([HOME, NEAR, P1]),
                   ("target/path: path refused at s = ", "clearance: ", PAIR, "below limits.min_clearance"),
                   timeout=120.0)
    s = float(text.split("s = ")[1].split(":")[0])
    assert 1.0 < s < 2.0, text                                 # on the second segment (s counts the waypoints)


def test_check_clearance_false_accepts_the_colliding_target_and_still_publishes_it(h):
    box = h.collect(Float64, "platform/clearance")
    try:
        assert set_params(h, [Parameter("limits.check_clearance", value=False)])[0].successful
        n = len(box)
        accepted(h, "target/pose", pose_msg(P1))
        accepted(h, "target/trajectory", trajectory_msg([HOME, P1, HOME]), "plan_command_pub")
        assert h.spin_until(lambda: len(box) > n)
        assert box[n].data == pytest.approx(clearance(GEOM, FAT, P1).distance, rel=1e-9)      # negative: told
    finally:
        assert set_params(h, [Parameter("limits.check_clearance", value=True)])[0].successful
    refused(h, "target/pose", pose_msg(P1), (PAIR,))


def test_a_parameter_change_rebuilds_the_model(h):
    """The default spindle (0.15 m long, 0.04 m radius) clears P1; limits.min_clearance above a pose's clearance
    refuses it (the pair of the new model)."""
    slim = dataclasses.replace(FAT, spindle_length=0.15, spindle_radius=0.04)
    c = clearance(GEOM, slim, P1)
    assert c.distance > 0.1
    try:
        assert set_params(h, [Parameter("bodies.spindle_length", value=0.15),
                              Parameter("bodies.spindle_radius", value=0.04)])[0].successful
        accepted(h, "target/pose", pose_msg(P1))
        assert set_params(h, [Parameter("limits.min_clearance", value=c.distance + 1e-3)])[0].successful
        refused(h, "target/pose", pose_msg(P1), (" and ".join(c.pair), f"below limits.min_clearance "
                                                 f"{(c.distance + 1e-3) * 1e3:g} mm"))
    finally:
        assert set_params(h, [Parameter("limits.min_clearance", value=0.005)] + FAT_PARAMS)[0].successful
    refused(h, "target/pose", pose_msg(P1), (PAIR,))


def test_the_simulator_stops_at_a_collision_and_refuses_commands_until_set_state(h):
    """sim/set_state into P1 (inside the limits, but the fat spindle interpenetrates leg 1's cylinder): the next
    publish reports the collision (ERROR naming the pair), the machine holds still, commands are refused; a
    sim/set_state to a clear pose starts it again."""
    sim = SimNode(namespace="/crash", parameter_overrides=MASS_PARAMS + FAT_PARAMS)
    h.executor.add_node(sim)
    try:
        states = h.collect(JointState, "/crash/joint_states")
        diags = h.collect(DiagnosticArray, "/diagnostics")

        def sim_status():
            return [d.status[0] for d in diags if d.status and d.status[0].name.startswith("upu5dof_sim")]
        assert h.spin_until(lambda: len(states) > 5, 10.0)
        assert sim.collision is None and sim.clearance_m == pytest.approx(clearance(GEOM, FAT, sim.machine.q).distance)
        n = len(sim_status())
        h.publish("/crash/sim/set_state", JointState(name=list(SETTINGS.joint_names),
                                                    position=independent_actuators(GEOM, P1[None])[0].tolist()))
        assert h.spin_until(lambda: any(s.level == ERROR and "collision" in s.message and PAIR in s.message
                                        and "interpenetrate" in s.message for s in sim_status()[n:]), 5.0)
        assert sim.machine.stopped is not None and sim.collision.pair == ("r1_cylinder", "spindle")
        at_p1 = independent_actuators(GEOM, P1[None])[0]

        def held_at_p1(window=10):                                              # still publishing: its last state
            last = np.array([s.position for s in states[-window:]])
            return len(last) == window and np.abs(last - at_p1).max() < 1e-9
        assert h.spin_until(held_at_p1, 5.0), states[-1].position
        frozen = np.array(states[-1].position)
        n = len(sim_status())
        h.publish("/crash/controller/commands", Float64MultiArray(data=frozen.tolist()))
        assert h.spin_until(lambda: any(s.level == ERROR and "stopped by a collision" in s.message
                                        for s in sim_status()[n:]), 5.0)
        assert sim.drives.direct is None
        h.publish("/crash/sim/set_state", JointState(name=list(SETTINGS.joint_names),
                                                    position=independent_actuators(GEOM, NEAR[None])[0].tolist()))
        assert h.spin_until(lambda: sim.collision is None and sim.machine.stopped is None and
                            sim.status.last_ok and sim.machine.t > 0.0, 5.0)
        t = sim.machine.t
        assert h.spin_until(lambda: sim.machine.t > t + 0.1, 5.0)            # stepping again
        assert sim.machine.stopped is None and sim.clearance_m > 0.0
    finally:
        h.executor.remove_node(sim)
        sim.destroy_node()
