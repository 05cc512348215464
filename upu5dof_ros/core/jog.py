"""Jogging (the MoveIt Servo way): one servo period of motion of the platform along a commanded twist, from the
current set-point, within the drives' limits. No ROS.

Each step, at the current pose q (its inverse solution `sol` gives J and the condition number):
1. the twist is made admissible as the 'project' policy does (core.jacobian.project_twist: omega, v_y, v_z kept);
2. the actuator rates it asks, w = J V (Eq. 12a), are scaled uniformly (the direction kept) by the smallest of:
   - the velocity limits: limits.actuator_velocity / |w_j|;
   - the conditioning: 1 below `slowdown_condition`, falling linearly to 0 at limits.max_condition;
   - the braking distance to every stroke and angle limit moved towards: |rate| <= braking_speed(d), the discrete
     sqrt(2 a d) (d: distance to the limit, a: the axis' acceleration limit; beta, which no drive sets, with the
     smaller angle acceleration), so the motion can always stop at the limit within the acceleration limits;
3. the commanded rates move from the previous ones towards those by at most limits.actuator_acceleration x dt per
   axis (one factor for all: a stop, w = 0, is a ramp down);
4. the pose moves by the twist of those rates, J^-1 [w; 0], over dt.
A step that would still leave a limit (a safety net for the discrete braking) holds the pose, at rest.

With a JogClearance (limits.check_clearance on), around the kernel (MoveIt Servo's collision check, here in closed
form): a step that brings the bodies closer (its pose's clearance below the present one, d) is taken with the twist
scaled by clearance_scale(d) = (d - d_min) / (d_slow - d_min) clamped to [0, 1] (d_slow = servo.clearance_slowdown,
d_min = limits.min_clearance), so the jog slows down through that band to a stop before d_min; a step that moves
away is not slowed. A step whose pose would still be below d_min, and not farther from the collision than the
present one, is not taken: the pose is held, at rest (`limited` ("hold", "clearance"), `collision` the refused
pose's Clearance, naming the pair).

What the jog follows (a twist in the base or the platform frame, actuator rates) is turned into the base-frame twist
by core.jog_command. `jog_state` names the jogger's state after a step (JOG_STATES, published on servo/status).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from typing import Callable, Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from .actuator_limits import ActuatorLimits
from .clearance import Clearance, ClearanceModel
from .geometry import Limits
from .constants import JOG_BRAKING_SLACK as BRAKING_SLACK
from .constants import JOG_LIMIT_MARGIN as LIMIT_MARGIN
from .kernels import jog as kj
from .kernels import layout

#: What bound a step, by the kernel's bits.
LIMITED_BY = ((layout.JOG_VELOCITY, "velocity"), (layout.JOG_CONDITION, "condition"),
              (layout.JOG_LIMIT, "stroke/angle limit"), (layout.JOG_ACCELERATION, "acceleration"))

#: The jogger's states (servo/status; docs/jogging.md says what each means): the one vocabulary (`jog_state`).
JOG_STATES = ("stopped", "moving", "slowing_velocity", "slowing_condition", "slowing_limit", "slowing_clearance",
              "halted_singularity", "halted_limit", "halted_clearance", "hold", "timeout", "refused")
#: A jog asked to move, slowed by a limit, whose rates are all below this share of their velocity limits is halted.
HALTED_SHARE = 1e-3
#: What slows a step (its `limited` name), most binding first, with the state while slowing and when halted.
_SLOWED = (("clearance", "slowing_clearance", "halted_clearance"), ("stroke/angle limit", "slowing_limit",
                                                                     "halted_limit"),
           ("condition", "slowing_condition", "halted_singularity"), ("velocity", "slowing_velocity", None))


@dataclass(frozen=True)
class JogStep:
    """One servo period: the next pose q (5,), its twist V (6,) and actuator rates w (5,), and what bound it
    (`limited`: velocity, condition, stroke/angle limit, acceleration, clearance; hold for the safety net), and with a
    JogClearance the clearance (m) of the pose q and, for a step held by it, the Clearance of the refused pose."""

    q: NDArray[np.float64]
    twist: NDArray[np.float64]
    rates: NDArray[np.float64]
    limited: Tuple[str, ...]
    clearance: float = math.nan
    collision: Optional[Clearance] = None


@dataclass(frozen=True)
class JogClearance:
    """The jog's clearance rule: the node's ClearanceModel (its buffers), limits.min_clearance and
    servo.clearance_slowdown (m)."""

    model: ClearanceModel
    min_clearance: float
    slowdown: float


def clearance_scale(d: float, d_min: float, d_slow: float) -> float:
    """The twist's factor at clearance d: (d - d_min) / (d_slow - d_min) clamped to [0, 1]; without a band
    (d_slow <= d_min) 1 above d_min, else 0."""
    if not d > d_min:
        return 0.0
    if d_slow <= d_min:
        return 1.0
    return min(1.0, (d - d_min) / (d_slow - d_min))


def braking_speed(d: float, a: float, dt: float) -> float:
    """The largest speed from which steps of dt, each slower by BRAKING_SLACK a dt, stop within distance d (the
    discrete form of sqrt(2 a d))."""
    return float(kj.braking_speed(float(d), float(a), float(dt), BRAKING_SLACK))


_NO_TWIST = np.zeros(6)


@functools.lru_cache(maxsize=16)
def jog_parameters(limits: Limits, drives: ActuatorLimits, dt: float, slowdown_condition: float
                   ) -> NDArray[np.float64]:
    """The kernel's parameters (layout.JP_*) for these (frozen, hashable) limits, period and slowdown: built once,
    not every servo period."""
    P = np.empty(layout.JP_SIZE)
    P[layout.JP_LOWER:layout.JP_LOWER + 5] = [limits.leg_min] * 3 + [limits.alpha[0], limits.lambda_[0]]
    P[layout.JP_UPPER:layout.JP_UPPER + 5] = [limits.leg_max] * 3 + [limits.alpha[1], limits.lambda_[1]]
    P[layout.JP_BETA], P[layout.JP_BETA + 1] = limits.beta
    P[layout.JP_V_LIM:layout.JP_V_LIM + 5] = drives.array("velocity")
    P[layout.JP_A_LIM:layout.JP_A_LIM + 5] = drives.array("acceleration")
    P[layout.JP_DT], P[layout.JP_SLOWDOWN], P[layout.JP_C_MAX] = dt, slowdown_condition, limits.max_condition
    P[layout.JP_MARGIN], P[layout.JP_SLACK] = LIMIT_MARGIN, BRAKING_SLACK
    return P


def jog_step(limits: Limits, drives: ActuatorLimits, q: NDArray[np.float64], J: NDArray[np.float64],
             actuators: NDArray[np.float64], condition: float, previous_rates: NDArray[np.float64],
             twist: Optional[NDArray[np.float64]], dt: float, slowdown_condition: float,
             clearance: Optional[JogClearance] = None,
             exact: Optional[Callable[[NDArray[np.float64], NDArray[np.float64]],
                                      Tuple[NDArray[np.float64], NDArray[np.float64]]]] = None) -> JogStep:
    """The next servo period from pose q (with J, actuator positions and condition number at q) towards `twist`
    (None: stop), the previous commanded actuator rates given (one kernel call, core.kernels.jog; with `clearance`
    at most two, and two or three clearance calls). `exact(q_next, rates)` -> (q, twist): the kernel's next pose
    and twist corrected (an actuator jog: core.jog_command.actuator_step), before the clearance is measured. See
    the module docstring."""
    args = (limits, drives, q, J, actuators, condition, previous_rates)

    def _kernel(V: Optional[NDArray[np.float64]]) -> JogStep:
        s = _kernel_step(*args, V, dt, slowdown_condition)
        if exact is None:
            return s
        q_next, V = exact(s.q, s.rates)
        return replace(s, q=q_next, twist=V)

    step = _kernel(twist)
    if clearance is None:
        return step
    distance = clearance.model.distance
    d_now, d_next = distance(q), distance(step.q)
    limited = step.limited
    if twist is not None and d_next < d_now:               # closing in: slowed down through the band
        scale = clearance_scale(d_now, clearance.min_clearance, clearance.slowdown)
        if scale < 1.0:
            step = _kernel(np.asarray(twist, dtype=float) * scale)
            d_next, limited = distance(step.q), step.limited + ("clearance",)
    if not d_next >= clearance.min_clearance and not d_next > d_now:
        return JogStep(np.array(q, dtype=float), np.zeros(6), np.zeros(5), ("hold", "clearance"), d_now,
                       clearance.model.clearance(step.q))
    return replace(step, limited=limited, clearance=d_next)


def _kernel_step(limits: Limits, drives: ActuatorLimits, q: NDArray[np.float64], J: NDArray[np.float64],
                 actuators: NDArray[np.float64], condition: float, previous_rates: NDArray[np.float64],
                 twist: Optional[NDArray[np.float64]], dt: float, slowdown_condition: float) -> JogStep:
    P = jog_parameters(limits, drives, float(dt), float(slowdown_condition))
    q_out, V_out, rates = np.empty(5), np.empty(6), np.empty(5)
    flags = kj.jog_kernel(P, np.asarray(q, dtype=float), np.ascontiguousarray(J, dtype=float),
                          np.asarray(actuators, dtype=float), float(condition),
                          np.asarray(previous_rates, dtype=float),
                          _NO_TWIST if twist is None else np.asarray(twist, dtype=float), twist is not None,
                          q_out, V_out, rates)
    return JogStep(q_out, V_out, rates, tuple(name for bit, name in LIMITED_BY if flags & bit))


def jog_state(limited: Tuple[str, ...], rates: NDArray[np.float64], velocity_limits: NDArray[np.float64],
              commanded: bool, refused: bool = False) -> str:
    """The jogger's state (one of JOG_STATES) after a step that bound by `limited` and commanded `rates`:
    `commanded`, a command within servo.timeout was followed; `refused`, the latest command was refused."""
    moving = bool(np.any(rates))
    if refused:
        return "refused"
    if not commanded:
        return "timeout" if moving else "stopped"
    if "hold" in limited:
        return "hold"
    share = float(np.max(np.abs(rates) / velocity_limits))
    for name, slowing, halted in _SLOWED:
        if name in limited:
            return halted if halted is not None and share < HALTED_SHARE else slowing
    return "moving" if moving else "stopped"


def held(q: NDArray[np.float64], clearance: float = math.nan) -> JogStep:
    """The safety net: stay at q, at rest."""
    return JogStep(np.array(q, dtype=float), np.zeros(6), np.zeros(5), ("hold",), clearance)
