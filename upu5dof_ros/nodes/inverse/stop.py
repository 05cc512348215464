"""The inverse node's stop (docs/nodes.md "Stop and following error"): `emergency_stop` (std_msgs/Bool, true stops),
`~/stop` (std_srvs/Trigger) and, with motion.input_timeout > 0, a stream of targets that stops arriving. A stop
cancels the plan being solved and the path being planned, brings the drives to rest from the state last commanded
on actuator/command (nodes.inverse.commanded) along core.stop's time-optimal braking within limits.actuator_acceleration
and _jerk, one set-point per period of motion.rate on the streamed outputs (actuator/command, actuator/setpoint,
controller/joint_trajectory, controller/commands), then holds: nothing more is sent. It latches: every target/*
input is refused with "stopped (cause): call ~/reset" until ~/reset (refused while still braking), and /diagnostics
says ERROR with the stop's state and cause.
"""
from __future__ import annotations

import math
from typing import Optional

import numpy as np
from std_msgs.msg import Bool
from std_srvs.srv import Trigger

from ...config import Settings
from ...core.errors import InputRejected
from ...core.stop import StopSamples, stop_profile
from ..common import qos
from ..common.cdr import MultiDofPlanReader
from .commanded import CommandedState
from ..common.messages import floats

RUNNING, BRAKING, HOLDING = "running", "braking", "holding"
#: The stop's causes (the text in its refusals and on /diagnostics).
SERVICE, TOPIC = "~/stop", "emergency_stop"
#: The watchdog's period: a fifth of motion.input_timeout, within these bounds (s).
WATCHDOG_PERIOD = (0.001, 0.05)


def timeout_cause(timeout: float) -> str:
    return f"no target within motion.input_timeout = {timeout:g} s"


class StopSupervisor:
    """The stop of an InverseNode: its inputs (topic, service, watchdog), its state and its braking set-points."""

    def __init__(self, node) -> None:
        self.node = node
        self.state, self.cause, self.where, self.note = RUNNING, "", "", ""
        self.samples: Optional[StopSamples] = None
        self.sent = 0
        self.commanded = CommandedState()                 # what actuator/command last said (both its publishers)
        for publisher in (node.command_pub, node.plan_command_pub):
            self._record(publisher)
        node.create_subscription(Bool, "emergency_stop", self._on_topic, qos.PLAN_IN)
        node.create_service(Trigger, "~/stop", self._on_service)
        node.status.supervision = self.diagnostics
        self.brake_timer = None
        self.watchdog_timer = None
        self.armed, self.arrived = False, -math.inf
        self.configure(node.settings)

    # -- configuration ------------------------------------------------------------------------------------
    def configure(self, settings: Settings) -> None:
        """motion.input_timeout: the watchdog's timer (started, retimed or stopped). While stopped, the node's
        online-filter and jog timers stay cancelled (a parameter change may have made new ones)."""
        self.timeout = settings.stop.input_timeout
        period = min(max(self.timeout / 5.0, WATCHDOG_PERIOD[0]), WATCHDOG_PERIOD[1])
        if self.watchdog_timer is not None and (not self.timeout or
                                                self.watchdog_timer.timer_period_ns != int(round(period * 1e9))):
            self.node.destroy_timer(self.watchdog_timer)
            self.watchdog_timer = None
        if self.timeout and self.watchdog_timer is None:
            self.watchdog_timer = self.node.create_timer(period, lambda: self.node.guarded("stop", self._watch))
        if self.active:
            self.node.pause_streams()

    def _record(self, publisher) -> None:
        publish, record, now = publisher.publish, self.commanded.record, self.node.now_s

        def recorded(msg) -> None:
            record(msg, now())
            publish(msg)
        publisher.publish = recorded

    # -- the latch ----------------------------------------------------------------------------------------
    @property
    def active(self) -> bool:
        return self.state != RUNNING

    @property
    def reason(self) -> str:
        return f"stopped ({self.cause}): call ~/reset"

    def admit(self, what: str, stream=None) -> None:
        """Refuse a target/* input while stopped (InputRejected "stopped (cause): call ~/reset"); otherwise feed the
        watchdog: stream True for a streamed target, False for a plan (it disarms), or a target/trajectory's bytes
        (one point: streamed; more: a plan); None leaves it alone."""
        if self.state != RUNNING:
            raise InputRejected(self.reason)
        if not self.timeout or stream is None:
            return
        if not isinstance(stream, bool):
            try:
                stream = MultiDofPlanReader(stream).count == 1
            except ValueError:                             # unreadable: PlanJob refuses it
                return
        if not stream:
            self.armed = False
            return
        now = self.node.now_s()
        if 0.0 <= now - self.arrived <= self.timeout:      # two within the timeout: a stream
            self.armed = True
        self.arrived = now

    def _watch(self) -> None:
        if self.armed and self.state == RUNNING and self.node.now_s() - self.arrived > self.timeout:
            self.stop(timeout_cause(self.timeout))

    def reset(self) -> str:
        """~/reset: the latch released (InputRejected while still braking); what was reset, for its answer."""
        if self.state == BRAKING:
            left = (len(self.samples) - self.sent) / self.node.settings.motion_rate
            raise InputRejected(f"still braking to rest ({self.cause}; about {left:.3f} s left): call ~/reset once "
                                "at rest")
        self.armed, self.arrived = False, -math.inf
        if self.state == RUNNING:
            return ""
        was, self.state, self.cause, self.where, self.note = self.cause, RUNNING, "", "", ""
        self.node.resume_streams()
        return f"the stop ({was})"

    # -- the stop -----------------------------------------------------------------------------------------
    def _on_topic(self, msg: Bool) -> None:
        if msg.data:                                      # false does nothing: only ~/reset ends a stop
            self.node.guarded(TOPIC, lambda: self.stop(TOPIC))

    def _on_service(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        was = self.active
        self.node.guarded("~/stop", lambda: self.stop(SERVICE))
        response.success = self.active
        response.message = (f"already stopped ({self.cause}): call ~/reset" if was else
                            f"stopping: {self.state} ({self.where}{'; ' + self.note if self.note else ''})")
        return response

    def stop(self, cause: str) -> None:
        """Latch, cancel what is in progress, and brake from the commanded state (nothing when nothing was)."""
        if self.active:
            return
        node = self.node
        self.state, self.cause, self.note = BRAKING, cause, ""
        node.cancel_plans()                               # the trajectory being solved, the path being planned
        node.pause_streams()                              # the online filter's and the jog's timers
        now, self.samples, self.where = node.now_s(), None, "nothing commanded yet"
        try:
            found = self.commanded.state(now, node.settings.controller_time_from_start,
                                         node.get_clock().now().nanoseconds * 1e-9 - now, node.online is None)
            if found is not None:
                (p, v, a, self.effort), self.where = found
                lim = node.settings.actuator_limits
                self.samples = stop_profile(p, v, a, lim.array("acceleration"), lim.array("jerk")).sample(
                    1.0 / node.settings.motion_rate)
                self.sent, self.note = 0, self._beyond(self.samples)
        except Exception as exc:  # noqa: BLE001 - the stop latches whatever happens; it then only holds
            self.samples, self.note = None, f"no braking: {type(exc).__name__}: {exc}"
        if self.samples is None:
            self._hold()
        else:
            self.brake_timer = node.create_timer(1.0 / node.settings.motion_rate,
                                                 lambda: node.guarded("stop", self._brake))
        node.get_logger().error(f"{self.reason}: {self.state} from {self.where}"
                                f"{f', {self.duration:.3f} s' if self.samples is not None else ''}"
                                f"{'; ' + self.note if self.note else ''}")
        node.publish_diagnostics()

    @property
    def duration(self) -> float:
        return float(self.samples.times[-1]) if self.samples is not None else 0.0

    def _beyond(self, samples: StopSamples) -> str:
        """The note of a braking that passes the stroke or angle limits (the drives cannot stop sooner)."""
        lim = self.node.settings.limits
        low = np.array([lim.leg_min] * 3 + [lim.alpha[0], lim.lambda_[0]])
        high = np.array([lim.leg_max] * 3 + [lim.alpha[1], lim.lambda_[1]])
        over = np.maximum(samples.position.max(axis=0) - high, low - samples.position.min(axis=0))
        names = self.node.settings.joint_names
        return "; ".join(f"braking passes {names[i]}'s limit by {over[i]:.4g} {'m' if i < 3 else 'rad'}"
                         for i in np.flatnonzero(over > 0.0))

    def _brake(self) -> None:
        """One braking set-point per period; at the last one (at rest) the stop holds."""
        k = self.sent
        self.sent = k + 1
        if k < len(self.samples) and self.node.enabled:
            s = self.samples
            self._publish(s.position[k], s.velocity[k], s.acceleration[k], self.effort)
        if self.sent >= len(self.samples):
            self._hold()
            self.node.publish_diagnostics()

    def _hold(self) -> None:
        self.state = HOLDING
        if self.brake_timer is not None:
            self.node.destroy_timer(self.brake_timer)
            self.brake_timer = None
        if self.samples is not None and self.node.online is not None:
            self.node.online.hold(self.samples.position[-1])    # the filter goes on from where the drives rest

    def _publish(self, p, v, a, effort) -> None:
        """One braking set-point on the streamed outputs (the efforts: the commanded state's, held)."""
        node, out = self.node, self.node.stream
        sec, nanosec = divmod(node.get_clock().now().nanoseconds, 1_000_000_000)
        values = {"positions": floats(p), "velocities": floats(v), "accelerations": floats(a),
                  "effort": floats(effort)}
        node.command_pub.publish(out.command_writer.write((sec, nanosec), [*p, *v, *a, *effort]))
        if node.wanted(node.setpoint_pub):
            msg = out.setpoint
            msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
            msg.position, msg.velocity, msg.effort = values["positions"], values["velocities"], values["effort"]
            node.setpoint_pub.publish(msg)
        if node.wanted(node.controller_pub):
            point = out.controller.points[0]
            for name in out.fields:
                setattr(point, name, values[name])
            node.controller_pub.publish(out.controller)
        if node.wanted(node.commands_pub):
            out.commands.data = values[out.commands_field]
            node.commands_pub.publish(out.commands)

    # -- diagnostics --------------------------------------------------------------------------------------
    def diagnostics(self):
        """(alarm or None, values) for NodeStatus.supervision."""
        if self.state == RUNNING:
            return None, {"stop": RUNNING}
        values = {"stop": self.state, "stop_cause": self.cause, "stop_from": self.where,
                  "stop_duration_s": self.duration}
        if self.note:
            values["stop_note"] = self.note
        return self.reason, values
