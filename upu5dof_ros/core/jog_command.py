"""What a jog follows (docs/jogging.md): a twist in the base frame, a twist of the platform frame in its own axes,
or actuator rates, each turned into the base-frame twist V = [v of o; omega] at the jog's present pose; and the
constraint policy applied to a twist that is off the 5-DoF motion. No ROS.

- base: V as given.
- platform: the twist of the platform frame {m} (origin o) in {m}'s axes, [v_m; omega_m]: V = [R v_m; R omega_m]
  with R the present set-point's orientation (V is about o too: no lever-arm term, only the axes change), at
  every step.
- actuators: the rates w = (r1_dot, r2_dot, r3_dot, alpha_dot, lambda_dot): V = J^-1 [w; 0] (Eq. 12a), admissible
  by construction, at every step; the step's pose is then corrected so that the drives move by exactly their
  commanded rates x dt (`actuator_step`: the actuators not jogged stay where they are).

A twist (base or platform) is checked when it arrives, at the present set-point (`check_jog_twist`): within
constraint_tolerance of the 5-DoF constraint it is taken; off it, under a policy 'reject' refuses it with the
reason and 'project' takes its admissible part (omega, v_y, v_z kept, v_x recomputed: core.jacobian.project_twist)
with a note. The node's jog uses JOG_POLICY ('project', whatever constraint_policy says for targets: a joystick
cannot follow the constraint set as alpha turns it). A twist whose admissible part is (almost) nothing -- below
NOTHING_LEFT of its size: a linear.x alone, since the projection recomputes v_x -- is refused under either policy,
saying so.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np
from numpy.typing import NDArray

from .constants import POLICY_PROJECT, POLICY_REJECT
from .errors import InadmissibleMotionError, InputRejected
from .geometry import Geometry
from .jacobian import forward_velocity, project_twist
from .policy import apply_policy
from .rates import twist_from_rates
from .solve import solve_inverse

#: The policy of the node's jog on a twist off the constraint (nodes.inverse.servo.jog_twist): always project, with a
# note.
JOG_POLICY = POLICY_PROJECT
#: The kinds of jog command: a twist in the base frame or in the platform frame, or actuator rates.
JOG_KINDS = ("base", "platform", "actuators")
#: A twist whose admissible part is smaller than this share of it (|v| + e |omega|, the limits.max_speed measure)
#: is not a motion of the machine: refused as such, not jogged at (almost) zero speed.
NOTHING_LEFT = 0.01


@dataclass(frozen=True)
class JogCommand:
    """One jog command: `kind` (JOG_KINDS), `value` ((6,) twist [linear; angular] or (5,) actuator rates, SI) and
    the notes of its constraint policy (a projected twist: WARN while it is jogged)."""

    kind: str
    value: NDArray[np.float64]
    notes: Tuple[str, ...] = ()

    def twist(self, R: NDArray[np.float64], J: NDArray[np.float64]) -> NDArray[np.float64]:
        """The base-frame twist V = [v of o; omega] of this command at a pose with orientation R and Jacobian J."""
        if self.kind == "platform":
            return platform_twist_to_base(R, self.value)
        if self.kind == "actuators":
            return forward_velocity(J, self.value)
        return self.value


def actuator_step(geom: Geometry, q: NDArray[np.float64], target: NDArray[np.float64], rates: NDArray[np.float64]
                  ) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(the pose near q whose actuators are `target`, the twist J^-1 [rates; 0] there): one Newton step on (r1, r2,
    r3, alpha, lambda) of q, with d actuators / dq = J[:5] T (T: the twist of each unit pose rate). An actuator
    jog's step so moves the drives by exactly their rates x dt, at those rates (the kernel's pose update, forward
    Euler in q, lets the actuators not jogged drift by O(dt)). Two inverse solutions."""
    sol = solve_inverse(geom, q)
    T = twist_from_rates(geom, np.broadcast_to(q, (5, 5)), np.eye(5))      # row k: the twist of q_dot = e_k
    q_next = q + np.linalg.solve(sol.J[:5] @ T.T, np.asarray(target, dtype=float) - sol.actuators)
    return q_next, forward_velocity(solve_inverse(geom, q_next).J, rates)


def platform_twist_to_base(R: NDArray[np.float64], V: NDArray[np.float64]) -> NDArray[np.float64]:
    """[R v; R omega]: the twist of the platform frame given in its own axes, in the base frame's axes (both about
    o, the platform frame's origin)."""
    V = np.asarray(V, dtype=float)
    return np.concatenate([R @ V[:3], R @ V[3:]])


def twist_size(V: NDArray[np.float64], e: float) -> float:
    """|v| + e |omega| (m/s; e the platform radius): the measure limits.max_speed bounds."""
    return math.hypot(*V[:3]) + e * math.hypot(*V[3:])


def linear_x_alone(J: NDArray[np.float64], V: NDArray[np.float64], share: float) -> str:
    """The reason for a twist whose admissible part is (almost) nothing: what the machine can do instead."""
    text = (f"linear.x alone is not a motion of this machine: Xo follows from Yo and alpha (Xo = (E - Yo) tan "
            f"alpha, Eq. 4c), so the 5-DoF constraint leaves {share:.2%} of this twist")
    if abs(J[5, 5]) > 1e-9 * np.abs(J[5]).max():
        k = -J[5, 0] / J[5, 5]                   # angular.z per linear.x that keeps row 6 of J at zero
        text += (f"; an x motion of o needs angular.z = {k:.4g} rad/s per m/s of linear.x with it here "
                 f"(angular.z = {k * V[0]:.4g} rad/s for this twist)")
    return text + ", or jog the actuators (target/actuator_jog)"


def check_jog_twist(J: NDArray[np.float64], V: NDArray[np.float64], e: float, policy: str, tolerance: float,
                    what: str) -> Tuple[str, ...]:
    """The notes of a jog twist V (base frame) at a pose with Jacobian J under the constraint policy, or
    InputRejected: off the constraint by more than `tolerance` (m/s) under 'reject', or (either policy) when its
    admissible part is below NOTHING_LEFT of it. See the module docstring."""
    V = np.asarray(V, dtype=float)
    notes: list[str] = []
    residual = float(J[5] @ V)
    try:
        if not apply_policy(residual, tolerance, policy, what, "m/s", notes):
            return ()
    except InadmissibleMotionError as exc:
        reason = str(exc)
    else:
        reason = ""
    size = twist_size(V, e)
    projected = project_twist(J, V)
    share = twist_size(projected, e) / size if size > 0.0 else 1.0
    if share < NOTHING_LEFT:
        explanation = linear_x_alone(J, V, share)
        raise InputRejected(f"{reason}; {explanation}" if reason else explanation)
    if policy == POLICY_REJECT:
        raise InputRejected(reason)
    return (f"{notes[0]}: linear.x {V[0]:.4g} -> {projected[0]:.4g} m/s",)


__all__ = ["JOG_KINDS", "JOG_POLICY", "NOTHING_LEFT", "JogCommand", "actuator_step", "check_jog_twist",
           "linear_x_alone", "platform_twist_to_base", "twist_size"]
