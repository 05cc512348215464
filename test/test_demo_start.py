"""The closed-loop demos (upu5dof_launch --sim, --plan) put the simulated machine where their motion starts with one
sim/set_state. Regressions: they sent it at their first tick, whether or not the simulator's subscription was
matched yet (a message before that is lost: the machine then started from home, a 35 mm start transient in the
launch test), and computed it only then (the first kernel call loads the compiled chain: seconds on a busy start,
while the simulated time ran on). Then it was computed at construction and sent once, when the simulator's
subscription was matched: still lost once in CI. Now (nodes.demo.sim_start) it is sent until the simulator's
joint_states show the start, and the motion waits for that."""
import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from rclpy.parameter import Parameter
from ros_harness import Harness, Sent
from rosgraph_msgs.msg import Clock
from nav_msgs.msg import Path
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import MultiDOFJointTrajectory

from upu5dof_ros.config import load_settings
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.core.trajectories import DEMO_PATH, demo_trajectory
from upu5dof_ros.nodes.demo.targets import DemoNode
from upu5dof_ros.nodes.demo.plan import PlanDemoNode
from upu5dof_ros.nodes.demo.sim_start import RESEND_S

SETTINGS = load_settings(None)


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.shutdown()


def start_of(kind):
    """The actuators where each demo's motion starts, from the core (the trajectory's look-ahead point, the path's
    first waypoint)."""
    if kind == "sim":
        return solve_inverse(SETTINGS.geometry, demo_trajectory(SETTINGS.controller_time_from_start)[0]).actuators
    return solve_inverse(SETTINGS.geometry, DEMO_PATH[0]).actuators


def demo_of(kind):
    sim_time = Parameter("use_sim_time", value=True)
    return DemoNode(parameter_overrides=[Parameter("closed_loop", value=True), sim_time]) if kind == "sim" \
        else PlanDemoNode(parameter_overrides=[sim_time])


class FakeSimulator:
    """/clock in 20 ms steps as upu5dof_sim publishes it, and (when `echo`) joint_states showing the last
    sim/set_state it received (what the simulator does once set_state is applied)."""

    def __init__(self, h: Harness, echo: bool) -> None:
        self.h, self.echo, self.t = h, echo, 1.0
        self.clock = h.publisher(Clock, "/clock")
        self.states = h.publisher(JointState, "joint_states")
        self.got = None

    def listen(self):
        self.got = self.h.collect(JointState, "sim/set_state")   # the simulator's subscription appears
        return self.got

    def tick(self, seconds: float) -> None:
        for _ in range(int(round(seconds / 0.02))):
            self.t += 0.02
            sec, nsec = divmod(int(self.t * 1e9), 1_000_000_000)
            self.clock.publish(Clock(clock=Time(sec=sec, nanosec=nsec)))
            if self.echo and self.got:
                self.states.publish(JointState(name=list(self.got[-1].name), position=list(self.got[-1].position)))
            self.h.spin_for(0.02)

    def tick_until(self, cond, seconds: float = 10.0) -> bool:
        for _ in range(int(seconds / 0.1)):
            if cond():
                return True
            self.tick(0.1)
        return cond()


@pytest.mark.parametrize("kind", ["sim", "plan"])
def test_set_state_is_sent_when_the_simulator_listens_and_once_it_shows_the_start(ros, kind):
    node = demo_of(kind)
    h = Harness(node)
    try:
        sent = Sent(node.start.publisher)
        sim = FakeSimulator(h, echo=True)
        sim.tick(1.0)
        assert node.get_clock().now().nanoseconds > 0    # the demo runs on /clock ...
        assert sent == []                                # ... but nobody listens to sim/set_state: nothing sent
        got = sim.listen()
        assert sim.tick_until(lambda: got)
        sim.tick(3 * RESEND_S)                           # the simulator shows the start: not sent again
        assert len(sent) == 1 and len(got) == 1 and node.start.confirmed
        assert list(got[0].name) == list(SETTINGS.joint_names)
        np.testing.assert_allclose(got[0].position, start_of(kind), rtol=0, atol=1e-12)
    finally:
        h.close()


@pytest.mark.parametrize("kind", ["sim", "plan"])
def test_set_state_is_sent_again_until_the_simulator_shows_the_start(ros, kind):
    """Regression (CI, 2026-12-23): one sim/set_state, sent when the simulator's subscription was matched, was
    still lost once (the machine started from home: 34-51 mm tracking error at t = 1-2 s). Now it is sent again
    every RESEND_S of simulated time until the simulator's joint_states show the start, and the closed-loop demo's
    motion (its targets) waits for that."""
    node = demo_of(kind)
    h = Harness(node)
    try:
        targets = h.collect(MultiDOFJointTrajectory, "target/trajectory") if kind == "sim" else None
        paths = h.collect(Path, "target/path")
        sim = FakeSimulator(h, echo=False)
        got = sim.listen()
        assert sim.tick_until(lambda: got)
        sim.tick(2.2 * RESEND_S)
        assert len(got) >= 2 and not node.start.confirmed            # not shown: sent again
        for msg in got:
            np.testing.assert_allclose(msg.position, start_of(kind), rtol=0, atol=1e-12)
        assert (targets == [] if kind == "sim" else True) and paths == []   # no motion before the start
        sim.echo = True
        assert sim.tick_until(lambda: node.start.confirmed)
        count = len(got)
        if kind == "sim":
            assert sim.tick_until(lambda: len(targets) > 0)              # the motion starts ...
        sim.tick(2 * RESEND_S)
        assert len(got) == count                                      # ... and set_state is not sent again
    finally:
        h.close()
