"""The closed-loop demos (upu5dof_launch --sim, --plan) put the simulated machine where their motion starts with one
sim/set_state. Regression: they sent it at their first tick, whether or not the simulator's subscription was
matched yet (a message before that is lost: the machine then started from home, a 35 mm start transient in the
launch test), and computed it only then (the first kernel call loads the compiled chain: seconds on a busy start,
while the simulated time ran on). Now it is computed at construction and sent once, when the simulator hears it."""
import numpy as np
import pytest
import rclpy
from builtin_interfaces.msg import Time
from rclpy.parameter import Parameter
from ros_harness import Harness, Sent
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from upu5dof_ros.config import load_settings
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.core.trajectories import DEMO_PATH, demo_trajectory
from upu5dof_ros.nodes.demo_node import DemoNode
from upu5dof_ros.nodes.demo_plan import PlanDemoNode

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


@pytest.mark.parametrize("kind", ["sim", "plan"])
def test_set_state_is_sent_once_when_the_simulator_listens(ros, kind):
    sim_time = Parameter("use_sim_time", value=True)
    node = DemoNode(parameter_overrides=[Parameter("closed_loop", value=True), sim_time]) if kind == "sim" \
        else PlanDemoNode(parameter_overrides=[sim_time])
    h = Harness(node)
    try:
        sent = Sent(node.set_state_pub)
        clock = h.publisher(Clock, "/clock")
        t = [1.0]

        def tick(seconds):                               # /clock advancing, as the simulator publishes it
            for _ in range(int(seconds / 0.02)):
                t[0] += 0.02
                sec, nsec = divmod(int(t[0] * 1e9), 1_000_000_000)
                clock.publish(Clock(clock=Time(sec=sec, nanosec=nsec)))
                h.spin_for(0.02)
        tick(1.0)
        assert node.get_clock().now().nanoseconds > 0    # the demo runs on /clock ...
        assert sent == []                                # ... but nobody listens to sim/set_state: nothing sent
        got = h.collect(JointState, "sim/set_state")     # the simulator's subscription appears
        for _ in range(100):
            tick(0.1)
            if got:
                break
        tick(0.5)
        assert len(sent) == 1 and len(got) == 1          # sent once, and received
        assert list(got[0].name) == list(SETTINGS.joint_names)
        np.testing.assert_allclose(got[0].position, start_of(kind), rtol=0, atol=1e-12)
    finally:
        h.close()
