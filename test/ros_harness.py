"""Headless node-test harness in the style of tf2_ros_py's tests: real rclpy and DDS (isolated by conftest),
one executor, and every wait bounded by a deadline."""
from __future__ import annotations

import time
from typing import Any, Callable, List

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy

RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)


class Harness:
    def __init__(self, *nodes) -> None:
        self.nodes = list(nodes)
        self.client = rclpy.create_node("upu5dof_test_client")
        self.executor = SingleThreadedExecutor()
        for n in [*self.nodes, self.client]:
            self.executor.add_node(n)
        self._pubs: dict = {}
        self._subs: dict = {}

    def close(self) -> None:
        self.executor.shutdown()
        for n in [*self.nodes, self.client]:
            n.destroy_node()

    def spin_until(self, cond: Callable[[], bool], timeout: float = 5.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if cond():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return cond()

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.01)

    def collect(self, msg_type, topic: str) -> List[Any]:
        """A list that fills with every message received on topic (reliable subscription)."""
        if topic not in self._subs:
            box: List[Any] = []
            sub = self.client.create_subscription(msg_type, topic, box.append, RELIABLE)
            self._subs[topic] = (box, sub)
        return self._subs[topic][0]

    def publisher(self, msg_type, topic: str):
        if topic not in self._pubs:
            pub = self.client.create_publisher(msg_type, topic, RELIABLE)
            assert self.spin_until(lambda: pub.get_subscription_count() > 0, 5.0), f"nobody subscribes {topic}"
            self._pubs[topic] = pub
        return self._pubs[topic]

    def publish(self, topic: str, msg) -> None:
        self.publisher(type(msg), topic).publish(msg)

    def wait_for_subscribers(self, topic: str, msg_type, count: int = 1) -> None:
        assert self.spin_until(lambda: self.client.count_subscribers(topic) >= count, 5.0)

    def call(self, srv_type, name: str, request, timeout: float = 10.0):
        cli = self.client.create_client(srv_type, name)
        try:
            assert self.spin_until(lambda: cli.service_is_ready(), 5.0), f"service {name} not available"
            future = cli.call_async(request)
            assert self.spin_until(future.done, timeout), f"service {name} did not answer"
            return future.result()
        finally:
            self.client.destroy_client(cli)

    def wait_new(self, box: List[Any], before: int, timeout: float = 5.0, count: int = 1) -> List[Any]:
        assert self.spin_until(lambda: len(box) >= before + count, timeout), "no message arrived in time"
        return box[before:]


class Sent(list):
    """Everything a publisher publishes, as published (for actuator/command: CDR bytes), in order: read in-process,
    so that a busy harness (whose executor also runs the nodes' timers) cannot lose one; subscribers still get
    every message through DDS."""

    def __init__(self, publisher):
        super().__init__()
        self._publish = publisher.publish
        publisher.publish = self._record

    def _record(self, msg):
        self.append(msg)
        self._publish(msg)


def inverse_with_simulator(inverse_parameters, sim_parameters):
    """A module fixture's body: rclpy, an InverseNode and a SimNode in one Harness, the inverse node's
    actuator/command recorded in-process as `harness.sent`; ended (and rclpy shut down) after the module."""
    from upu5dof_ros.nodes.inverse.node import InverseNode
    from upu5dof_ros.nodes.sim.node import SimNode
    rclpy.init()
    inverse = InverseNode(parameter_overrides=inverse_parameters)
    harness = Harness(inverse, SimNode(parameter_overrides=sim_parameters))
    harness.sent = Sent(inverse.command_pub)
    try:
        yield harness
    finally:
        harness.close()
        rclpy.shutdown()
