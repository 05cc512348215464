"""Online jerk-limited motion of the 5 drives (r1 r2 r3 in m, alpha lambda in rad): one control period at a time,
the time-optimal motion from the drives' current state towards a streamed target, within the velocity,
acceleration and jerk limits (limits.actuator_*). Our wrapper over Ruckig (pinned in requirements.txt): only this
module imports ruckig, so that the generator can be replaced.

    limiter = OnlineLimiter.from_limits(settings.actuator_limits, period=0.001)
    limiter.reset(q_measured)                  # the drives' state, once (velocity, acceleration: zero if omitted)
    state = limiter.step_towards(q_target)     # every period; state.position/velocity/acceleration: the set-point
    state = limiter.step_to_rest()             # the input stopped or a target was refused: brake within limits

Every step starts from the state the previous one produced (Ruckig replans from it whenever the target or the
control interface changes), so a target that changes every period still gives a continuous position, velocity and
acceleration with |jerk| <= limit. The target is always reached at rest (target velocity and acceleration 0); the
axes are time-synchronised (Ruckig's default: all five arrive together), which on a streamed target also slows an
axis with little to do down to the pace of the saturated ones (test_online measures it). A state given to reset that
is beyond the limits (|v| > vmax or |a| > amax) is brought back within them by Ruckig's brake profile first.

Ruckig's Python binding raises ruckig.RuckigError (rather than returning a negative Result) for invalid input and
failed calculations; both, and any negative Result, are re-raised here as OnlineLimiterError naming the cause, the
state unchanged and the next step planned afresh from it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import List, Optional

import numpy as np
import ruckig
from numpy.typing import ArrayLike, NDArray

from .actuator_limits import UNITS, ActuatorLimits
from .errors import ConfigError, InputShapeError, NonFiniteInputError, Upu5dofError

#: The drives, in the order of every (5,) array here.
ACTUATOR_NAMES = ("r1", "r2", "r3", "alpha", "lambda")
NDOF = len(ACTUATOR_NAMES)
_ZEROS = [0.0] * NDOF
_FINISHED = ruckig.Result.Finished
_WORKING = ruckig.Result.Working


class NotResetError(Upu5dofError, RuntimeError):
    """A step before the drives' state was given (OnlineLimiter.reset)."""


class OnlineLimiterError(RuntimeError):
    """Ruckig refused or failed a calculation (its message or Result code in the text); the state is unchanged."""


@dataclass(frozen=True, slots=True)
class OnlineState:
    """The drives' set-point after a step: position (m, rad), velocity (m/s, rad/s), acceleration (m/s^2, rad/s^2),
    each (5,) [r1 r2 r3 alpha lambda] and a fresh array (never changed afterwards by the limiter). `at_target`: the
    motion the last step asked for is complete: at the target at rest (step_towards), or at rest (step_to_rest);
    False after reset."""

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    at_target: bool


def _not_reset() -> NotResetError:
    return NotResetError("OnlineLimiter has no state yet: call reset(position, velocity=None, acceleration=None) "
                         "with the drives' state before the first step")


def _limit(values: ArrayLike, name: str) -> List[float]:
    """A (5,) limit as a list of positive finite floats, or ConfigError naming it and its units."""
    try:
        a = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        a = np.empty(0)
    if a.shape != (NDOF,) or not (np.all(np.isfinite(a)) and np.all(a > 0.0)):
        linear, angular = UNITS[name]
        raise ConfigError(f"OnlineLimiter {name} limit must be 5 positive finite values (r1 r2 r3 in {linear}, "
                            f"alpha lambda in {angular}; 1e6 and up for 'no limit in practice'), got {values!r}")
    return a.tolist()


def _vector(values: ArrayLike, name: str) -> List[float]:
    """A (5,) state or target as a list of finite floats; InputShapeError / NonFiniteInputError otherwise."""
    a = np.asarray(values, dtype=np.float64)
    if a.shape != (NDOF,):
        raise InputShapeError(f"{name} must be 5 values (r1 r2 r3 alpha lambda), got shape {a.shape}")
    out = a.tolist()
    if not math.isfinite(sum(out)) and not all(map(math.isfinite, out)):   # the sum: one check when all is well
        bad = ", ".join(ACTUATOR_NAMES[i] for i, x in enumerate(out) if not math.isfinite(x))
        raise NonFiniteInputError(f"{name} contains NaN or Inf ({bad}): {out}")
    return out


class OnlineLimiter:
    """Time-optimal, jerk-limited motion of the 5 drives towards a streamed target, one period per step (Ruckig).

    velocity, acceleration, jerk: (5,) symmetric limits |v| <= velocity etc. (SI, > 0 and finite; 1e6 and up means
    "no limit in practice"); period: the control period (s, > 0). Bad values raise ConfigError (a ValueError).
    Call reset with the drives' state before the first step (NotResetError, a ValueError, otherwise)."""

    def __init__(self, velocity: ArrayLike, acceleration: ArrayLike, jerk: ArrayLike, period: float) -> None:
        vmax, amax, jmax = _limit(velocity, "velocity"), _limit(acceleration, "acceleration"), _limit(jerk, "jerk")
        try:
            dt = float(period)
        except (TypeError, ValueError):
            dt = math.nan
        if not (math.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"OnlineLimiter period must be a positive finite time in s, got {period!r}")
        self._period = dt
        self._limits = tuple(np.array(x) for x in (vmax, amax, jmax))
        # Built once: every step only writes the target (when it changed) and reads the new state.
        self._otg = ruckig.Ruckig(NDOF, dt)
        self._inp = ruckig.InputParameter(NDOF)
        self._out = ruckig.OutputParameter(NDOF)
        self._inp.max_velocity = vmax
        self._inp.max_acceleration = amax
        self._inp.max_jerk = jmax
        self._inp.target_velocity = _ZEROS
        self._inp.target_acceleration = _ZEROS
        self._inp.synchronization = ruckig.Synchronization.Time        # Ruckig's default, stated
        self._inp.control_interface = ruckig.ControlInterface.Position
        self._position_mode = True
        self._target: Optional[List[float]] = None    # the target in _inp (position mode), None: to be written
        self._state: Optional[OnlineState] = None

    @classmethod
    def from_limits(cls, limits: ActuatorLimits, period: float) -> "OnlineLimiter":
        """The limiter of the drives' velocity, acceleration and jerk limits (limits.actuator_*)."""
        return cls(limits.array("velocity"), limits.array("acceleration"), limits.array("jerk"), period)

    @property
    def period(self) -> float:
        """The control period (s): the time one step advances."""
        return self._period

    @property
    def velocity_limit(self) -> NDArray[np.float64]:
        return self._limits[0].copy()

    @property
    def jerk_limit(self) -> NDArray[np.float64]:
        return self._limits[2].copy()

    @property
    def state(self) -> OnlineState:
        """The drives' set-point after the last step (or as given to reset); NotResetError before reset."""
        if self._state is None:
            raise _not_reset()
        return self._state

    def reset(self, position: ArrayLike, velocity: Optional[ArrayLike] = None,
              acceleration: Optional[ArrayLike] = None) -> None:
        """Start from the drives' state: position (5,), velocity and acceleration (5,) or None (zeros). The next
        step plans afresh from it."""
        p = _vector(position, "position")
        v = _ZEROS if velocity is None else _vector(velocity, "velocity")
        a = _ZEROS if acceleration is None else _vector(acceleration, "acceleration")
        self._inp.current_position = p
        self._inp.current_velocity = v
        self._inp.current_acceleration = a
        self._otg.reset()                                   # forget the previous trajectory, whatever the state
        self._state = OnlineState(np.array(p), np.array(v), np.array(a), False)

    def step_towards(self, target: ArrayLike) -> OnlineState:
        """One period of the time-optimal motion from the current state to `target` (5,) at rest, within the
        limits. A target that differs from the previous one is planned afresh from the current state (continuous
        motion). NonFiniteInputError / InputShapeError (ValueErrors) on a bad target; the state is then unchanged."""
        if self._state is None:
            raise _not_reset()
        t = _vector(target, "target")
        inp = self._inp
        if not self._position_mode:
            inp.control_interface = ruckig.ControlInterface.Position
            self._position_mode = True
        if t != self._target:
            inp.target_position = t
            self._target = t
        return self._update(t)

    def step_to_rest(self) -> OnlineState:
        """One period of bringing the drives to rest (velocity 0, acceleration 0) as fast as the acceleration and
        jerk limits allow (Ruckig's velocity interface): for when the input stops or a target is refused. The
        velocity stays within its limit when the state can stop accelerating within it (|v + a |a| / (2 jerk)| <=
        velocity), as every state produced by step_towards can."""
        if self._state is None:
            raise _not_reset()
        if self._position_mode:
            self._inp.control_interface = ruckig.ControlInterface.Velocity   # target_velocity/acceleration: 0
            self._position_mode = False
        return self._update(None)

    def _update(self, target: Optional[List[float]]) -> OnlineState:
        """One Ruckig update; the new state passed on as the next step's current state. `target`: the position
        target (position mode) or None (rest)."""
        inp, out = self._inp, self._out
        try:
            result = self._otg.update(inp, out)
        except ruckig.RuckigError as exc:
            self._fail()
            raise OnlineLimiterError(f"ruckig could not plan the step: {_ruckig_message(exc)} "
                                     f"({self._describe()})") from exc
        if result != _WORKING and result != _FINISHED:
            self._fail()
            raise OnlineLimiterError(f"ruckig returned {_result_name(result)} ({self._describe()})")
        p, v, a = out.new_position, out.new_velocity, out.new_acceleration
        finished = result == _FINISHED
        if finished:
            # Ruckig's end state is the profile's end up to rounding (a few ulp off the target, |v| ~ 1e-17): the
            # exact target at rest instead, so that a held target gives the very same set-point every period.
            end = p if target is None else target
            if p != end or v != _ZEROS or a != _ZEROS:
                p, v, a = end, _ZEROS, _ZEROS
                inp.current_position = p
                inp.current_velocity = v
                inp.current_acceleration = a
            else:
                out.pass_to_input(inp)
        else:
            out.pass_to_input(inp)
        self._state = state = OnlineState(np.array(p), np.array(v), np.array(a), finished)
        return state

    def _fail(self) -> None:
        """After a failed calculation: the current state in _inp is untouched, but Ruckig may have overwritten part
        of its trajectory while still holding the previous input as the one it planned for, so that the same input
        again would continue a corrupted trajectory (seen with 0.19.4: a jerk of 50x the limit on the failing axis).
        Forget it: the next step plans afresh from the current state, with its target written again."""
        self._otg.reset()
        self._target = None

    def _describe(self) -> str:
        inp = self._inp
        towards = f"towards {inp.target_position}" if self._position_mode else "to rest"
        return (f"{towards} from position {inp.current_position}, velocity {inp.current_velocity}, acceleration "
                f"{inp.current_acceleration}; limits velocity {inp.max_velocity}, acceleration "
                f"{inp.max_acceleration}, jerk {inp.max_jerk}")


#: Ruckig's "error in step N" messages: the calculation stage that failed, as its Result names it.
_STEPS = {"step 1": "Result.ErrorExecutionTimeCalculation (the time-optimal profile of one axis)",
          "step 2": "Result.ErrorSynchronizationCalculation (the common duration of the axes)"}


def _result_name(result: int) -> str:
    try:
        return repr(ruckig.Result(result))
    except ValueError:
        return f"unknown result {int(result)}"


def _ruckig_message(exc: Exception) -> str:
    """RuckigError's text without the input dump it appends (restated by _describe), the failed stage named."""
    text = str(exc).strip().split(" input:", 1)[0].strip()
    for step, name in _STEPS.items():
        if f"error in {step}," in text:
            return f"{text} = {name}"
    return text
