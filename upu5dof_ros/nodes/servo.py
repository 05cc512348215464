"""servo.enabled: jogging for the inverse node (docs/jogging.md). On a timer at servo.rate, the platform moves along
the latest target/twist from the current set-point (the latest commanded one, else `home`) by one core.jog step,
and each step is solved and published as a streamed set-point (through the online filter when that is on). A twist
older than servo.timeout stops the jog within the acceleration limits; at rest with no twist, nothing is sent. With
limits.check_clearance the jog slows down through servo.clearance_slowdown to a stop before limits.min_clearance
(core.jog.JogClearance), and a step that would still come closer is held."""
from __future__ import annotations

from typing import Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ..config import Settings
from ..core.clearance import Clearance
from ..core.jog import JogClearance, JogStep, held, jog_step
from ..core.solve import PoseSolver, solve_inverse
from ..core.solution import InverseSolution
from ..core.constants import JOG_SAME_SET_POINT as SAME_SET_POINT
from ..core.errors import InputRejected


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


class Jogger:
    """The jog's pose, its solution (J, condition, actuators), its last commanded actuator rates, what bound the
    last step, and (with a JogClearance) the clearance of its pose and the Clearance that held it (None: not held
    by the clearance)."""

    def __init__(self) -> None:
        self.sol: Optional[InverseSolution] = None
        self.rates = np.zeros(5)
        self.limited: Tuple[str, ...] = ()
        self.clearance = float("nan")
        self.collision: Optional[Clearance] = None

    @property
    def at_rest(self) -> bool:
        return not np.any(self.rates)

    def _seat(self, settings: Settings, q: NDArray[np.float64]) -> None:
        self.sol, self.rates = solve_pose_parameters(settings, q, np.zeros(6), None), np.zeros(5)
        self.clearance, self.collision = float("nan"), None

    def step(self, settings: Settings, solver: PoseSolver, start: Optional[NDArray[np.float64]],
             twist: Optional[NDArray[np.float64]], wrench: Optional[NDArray[np.float64]],
             clearance: Optional[JogClearance] = None) -> Optional[InverseSolution]:
        """The next set-point (None: at rest and no twist, nothing to send). `start`: the latest commanded
        set-point's q (None: home); `clearance`: the clearance rule (None: limits.check_clearance off)."""
        q0 = np.asarray(settings.home if start is None else start, dtype=float)
        if self.sol is None or np.abs(self.sol.q - q0).max() > SAME_SET_POINT:
            if twist is None:
                return None
            self._seat(settings, q0)
        if twist is None and self.at_rest:
            return None
        sol = self.sol
        step: JogStep = jog_step(settings.limits, settings.actuator_limits, sol.q, sol.J, sol.actuators,
                                 sol.condition, self.rates, twist, 1.0 / settings.servo.rate,
                                 settings.servo.slowdown_condition, clearance)
        try:
            nxt = solve_pose_parameters(settings, step.q, step.twist, wrench)
        except InputRejected:                             # the safety net: a limit would still be crossed
            step = held(sol.q, self.clearance)
            nxt = solve_pose_parameters(settings, sol.q, np.zeros(6), wrench)
        self.sol, self.rates, self.limited = nxt, step.rates, step.limited
        self.clearance, self.collision = step.clearance, step.collision
        return nxt
