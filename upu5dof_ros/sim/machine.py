"""Simulator: the state of the simulated 2SPS+UPU and its fixed-step RK4 steps (core.kernels.simulate).

Drives: efforts = saturate(kp (x_ref - x) + kd (v_ref - v) + feed-forward, limits.actuator_effort) per actuator (kp = kd = 0 in
effort mode), evaluated at every RK4 stage (a continuous drive, not a sampled one). Hard stops at the stroke ends
(limits.leg_min, leg_max) and the motor-angle limits (limits.alpha, limits.lambda) are inelastic: after a step, an
actuator past its limit is put back on it and its rate into the stop is removed by an impulse through the mass
matrix (kernels.simulate). beta is passive: its limit has no stop of its own.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..config import SimSettings
from ..core.errors import GeometryError, NonFiniteInputError
from ..core.geometry import Geometry, Limits
from ..core.kernels import simulate as ks
from ..core.mass import MassModel
from ..core.solve import solve_inverse, track_motion

#: What each kernel status means (StepReport.status, the node's diagnostics).
STATUS_TEXT = {ks.SIM_OK: "ok", ks.SIM_SINGULAR: "J singular: the simulation stopped",
               ks.SIM_NO_POSE: "no pose for these actuator values (tracking lost): the simulation stopped",
               ks.SIM_NONFINITE: "non-finite accelerations: the simulation stopped",
               ks.SIM_ILL_CONDITIONED: "condition number above limits.max_condition: the simulation stopped "
                                       "before leaving the regular workspace"}


@dataclass(frozen=True)
class StepReport:
    """What a call to Simulator.step did."""

    status: int                          # ks.SIM_*; STATUS_TEXT[status] says it in words
    steps: int                           # steps done (all of them unless the simulation stopped)
    effort: NDArray[np.float64]          # (5,) drive efforts applied at the last step (saturated)
    contact: NDArray[np.float64]         # (5,) -1 / +1 at the low / high stop during the call, else 0
    condition: float                     # condition number at the last step's start

    @property
    def ok(self) -> bool:
        return self.status == ks.SIM_OK


class Simulator:
    """State (actuators x, rates v, pose q, time t) and RK4 steps of h = 1 / rate."""

    def __init__(self, geom: Geometry, mass: MassModel, limits: Limits, sim: SimSettings,
                 home: Sequence[float]) -> None:
        if mass.is_static:
            raise GeometryError("the simulator needs a mass model (dynamics.* parameters): every mass is zero")
        self.geom, self.mass = geom, mass
        self.home = np.asarray(home, dtype=float)
        self.y, self.q, self.t = np.zeros(10), self.home.copy(), 0.0
        self.stopped: Optional[str] = None
        self.configure(limits, sim)
        self.reset()

    def configure(self, limits: Limits, sim: SimSettings) -> None:
        """New drive gains, effort limits, stops and step (sim.rate), applied from the next step on: the state and
        the time are kept (only geometry and mass need a new Simulator)."""
        self.limits, self.settings = limits, sim
        self.h = 1.0 / sim.rate
        self.S = self._packed()

    def _packed(self) -> NDArray[np.float64]:
        s, lim = self.settings, self.limits
        S = np.zeros(ks.S_SIZE)
        S[ks.S_KP:ks.S_KP + 5], S[ks.S_KD:ks.S_KD + 5], S[ks.S_MAX:ks.S_MAX + 5] = s.kp, s.kd, s.max_effort
        S[ks.S_LO:ks.S_LO + 5] = [lim.leg_min] * 3 + [lim.alpha[0], lim.lambda_[0]]
        S[ks.S_HI:ks.S_HI + 5] = [lim.leg_max] * 3 + [lim.alpha[1], lim.lambda_[1]]
        S[ks.S_H], S[ks.S_MAX_COND] = self.h, lim.max_condition
        if s.command_interface == "effort":
            S[ks.S_KP:ks.S_KP + 5] = S[ks.S_KD:ks.S_KD + 5] = 0.0
        return S

    # -- state --------------------------------------------------------------------------------------------
    @property
    def positions(self) -> NDArray[np.float64]:
        return self.y[:5]

    @property
    def rates(self) -> NDArray[np.float64]:
        return self.y[5:]

    def reset(self, q: Optional[ArrayLike] = None) -> None:
        """At rest at pose q (default home), time unchanged."""
        q = self.home if q is None else np.asarray(q, dtype=float)
        self.y[:5], self.y[5:] = solve_inverse(self.geom, q).actuators, 0.0
        self.q = np.array(q, dtype=float)
        self.stopped = None

    def set_state(self, positions: ArrayLike, rates: ArrayLike) -> None:
        """Actuator positions and rates (validated: finite, an upright assembly mode, inside the limits); the
        assembly mode nearest the current pose. Upu5dofError with the reason otherwise."""
        x, v = np.asarray(positions, dtype=float), np.asarray(rates, dtype=float)
        if x.shape != (5,) or v.shape != (5,) or not (np.isfinite(x).all() and np.isfinite(v).all()):
            raise NonFiniteInputError("set_state needs 5 finite positions and 5 finite rates")
        tracked = track_motion(self.geom, x, self.q, v, None, self.limits)
        if tracked.mode is None:
            raise GeometryError(f"no upright assembly mode for actuators {x.tolist()} ({tracked.status})")
        if not tracked.inside_limits:
            raise GeometryError(f"actuators {x.tolist()} put the platform outside the limits")
        if not tracked.mode.condition <= self.limits.max_condition:
            raise GeometryError(f"condition number {tracked.mode.condition:.4g} above limits.max_condition")
        self.y[:5], self.y[5:], self.q = x, v, np.array(tracked.mode.q)
        self.stopped = None

    # -- stepping -----------------------------------------------------------------------------------------
    def step(self, n: int, commands: NDArray[np.float64], wrench: ArrayLike) -> StepReport:
        """n steps with commands (2 n + 1, 15) at the half steps from t (kernels.simulate: C_POS, C_VEL, C_EFF)
        and an external wrench (6,) at o. After a stop (singular, ill-conditioned, lost) nothing moves until
        reset or set_state."""
        if self.stopped is not None:
            return StepReport(ks.SIM_SINGULAR, 0, np.zeros(5), np.zeros(5), math.nan)
        C = np.ascontiguousarray(commands, dtype=np.float64)
        if C.shape != (2 * n + 1, ks.C_SIZE) or not np.isfinite(C).all():
            raise NonFiniteInputError(f"commands must be {2 * n + 1} finite rows of {ks.C_SIZE}")
        W = np.asarray(wrench, dtype=np.float64)
        out = np.zeros(ks.O_SIZE)
        status = int(ks.simulate_steps(self.geom.packed, self.mass.packed, self.S, W, self.y, self.q, C, n, out))
        steps = int(out[ks.O_STEPS])
        self.t += steps * self.h
        if status != ks.SIM_OK:
            self.stopped = STATUS_TEXT[status]
        return StepReport(status, steps, out[ks.O_EFFORT:ks.O_EFFORT + 5].copy(),
                          out[ks.O_CONTACT:ks.O_CONTACT + 5].copy(), float(out[ks.O_COND]))

    def hold(self, n: int) -> NDArray[np.float64]:
        """Commands that hold the current positions for n steps (position mode), or apply no effort (effort mode)."""
        C = np.zeros((2 * n + 1, ks.C_SIZE))
        C[:, ks.C_POS:ks.C_POS + 5] = self.positions
        return C


def warm_up(geom: Geometry, mass: MassModel, limits: Limits, sim: SimSettings, home: Sequence[float]) -> None:
    """One step of a throw-away Simulator: loads (or, on a cold cache, compiles) the simulation kernels."""
    machine = Simulator(geom, mass, limits, sim, home)
    machine.step(1, machine.hold(1), np.zeros(6))


__all__ = ["Simulator", "StepReport", "STATUS_TEXT", "warm_up"]
