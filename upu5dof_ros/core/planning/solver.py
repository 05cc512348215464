"""Our wrapper over toppra (pinned in requirements.txt): the fastest rest-to-rest path speed on a grid, given the
constraint rows. Only this module imports toppra, so that the solver can be replaced.

The problem, with x = s_dot^2 and u = s_ddot (constant on each grid interval, so x is linear in s there):
    x_i <= x_max_i,   |a_i u + b_i x + c_i| <= bound   (row by row),
in toppra's interpolation discretisation (DiscretizationType.Interpolation): the rows of grid point i + 1 are also
enforced with interval i's u and x_{i+1} = x_i + 2 (s_{i+1} - s_i) u. Both ends of every interval then satisfy
every row with the acceleration that actually acts on it; what remains between grid points is the curvature of
a, b, c along s, second order in the grid step (docs/planning.md).
"""
from __future__ import annotations

import logging

import numpy as np
import toppra
from numpy.typing import NDArray
from toppra.constraint import DiscretizationType, LinearConstraint, canlinear_colloc_to_interpolate

from ..errors import PathRefusedError

#: Largest x = s_dot^2 (1/s^2): toppra's own cap (toppra.constants.MAXX = 1e4, i.e. 100 path segments per
#: second). It binds only where the limits do not (values of 1e6 and up, "no limit in practice").
X_CAP = float(toppra.constants.MAXX)

logging.getLogger("toppra").setLevel(logging.ERROR)   # toppra logs a failure as a warning: we raise instead


class _GridRows(LinearConstraint):
    """Precomputed rows as a toppra constraint: compute_constraint_params returns the batch arrays as they are."""

    def __init__(self, params: tuple) -> None:
        super().__init__()
        self.discretization_type = DiscretizationType.Interpolation
        self.identical = True
        self._params = params

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        return self._params


class _Interval:
    """The one attribute of a geometric path that toppra's algorithm reads once the rows are given."""

    def __init__(self, s: NDArray[np.float64]) -> None:
        self.path_interval = np.array([s[0], s[-1]])


def time_optimal_speed(s: NDArray[np.float64], x_max: NDArray[np.float64], a: NDArray[np.float64],
                       b: NDArray[np.float64], c: NDArray[np.float64], bound: NDArray[np.float64]
                       ) -> NDArray[np.float64]:
    """s_dot (n,) at the grid s (n,) of the time-optimal motion from rest to rest under x_i <= x_max_i (n,) and
    |a u + b x + c| <= bound, with a, b, c (n, m) and bound (m,) > 0. PathRefusedError when no motion exists."""
    a, b, c = a / bound, b / bound, c / bound          # unit bounds: the rows are comparable for the LP
    m = a.shape[1]
    F = np.vstack([np.eye(m), -np.eye(m)])
    g = np.ones(2 * m)
    rows = canlinear_colloc_to_interpolate(a, b, c, F, g, None, None, s, identical=True)[:5]
    xbound = np.column_stack([np.zeros(len(s)), np.minimum(x_max, X_CAP)])
    algo = toppra.algorithm.TOPPRA([_GridRows((*rows, None, xbound))], _Interval(s), gridpoints=s,
                                   solver_wrapper="seidel")
    _, sd, _, K = algo.compute_parameterization(0.0, 0.0, return_data=True)
    if sd is None:
        empty = np.flatnonzero(np.isnan(K).any(axis=1) | (K[:, 1] < K[:, 0]))
        i = int(empty[-1]) if len(empty) else 0         # K is built backwards from the end: the last empty set
        raise PathRefusedError("no path speed satisfies the acceleration and effort limits from there on (the "
                               "drives cannot start, stop or pass there)", float(s[i]))
    return np.maximum(sd, 0.0)
