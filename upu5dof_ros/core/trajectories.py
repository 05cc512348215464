"""Example trajectories in pose parameters q(t) with exact rates: the demo's smooth 5-DoF motion.

It repeats every 100 s and stays inside the default limits (legs 1.003..1.293 m, condition number <= 69), away from
the singular slice alpha = lambda = 0 (|alpha| + |lambda| >= 0.17 rad); checked by test_trajectories.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

#: The paper's example load (Sec. 6.1) in SI: F = (-20, 30, 60) kN, T = (-30, -30, 100) kN cm at o.
PAPER_WRENCH = np.array([-20e3, 30e3, 60e3, -300.0, -300.0, 1000.0])

CENTRE = np.array([0.15, 0.0, 0.2, 0.0, 1.11])
AMPLITUDE = np.array([0.08, 0.1, 0.1, 0.04, 0.03])
FREQUENCY = 2 * np.pi / 10.0 * np.array([1.0, 1.3, 0.7, 0.9, 1.1])   # rad/s; base period 10 s


def demo_trajectory(t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """(q, q_dot, q_ddot) at times t (s): q = CENTRE + AMPLITUDE sin(FREQUENCY t), shapes (..., 5)."""
    t = np.asarray(t, dtype=float)[..., None]
    s, c = np.sin(FREQUENCY * t), np.cos(FREQUENCY * t)
    return CENTRE + AMPLITUDE * s, AMPLITUDE * FREQUENCY * c, -AMPLITUDE * FREQUENCY**2 * s


#: The example path of `upu5dof plan` (docs/plan_example.yaml) and of `DEMO=plan`: waypoints q = [alpha, beta,
#: lambda, Yo, Zo] (rad, m), inside the default limits all along the spline through them (test_planning).
DEMO_PATH = np.array([[0.15, 0.0, 0.2, 0.0, 1.1], [0.25, 0.05, 0.1, 0.05, 1.15], [0.1, -0.1, 0.3, 0.02, 1.12],
                      [0.2, 0.1, 0.25, -0.05, 1.12], [0.3, 0.0, 0.15, 0.0, 1.12], [0.15, 0.05, 0.2, 0.03, 1.1]])
#: The load of `DEMO=plan`: the paper's example load scaled by 1/400, so that the example machine's drives
#: (msg_config/upu5dof_dynamics_example.yaml: 5 kN, 2 kN m) carry it with room for the servo's corrections.
DEMO_PATH_WRENCH = PAPER_WRENCH / 400.0
