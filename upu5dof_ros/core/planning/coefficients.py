"""The constraint coefficients of a path over a grid of s, in one batch.

With s_dot and s_ddot the path speed and acceleration, the actuators follow
    act_dot = A(s) s_dot,  act_ddot = A(s) s_ddot + B(s) s_dot^2,   A = d act / ds,  B = d2 act / ds2,
and, the dynamics being quadratic in the velocities, the efforts [Fa1 Fa2 Fa3 T_alpha T_lambda Fc]
    effort(s, s_dot, s_ddot) = a(s) s_ddot + b(s) s_dot^2 + c(s).
A and B are the actuator rates and accelerations of the compiled chain at (s_dot, s_ddot) = (1, 0); a, b, c come
from the compiled inverse dynamics at (0, 1), (1, 0) and (0, 0) (minus c), one call over the three stacked grids.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..dynamics import inverse_dynamics
from ..geometry import Geometry
from ..mass import MassModel
from ..rates import accel_from_rates, twist_from_rates
from ..solve import solve_inverse_batch
from .path import SplinePath


@dataclass(frozen=True)
class PathCoefficients:
    """The rows of the constraints at the grid points s (n,); efforts have 6 columns, Fc last (not limited)."""

    s: NDArray[np.float64]            # (n,)
    actuators: NDArray[np.float64]    # (n, 5) r1 r2 r3 alpha lambda
    A: NDArray[np.float64]            # (n, 5) d act / ds
    B: NDArray[np.float64]            # (n, 5) d2 act / ds2
    effort_a: NDArray[np.float64]     # (n, 6) the effort per unit s_ddot
    effort_b: NDArray[np.float64]     # (n, 6) per unit s_dot^2
    effort_c: NDArray[np.float64]     # (n, 6) at rest: gravity and the load


def path_coefficients(geom: Geometry, mass: MassModel, path: SplinePath, s: ArrayLike,
                      wrench: ArrayLike | None = None) -> PathCoefficients:
    """A, B and the effort rows a, b, c at the grid s (n,), with a constant external wrench (6,) at o."""
    s = np.asarray(s, dtype=np.float64)
    q, dq, ddq = path.q(s), path.dq_ds(s), path.d2q_ds2(s)
    n, zero = len(s), np.zeros_like(q)
    twist = twist_from_rates(geom, q, dq)                 # s_dot = 1
    accel_sd = accel_from_rates(geom, q, dq, ddq)         # s_dot = 1, s_ddot = 0
    accel_sdd = accel_from_rates(geom, q, zero, dq)       # s_dot = 0, s_ddot = 1
    kin = solve_inverse_batch(geom, q, twist, accel_sd)
    rest = np.zeros((n, 6))
    efforts = inverse_dynamics(geom, mass, np.concatenate([q, q, q]), np.concatenate([rest, twist, rest]),
                               np.concatenate([accel_sdd, accel_sd, rest]), wrench).total
    c = efforts[2 * n:]
    return PathCoefficients(s=s, actuators=kin.actuators, A=kin.velocity, B=kin.acceleration[:, :5],
                            effort_a=efforts[:n] - c, effort_b=efforts[n:2 * n] - c, effort_c=c)
