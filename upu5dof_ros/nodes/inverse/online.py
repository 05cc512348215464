"""motion.online_filter: ruckig for the inverse node: streamed set-points reach the drives through Ruckig
(core.online.OnlineLimiter) on a timer at motion.rate, each command its next state towards the latest solved target
within limits.actuator_velocity, _acceleration and _jerk. When the input stops (no target within input_timeout) or
a target is refused, the drives are brought to rest within the same limits rather than held or jumped.

The filter works in actuator space; a command carries the filter's positions, rates and accelerations and the
target's efforts (the feed-forward of where the drives are going: its mass-model and load terms are computed at the
target, not at the filtered state), so its pose, J and constraint loads are the target's as well.
"""
from __future__ import annotations

from typing import Optional

from ...config import Settings
from ...core.online import OnlineLimiter
from ...core.solution import InverseSolution

#: OnlineFilter.mode values (shown on /diagnostics as online_filter).
TRACKING, BRAKING, AT_REST, IDLE = "tracking", "braking to rest", "at rest", "no target yet"


class OnlineFilter:
    """The latest target and the limiter's state; `tick(now)` gives the next command (None: nothing to send)."""

    def __init__(self, settings: Settings) -> None:
        self.limiter = OnlineLimiter.from_limits(settings.actuator_limits, 1.0 / settings.motion_rate)
        self.timeout = settings.input_timeout
        self.target: Optional[InverseSolution] = None
        self.received = -float("inf")
        self.refused = False
        self.mode = IDLE
        self.why = ""

    def configure(self, settings: Settings) -> None:
        """New limits, rate or timeout: the drives' state is kept."""
        state = self.limiter.state if self.mode != IDLE else None
        self.limiter = OnlineLimiter.from_limits(settings.actuator_limits, 1.0 / settings.motion_rate)
        if state is not None:
            self.limiter.reset(state.position, state.velocity, state.acceleration)
        self.timeout = settings.input_timeout

    def set_target(self, sol: InverseSolution, now: float) -> None:
        """A solved target (accepted): the drives head for it. The first one is where they start (at rest)."""
        if self.mode == IDLE:
            self.limiter.reset(sol.actuators)
        self.target, self.received, self.refused = sol, now, False

    def refuse(self) -> None:
        """A target was refused: brake to rest until the next accepted one."""
        self.refused = True

    def tick(self, now: float) -> Optional[InverseSolution]:
        """The command for this period: the filter's next state on the way to the target (or to rest), with the
        target's other fields; None before the first target and once at rest after the input stopped."""
        if self.target is None:
            return None
        fresh = 0.0 <= now - self.received <= self.timeout
        if fresh and not self.refused:
            state, self.mode = self.limiter.step_towards(self.target.actuators), TRACKING
        else:
            if self.mode == AT_REST:
                return None
            self.why = "a target was refused" if self.refused else "no target within input_timeout"
            state = self.limiter.step_to_rest()
            self.mode = AT_REST if state.at_target else BRAKING
        return self.target.with_actuator_motion(state.position, state.velocity, state.acceleration)

    def stop(self) -> None:
        """Forget the stream (the node's ~/reset): the drives are brought to rest from where they are."""
        self.refused = True

    def hold(self, position) -> None:
        """A stop (nodes.inverse.stop) brought the drives to rest at `position`: at rest there, nothing to send, and the
        next accepted target is followed from there."""
        self.limiter.reset(position)
        self.mode, self.why, self.refused = AT_REST, "stopped", True
