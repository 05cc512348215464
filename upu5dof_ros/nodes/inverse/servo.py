"""servo.enabled: jogging for the inverse node (docs/jogging.md). On a timer at servo.rate, the platform moves along
the latest jog command -- a target/twist in base_frame or in platform_frame, or actuator rates on
target/actuator_jog (core.jog_command) -- from the current set-point (the latest commanded one, else `home`) by one
core.jog step, and each step is solved and published as a streamed set-point (through the online filter when that
is on). A command older than servo.timeout, or refused, stops the jog within the acceleration limits; at rest with no
command, nothing is sent. With limits.check_clearance the jog slows down through servo.clearance_slowdown to a stop
before limits.min_clearance (core.jog.JogClearance), and a step that would still come closer is held. The jogger's
state (core.jog.JOG_STATES) goes on servo/status when it changes."""
from __future__ import annotations

import math
from typing import Optional, Sequence, Tuple, Union

import numpy as np
from numpy.typing import NDArray
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from ...config import Settings
from ...core.clearance import Clearance
from ...core.jog import JogClearance, JogStep, held, jog_state, jog_step
from ...core.jog_command import JOG_POLICY, JogCommand, actuator_step, check_jog_twist, platform_twist_to_base
from ..common import messages as m
from ..common.targets import check_magnitude
from ...core.solve import solve_inverse
from ...core.solution import InverseSolution
from ...core.constants import JOG_SAME_SET_POINT as SAME_SET_POINT
from ...core.errors import InputRejected


def solve_pose_parameters(settings: Settings, q: NDArray[np.float64], twist: NDArray[np.float64],
                          wrench: Optional[NDArray[np.float64]]) -> InverseSolution:
    """The set-point at pose parameters q (the jog moves in q, so no pose decomposition): the inverse chain with the
    mass model, or InputRejected outside the stroke or angle limits, past limits.max_condition, or singular."""
    # the step's twist was admissible at the previous pose: made admissible here (v_x), as 'project' does
    sol = solve_inverse(settings.geometry, q, twist, None, wrench, policy="project",
                        mass=None if settings.mass.is_static else settings.mass)
    lim = settings.limits
    problems = lim.violations(sol.q.tolist(), sol.actuators[:3].tolist())
    if not sol.regular:
        problems.append("singular")
    else:
        problems += lim.condition_violation(sol.condition)
    if problems:
        raise InputRejected("jog: " + "; ".join(problems))
    return sol


#: A jog command: a core.jog_command.JogCommand, or a base-frame twist (6,) as an array.
Command = Union[JogCommand, NDArray[np.float64]]


class Jogger:
    """The jog's pose, its solution (J, condition, actuators), its last commanded actuator rates, what bound the
    last step, whether it followed a command (`commanded`), and (with a JogClearance) the clearance of its pose and
    the Clearance that held it (None: not held by the clearance)."""

    def __init__(self) -> None:
        self.sol: Optional[InverseSolution] = None
        self.rates = np.zeros(5)
        self.limited: Tuple[str, ...] = ()
        self.commanded = False
        self.kind = "base"                                # what the last command was (core.jog_command.JOG_KINDS)
        self.clearance = float("nan")
        self.collision: Optional[Clearance] = None

    @property
    def at_rest(self) -> bool:
        return not np.any(self.rates)

    def _seat(self, settings: Settings, q: NDArray[np.float64]) -> None:
        self.sol, self.rates = solve_pose_parameters(settings, q, np.zeros(6), None), np.zeros(5)
        self.clearance, self.collision = float("nan"), None

    def _moved(self, q0: NDArray[np.float64]) -> bool:
        return self.sol is None or bool(np.abs(self.sol.q - q0).max() > SAME_SET_POINT)

    def present(self, settings: Settings, start: Optional[NDArray[np.float64]]) -> InverseSolution:
        """The jog's present set-point (the one a command arriving now is checked at): its own pose, or `start`
        (None: home) at rest when another input moved the set-point. InputRejected outside the limits."""
        q0 = np.asarray(settings.home if start is None else start, dtype=float)
        if self._moved(q0):
            self._seat(settings, q0)
        return self.sol

    def state(self, settings: Settings, refused: bool = False) -> str:
        """The jogger's state after its last step (core.jog.jog_state, JOG_STATES)."""
        return jog_state(self.limited, self.rates, settings.actuator_limits.array("velocity"), self.commanded,
                         refused)

    def step(self, settings: Settings, start: Optional[NDArray[np.float64]], command: Optional[Command],
             wrench: Optional[NDArray[np.float64]], clearance: Optional[JogClearance] = None
             ) -> Optional[InverseSolution]:
        """The next set-point (None: at rest and no command, nothing to send). `start`: the latest commanded
        set-point's q (None: home); `command`: what to follow (None: stop; an array is a base-frame twist);
        `clearance`: the clearance rule (None: limits.check_clearance off)."""
        q0 = np.asarray(settings.home if start is None else start, dtype=float)
        self.commanded = command is not None
        if self._moved(q0):
            if command is None:                           # another input moved the set-point: the jog is over
                self.rates, self.limited = np.zeros(5), ()
                return None
            self._seat(settings, q0)
        if command is None and self.at_rest:
            self.limited = ()
            return None
        sol, dt = self.sol, 1.0 / settings.servo.rate
        if command is not None:
            self.kind = command.kind if isinstance(command, JogCommand) else "base"
        twist = None if command is None else (command.twist(sol.ik.R, sol.J) if isinstance(command, JogCommand)
                                               else command)
        exact = None
        if self.kind == "actuators":                      # the drives move by exactly their rates x dt
            geom, act = settings.geometry, sol.actuators.copy()
            exact = lambda q_next, rates: actuator_step(geom, q_next, act + rates * dt, rates)   # noqa: E731
        step: JogStep = jog_step(settings.limits, settings.actuator_limits, sol.q, sol.J, sol.actuators,
                                 sol.condition, self.rates, twist, dt, settings.servo.slowdown_condition, clearance,
                                 exact)
        try:
            nxt = solve_pose_parameters(settings, step.q, step.twist, wrench)
        except InputRejected:                             # the safety net: a limit would still be crossed
            step = held(sol.q, self.clearance)
            nxt = solve_pose_parameters(settings, sol.q, np.zeros(6), wrench)
        self.sol, self.rates, self.limited = nxt, step.rates, step.limited
        self.clearance, self.collision = step.clearance, step.collision
        return nxt


class JogInput:
    """The latest jog command taken (target/twist or target/actuator_jog, whichever came last), when it came, and
    the reason of a refusal since (a refused command stops the jog: the previous one is not followed on)."""

    def __init__(self) -> None:
        self.command: Optional[JogCommand] = None
        self.received = -math.inf
        self.refused: Optional[str] = None

    def take(self, command: JogCommand, now: float) -> None:
        self.command, self.received, self.refused = command, now, None

    def refuse(self, reason: str) -> None:
        self.command, self.refused = None, reason

    def fresh(self, now: float, timeout: float) -> Optional[JogCommand]:
        """The command if it came within `timeout` s (a clock set back: stale), else None."""
        if self.command is None or not 0.0 <= now - self.received <= timeout:
            return None
        return self.command

    def take_twist(self, settings: Settings, jogger: Jogger, frame_id: str, value: Sequence[float],
                   start: Optional[NDArray[np.float64]], now: float) -> NDArray[np.float64]:
        """Take a target/twist (jog_twist, checked at the jogger's present set-point); return it in the base frame
        there (what the node stores as the twist of its other inputs)."""
        present = jogger.present(settings, start)
        command = jog_twist(settings, frame_id, value, present)
        self.take(command, now)
        return command.twist(present.ik.R, present.J)

    def take_actuators(self, settings: Settings, msg: JointState, now: float) -> None:
        """Take a target/actuator_jog (actuator_jog); refused while servo.enabled is false."""
        if not settings.servo.enabled:
            raise InputRejected("servo.enabled is false: actuator jogging is off (nothing is moved)")
        self.take(actuator_jog(settings, msg), now)


def jog_twist(settings: Settings, frame_id: str, value: Sequence[float], present: InverseSolution) -> JogCommand:
    """target/twist (finite, checked by the reader) as a jog command: in base_frame (or '') or platform_frame (each
    step rotates it by its pose's orientation), within limits.max_speed, checked at the present set-point
    (core.jog_command.check_jog_twist); else InputRejected with the reason.

    A jog always projects (JOG_POLICY): off the 5-DoF constraint its admissible part is jogged, with a note (a WARN
    on /diagnostics), whatever constraint_policy says for targets. A joystick's twist cannot stay on the
    constraint set, which turns with alpha: under 'reject' almost every jog would be refused, and jogging has
    always moved the admissible part. A twist with nothing admissible (a linear.x alone) is refused, saying so."""
    base, platform = settings.base_frame, settings.platform_frame
    if frame_id not in ("", base, platform):
        raise InputRejected(f"target/twist is in frame '{frame_id}', expected '{base}' or '{platform}' (no tf "
                            "lookups are done)")
    check_magnitude(settings, "twist", value, "target/twist")
    V = np.array(value, dtype=float)
    kind = "platform" if frame_id == platform and platform != base else "base"
    what = "target/twist" if kind == "base" else f"target/twist (in {platform}, rotated into {base})"
    V_base = platform_twist_to_base(present.ik.R, V) if kind == "platform" else V
    notes = check_jog_twist(present.J, V_base, settings.geometry.e, JOG_POLICY, settings.constraint_tolerance, what)
    return JogCommand(kind, V, notes)


def actuator_jog(settings: Settings, msg: JointState) -> JogCommand:
    """target/actuator_jog as a jog command: the velocity field by joint name (any order, a subset: the others at
    rate 0; m/s for the legs, rad/s for alpha and lambda), finite and within limits.max_speed; no position or
    effort. Else InputRejected with the reason."""
    names = list(msg.name)
    if len(msg.position) or len(msg.effort):
        raise InputRejected(f"takes velocities only: position has {len(msg.position)} and effort "
                            f"{len(msg.effort)} values (leave them empty)")
    if not names:
        raise InputRejected(f"names no joint (expected some of {', '.join(settings.joint_names)})")
    if len(msg.velocity) != len(names):
        raise InputRejected(f"has {len(msg.velocity)} velocities for {len(names)} names")
    unknown = [n for n in names if n not in settings.joint_names]
    if unknown:
        raise InputRejected(f"unknown joint(s) {', '.join(repr(n) for n in unknown)} (joint_names: "
                            f"{', '.join(settings.joint_names)})")
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputRejected(f"names {', '.join(repr(n) for n in twice)} more than once")
    values = m.finite(list(msg.velocity), "velocity")
    bound = settings.limits_max_speed
    for name, v in zip(names, values):
        if not abs(v) <= bound:
            raise InputRejected(f"velocity of {name} ({v:.4g}) exceeds limits.max_speed = {bound:g} (m/s or rad/s)")
    rates = np.zeros(5)
    for name, v in zip(names, values):
        rates[settings.joint_names.index(name)] = v
    return JogCommand("actuators", rates)


class JogStatus:
    """servo/status: the jogger's state (core.jog.JOG_STATES) as std_msgs/String, published when it changes (the
    publisher is latched: a late subscriber gets the present state)."""

    def __init__(self, publisher) -> None:
        self.publisher = publisher
        self.state: Optional[str] = None
        self._msg = String()

    def update(self, state: str) -> None:
        if state != self.state:
            self.state = self._msg.data = state
            self.publisher.publish(self._msg)


__all__ = ["Command", "JogInput", "JogStatus", "Jogger", "actuator_jog", "jog_twist", "solve_pose_parameters"]
