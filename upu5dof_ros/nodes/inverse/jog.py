"""servo.enabled (docs/jogging.md): target/twist (taken by nodes/inverse/motion.py) or target/actuator_jog alone jogs
the platform from the latest commanded set-point, one step per period of servo.rate (nodes/inverse/servo.py: the jogger,
its command and servo/status), each step commanded as a streamed set-point."""
from __future__ import annotations

import math
import time

import numpy as np
from sensor_msgs.msg import JointState

from ..common import qos
from .servo import JogInput, JogStatus, Jogger
from .refusal import OnRefusal

TOPIC = "target/actuator_jog"


class JogControl:
    """The jogger, its latest command (`input`), servo/status (`status`) and the servo timer."""

    def __init__(self, node) -> None:
        self.node = node
        self.jogger = Jogger()
        self.input = JogInput()
        self.status = JogStatus(node.servo_status_pub)
        self.timer = None
        node.subscribe(JointState, TOPIC, node.watched(self._on_actuator_jog, OnRefusal.STOP_JOG), qos.STREAM_IN)
        self.configure(node.settings)

    def configure(self, settings) -> None:
        """Start, retime or stop the jog's timer at servo.rate."""
        node = self.node
        period_ns = int(round(1e9 / settings.servo.rate))
        if self.timer is not None and (not settings.servo.enabled or self.timer.timer_period_ns != period_ns):
            node.destroy_timer(self.timer)
            self.timer = None
        if settings.servo.enabled and self.timer is None:
            self.timer = node.create_timer(period_ns * 1e-9, lambda: node.guarded("servo", self._tick))
        if not settings.servo.enabled or self.status.state is None:
            self.status.update("stopped")

    def take_twist(self, frame_id: str, value) -> np.ndarray:
        """A target/twist under servo.enabled: the jog's command, and the base-frame twist to store."""
        node = self.node
        return self.input.take_twist(node.settings, self.jogger, frame_id, value, node.commander.last_q, node.now_s())

    def _on_actuator_jog(self, msg: JointState) -> None:
        node = self.node
        node.stop.admit(TOPIC)
        self.input.take_actuators(node.settings, msg, node.now_s())

    def _tick(self) -> None:
        t0 = time.perf_counter()
        node, settings, jogger = self.node, self.node.settings, self.jogger
        command = self.input.fresh(node.now_s(), settings.servo.timeout)
        sol = jogger.step(settings, node.commander.last_q, command, node.motion.now().wrench, node.clearance.jog)
        state = jogger.state(settings, self.input.refused is not None)
        self.status.update(state)                       # servo/status, when it changes
        if sol is None:
            return
        d = jogger.clearance
        node.commander.set_point(sol, None, None if math.isnan(d) else d)
        flags = list(command.notes) if command is not None else []      # a projected twist (WARN)
        if jogger.collision is not None:                # a step that came too close was not taken
            flags.append(f"jog held: {node.clearance.reason(jogger.collision)}")
        if flags:
            node.get_logger().warning(flags[-1], throttle_duration_sec=1.0)
        notes = (f"jog slowed by: {', '.join(jogger.limited)}",) if jogger.limited else ()
        node.status.accept(time.perf_counter() - t0, flags + list(notes) if flags else flags,
                           lambda: {**node.diagnostic_values(sol), "jog": state}, notes)

    def refused(self, reason: str) -> None:
        """A refused jog command stops the jog (nodes/inverse/servo.py), with servo.enabled."""
        if self.node.settings.servo.enabled:
            self.input.refuse(reason)

    def pause(self) -> None:
        """A stop: the servo timer is cancelled (nodes.inverse.stop)."""
        if self.timer is not None:
            self.timer.cancel()

    def resume(self) -> None:
        if self.timer is not None and self.timer.is_canceled():
            self.timer.reset()

    def reset(self) -> None:
        """~/reset: a new jogger and no command."""
        self.jogger, self.input = Jogger(), JogInput()


__all__ = ["JogControl"]
