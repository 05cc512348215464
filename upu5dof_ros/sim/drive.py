"""What the simulated drives are told, without ROS: the direct command of sim.command_interface (position,
velocity or effort), or a joint trajectory's spline (sim/interpolation.py), turned into the command rows of the
simulator's steps (core.simulation.CommandRows). nodes/sim/node.py feeds it the messages.

    drives = Drives("velocity", machine.positions)   # holds there
    drives.command(value, machine.t)                  # a direct command: replaces a spline
    drives.follow(spline)                             # a trajectory: replaces the direct command
    machine.step(n, drives.rows(machine.t, machine.h, n), wrench)

The rows, by what is active:
- a trajectory's spline: its positions, velocities and feed-forward efforts (it has them all; efforts zero when it
  has none);
- no command: hold the reference (where the machine was put), at rest;
- position: the command is the position reference;
- velocity: the command is the velocity reference, and the position reference its integral from the reference
  at the command's time (a new command continues it: the reference is continuous);
- effort: the command is the feed-forward effort (the drives have no servo in effort mode).
"""
from __future__ import annotations

from typing import Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..core.simulation import CommandRows
from .interpolation import TrajectorySpline


class Drives:
    """The drives' current command (or trajectory spline) and the velocity mode's position reference."""

    def __init__(self, interface: str, positions: ArrayLike) -> None:
        self.interface = interface                   # sim.command_interface: "position", "velocity" or "effort"
        self.command_t = 0.0                         # the time of the direct command
        self.hold(positions)

    def hold(self, positions: ArrayLike) -> None:
        """No command, no trajectory: hold `positions` (where the machine was put)."""
        self.direct: Optional[NDArray[np.float64]] = None    # the direct command, as received
        self.spline: Optional[TrajectorySpline] = None
        self.reference = np.array(positions, dtype=float)

    def set_interface(self, interface: str, positions: ArrayLike) -> bool:
        """A new command interface drops the command and the trajectory and holds `positions` (where the machine is);
        True when the interface changed (nothing happens otherwise)."""
        if interface == self.interface:
            return False
        self.interface = interface
        self.hold(positions)
        return True

    def reference_at(self, t: float) -> NDArray[np.float64]:
        """The velocity mode's position reference at time t (integrated from the last command)."""
        if self.direct is None:
            return self.reference
        return self.reference + self.direct * (t - self.command_t)

    def command(self, value: ArrayLike, t: float) -> None:
        """A direct command (position, velocity or effort, as the interface says) at time t: it replaces a
        trajectory."""
        if self.interface == "velocity":
            self.reference = self.reference_at(t)
        self.direct, self.command_t, self.spline = np.asarray(value, dtype=float), t, None

    def start_state(self, t: float, positions: ArrayLike, rates: ArrayLike) -> Tuple[NDArray[np.float64],
                                                                                     NDArray[np.float64]]:
        """Where a new trajectory starts at time t: from the reference of the trajectory it replaces (JTC's
        open_loop_control: streamed set-points keep a continuous reference, so the servo's error is not reset with
        every message), or from the measured state (positions, rates) when no trajectory is active."""
        if self.spline is not None:
            x0, v0, _ = self.spline.sample(np.array([t]))
            return x0[0], v0[0]
        return np.array(positions, dtype=float), np.array(rates, dtype=float)

    def follow(self, spline: TrajectorySpline) -> None:
        """A trajectory's spline: it replaces the current trajectory or direct command."""
        self.spline, self.direct = spline, None

    def rows(self, t0: float, h: float, n: int) -> CommandRows:
        """The command rows of n steps of h from t0: at the 2 n + 1 half steps t0, t0 + h/2, ..., t0 + n h."""
        rows = CommandRows.zeros(n)
        t = t0 + 0.5 * h * np.arange(2 * n + 1)
        if self.spline is not None:
            rows.positions[:], rows.velocities[:], rows.efforts[:] = self.spline.sample(t)
        elif self.direct is None:
            rows.positions[:] = self.reference
        elif self.interface == "position":
            rows.positions[:] = self.direct
        elif self.interface == "velocity":
            rows.positions[:] = self.reference + np.multiply.outer(t - self.command_t, self.direct)
            rows.velocities[:] = self.direct
        else:
            rows.efforts[:] = self.direct
        return rows


__all__ = ["Drives"]
