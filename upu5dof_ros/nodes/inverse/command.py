"""The one "command this solution" tail of the inverse node, shared by every input:

- `set_point(sol, ...)`: a streamed set-point (target/pose, a one-point target/trajectory, a jog step): through the
  online filter when motion.online_filter is ruckig (its timer commands), else at once on the streamed outputs;
- `plan(command, controller, end_q)`: a plan's serialised outputs (a multi-point target/trajectory, target/path,
  target/tool_path) on the plans' own publishers;
- the online filter's timer, which sends the filter's next state on the streamed outputs.

Disabled (~/enable false) is handled here and only here: nothing is published and nothing becomes the latest
commanded set-point (`last_q`); the inputs are still checked and counted, and /diagnostics says disabled.
"""
from __future__ import annotations

import math
from typing import Optional, Tuple

import numpy as np
from builtin_interfaces.msg import Time
from numpy.typing import NDArray
from std_msgs.msg import Float64

from ...config import Settings
from ...core.solution import InverseSolution
from ..common import outputs
from ..common.cdr import JointTrajectoryWriter
from .online import OnlineFilter


def beyond_drives(settings: Settings, sol: InverseSolution) -> list[str]:
    """The flags of a streamed set-point that asks more than limits.actuator_velocity, _acceleration or _effort: it
    is still answered (the user learns that the drives cannot follow)."""
    return settings.actuator_limits.exceeded(settings.joint_names, sol.velocity, sol.acceleration, sol.efforts)


class Commander:
    """Where solved set-points and plans go; `last_q` is the q of the latest commanded one (a path's start)."""

    def __init__(self, node) -> None:
        self.node = node
        self.last_q: Optional[NDArray[np.float64]] = None
        self.online: Optional[OnlineFilter] = None          # motion.online_filter: ruckig
        self.online_timer = None
        self._clearance_msg = Float64()
        self.configure(node.settings)

    # -- the tail -----------------------------------------------------------------------------------------
    def set_point(self, sol: InverseSolution, stamp: Optional[Tuple[int, int]] = None,
                  clearance: Optional[float] = None, written: Optional[JointTrajectoryWriter] = None) -> None:
        """Command a streamed set-point: `stamp` (sec, nanosec; None: now), `clearance` its measured clearance
        (None: measured here when wanted), `written` its actuator/command already serialised (a one-point plan)."""
        node = self.node
        if not node.enabled:
            return
        self.last_q = sol.q
        if self.online is not None:                       # commanded by the online filter's timer
            self.online.set_target(sol, node.now_s())
        else:
            self.send(sol, stamp, clearance, written)

    def plan(self, command: bytes, controller: Optional[bytes], end_q: NDArray[np.float64]) -> None:
        """Command a plan: its actuator/command and controller/joint_trajectory (None: not wanted) bytes."""
        node = self.node
        if not node.enabled:
            return
        node.plan_command_pub.publish(command)
        if controller is not None and node.wanted(node.plan_controller_pub):
            node.plan_controller_pub.publish(controller)
        self.last_q = end_q

    def send(self, sol: InverseSolution, stamp: Optional[Tuple[int, int]] = None,
             clearance: Optional[float] = None, written: Optional[JointTrajectoryWriter] = None) -> None:
        """actuator/command and the streamed outputs beside it, now."""
        node = self.node
        if stamp is None:
            stamp = divmod(node.get_clock().now().nanoseconds, 1_000_000_000)
        if written is None:
            node.command_pub.publish(node.stream.command_bytes(stamp, sol))
        else:
            node.plan_command_pub.publish(written.bytes())
        self._outputs(Time(sec=stamp[0], nanosec=stamp[1]), sol, clearance)

    def _outputs(self, stamp: Time, sol: InverseSolution, clearance: Optional[float]) -> None:
        """The streamed outputs beside actuator/command: actuator/setpoint, constraint/wrench, the controller
        outputs, platform/clearance (`clearance` when the caller measured it), tool/deflection and (throttled)
        markers of one solved target."""
        node, stream = self.node, self.node.stream
        if node.wanted(node.setpoint_pub):
            node.setpoint_pub.publish(stream.fill_setpoint(stamp, sol))
        if node.wanted(node.constraint_pub):
            node.constraint_pub.publish(stream.fill_constraint(stamp, sol))
        if node.wanted(node.controller_pub):
            node.controller_pub.publish(stream.fill_controller(sol))
        if node.wanted(node.commands_pub):
            node.commands_pub.publish(stream.fill_commands(sol))
        if node.wanted(node.clearance_pub):
            d = node.clearance.distance(sol.q) if clearance is None else clearance
            if math.isfinite(d):
                self._clearance_msg.data = d
                node.clearance_pub.publish(self._clearance_msg)
        node.deflection.send(stamp, sol)
        if node.markers_due():
            guard = node.clearance
            c = guard.clearance(sol.q)
            mark = outputs.clearance_marker(node.header(stamp), c, guard.min_clearance,
                                            guard.slowdown) if math.isfinite(c.distance) else None
            node.marker_pub.publish(outputs.machine_markers(node.header(stamp), node.settings.geometry.base_joints,
                                                            sol.ik, (sol.line.Q, sol.constraint_wrench[0]),
                                                            clearance=mark))

    # -- the online filter --------------------------------------------------------------------------------
    def configure(self, settings: Settings) -> None:
        """Start, retune or stop the online filter and its timer at motion.rate (the drives' state is kept)."""
        node = self.node
        if settings.motion_online_filter != "ruckig":
            self.online = None
        elif self.online is None:
            self.online = OnlineFilter(settings)
        else:
            self.online.configure(settings)
        period = 1.0 / settings.motion_rate
        if self.online_timer is not None and (self.online is None or self.online_timer.timer_period_ns !=
                                              int(round(period * 1e9))):
            node.destroy_timer(self.online_timer)
            self.online_timer = None
        if self.online is not None and self.online_timer is None:
            self.online_timer = node.create_timer(period, lambda: node.guarded("online filter", self._tick))

    def _tick(self) -> None:
        node = self.node
        cmd = self.online.tick(node.now_s())
        if cmd is not None and node.enabled:
            self.send(cmd)

    def refused(self) -> None:
        """A streamed target was refused: with the online filter the drives brake to rest."""
        if self.online is not None:
            self.online.refuse()

    def pause(self) -> None:
        """A stop: the online filter's timer is cancelled (nodes.inverse.stop)."""
        if self.online_timer is not None:
            self.online_timer.cancel()

    def resume(self) -> None:
        if self.online_timer is not None and self.online_timer.is_canceled():
            self.online_timer.reset()

    def reset(self) -> None:
        """~/reset: no latest set-point; the online filter brings the drives to rest from where they are."""
        self.last_q = None
        if self.online is not None:
            self.online.stop()


__all__ = ["Commander", "beyond_drives"]
