"""How a closed-loop demo puts upu5dof_sim's machine where its motion starts (sim/set_state), and knows that it is
there: the state is sent once the simulator's subscription is matched, and again every RESEND_S of simulated time
until the simulator's joint_states show the start positions. A sample published before the subscriber has matched
this publisher is lost (discovery completes on each side on its own), so "the subscription is matched" alone is not
proof: in CI the machine once started from home (a 35-50 mm start transient)."""
from __future__ import annotations

from typing import Optional

from sensor_msgs.msg import JointState

from ..common import qos

#: Simulated seconds between two sim/set_state sends while the simulator's joint_states do not show the start.
RESEND_S = 0.5
#: The start is confirmed when every actuator of a joint_states message is within this of it (m, rad): the start
#: state's rates move it ~1e-3 in the 20 ms after set_state; home is ~1e-2 from the demos' starts.
CONFIRM_TOLERANCE = 2e-3


class SimStart:
    """sim/set_state with confirmation, for a node on simulated time (`poll` from its timer, `observe` from its
    joint_states callback)."""

    def __init__(self, node, state: JointState) -> None:
        self.node, self.state = node, state
        self.publisher = node.create_publisher(JointState, "sim/set_state", qos.OUT)
        self.target = dict(zip(state.name, state.position))
        self.sent_at: Optional[float] = None
        self.sends = 0
        self.confirmed = False

    def restart(self, state: JointState) -> None:
        """Put the machine at another state (sent at the next poll, confirmed as the first)."""
        self.state, self.target = state, dict(zip(state.name, state.position))
        self.sent_at, self.confirmed = None, False

    def poll(self, now: float) -> bool:
        """True once the simulator is at the start; until then sends (or re-sends) sim/set_state when due and heard."""
        if self.confirmed:
            return True
        if self.publisher.get_subscription_count() == 0:
            return False
        if self.sent_at is None or now - self.sent_at >= RESEND_S:
            if self.sent_at is not None:
                self.node.get_logger().warn(f"sim/set_state not applied after {RESEND_S:g} s (simulated): sent again")
            self.publisher.publish(self.state)
            self.sent_at, self.sends = now, self.sends + 1
        return False

    def observe(self, msg: JointState) -> None:
        """A joint_states message of the simulator: the start is confirmed when it shows every start position."""
        if self.confirmed or self.sent_at is None:
            return
        got = dict(zip(msg.name, msg.position))
        # (a NaN compares false: never confirms)
        self.confirmed = all(k in got and abs(got[k] - v) <= CONFIRM_TOLERANCE for k, v in self.target.items())
