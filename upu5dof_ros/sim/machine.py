"""Simulator: the state of the simulated 2SPS+UPU and its fixed-step RK4 steps (core.simulation, over the compiled
kernel).

Drives: efforts = saturate(kp (x_ref - x) + kd (v_ref - v) + feed-forward, limits.actuator_effort) per actuator
(kp = kd = 0 in effort mode; references and feed-forward are the command rows, sim/drive.py), evaluated at every
RK4 stage (a continuous drive, not a sampled one). Hard stops at the stroke ends (limits.leg_min, leg_max) and the
motor-angle limits (limits.alpha, limits.lambda) are inelastic: after a step, an actuator past its limit is put
back on it and its rate into the stop is removed by an impulse through the mass matrix. beta is passive: its
limit has no stop of its own.
"""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..config import SimSettings
from ..core.errors import InputShapeError, NonFiniteInputError, SimulationError
from ..core.geometry import Geometry, Limits
from ..core.mass import MassModel
from ..core.motion import track_motion
from ..core.simulation import SIM_SINGULAR, CommandRows, StepOutput, pack_parameters, run_steps, stops
from ..core.solve import solve_inverse


class Simulator:
    """State (actuators x, rates v, pose q, time t) and RK4 steps of h = 1 / rate."""

    def __init__(self, geom: Geometry, mass: MassModel, limits: Limits, sim: SimSettings,
                 home: Sequence[float]) -> None:
        if mass.is_static:
            raise SimulationError("the simulator needs a mass model (dynamics.* parameters): every mass is zero")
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
        """The kernel's parameters; an effort drive has no servo (kp = kd = 0)."""
        s = self.settings
        kp, kd = (s.kp, s.kd) if s.command_interface != "effort" else (np.zeros(5), np.zeros(5))
        return pack_parameters(kp, kd, s.max_effort, *stops(self.limits), self.h, self.limits.max_condition)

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
        assembly mode nearest the current pose. NonFiniteInputError or SimulationError with the reason otherwise."""
        x, v = np.asarray(positions, dtype=float), np.asarray(rates, dtype=float)
        if x.shape != (5,) or v.shape != (5,) or not (np.isfinite(x).all() and np.isfinite(v).all()):
            raise NonFiniteInputError("set_state needs 5 finite positions and 5 finite rates")
        tracked = track_motion(self.geom, x, self.q, v, None, self.limits)
        if tracked.mode is None:
            raise SimulationError(f"no upright assembly mode for actuators {x.tolist()} ({tracked.status})")
        if not tracked.inside_limits:
            raise SimulationError(f"actuators {x.tolist()} put the platform outside the limits")
        near_singular = self.limits.condition_violation(tracked.mode.condition)
        if near_singular:
            raise SimulationError(near_singular[0])
        self.y[:5], self.y[5:], self.q = x, v, np.array(tracked.mode.q)
        self.stopped = None

    def stop(self, reason: str) -> None:
        """Stop the machine where it is (the node found its bodies interpenetrating): nothing moves until reset or
        set_state."""
        self.stopped = reason

    # -- stepping -----------------------------------------------------------------------------------------
    def step(self, n: int, commands: CommandRows, wrench: ArrayLike) -> StepOutput:
        """n steps with the commands of their 2 n + 1 half steps from t, and an external wrench (6,) at o. After a
        stop (singular, ill-conditioned, lost) nothing moves until reset or set_state."""
        if self.stopped is not None:
            return StepOutput.nothing(SIM_SINGULAR)
        if commands.steps != n:
            raise InputShapeError(f"commands must be {2 * n + 1} finite rows, got {2 * commands.steps + 1}")
        out = run_steps(self.geom, self.mass, self.S, wrench, self.y, self.q, commands)
        self.t += out.steps * self.h
        if not out.ok:
            self.stopped = out.text
        return out

    def hold(self, n: int) -> CommandRows:
        """Commands that hold the current positions for n steps (position mode), or apply no effort (effort mode)."""
        return CommandRows.holding(n, self.positions)


def warm_up(geom: Geometry, mass: MassModel, limits: Limits, sim: SimSettings, home: Sequence[float]) -> None:
    """One step of a throw-away Simulator: loads (or, on a cold cache, compiles) the simulation kernels."""
    machine = Simulator(geom, mass, limits, sim, home)
    machine.step(1, machine.hold(1), np.zeros(6))


__all__ = ["Simulator", "warm_up"]
