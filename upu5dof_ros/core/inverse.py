"""Inverse displacement (Eqs. 2, 3, 5a): a_i = R a_i^m + o, r_i = |a_i - A_i|, delta_i, e_i, from the vector forms.

The equations are in core.kernels.equations.pose_terms; this module validates, batches and packs the result.
The printed scalar expansions 5b, 5c and 6 contain typos (see errata); they are not used.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .batching import flat, unflat
from .constants import MIN_LEG
from .errors import LegLengthError
from .geometry import Geometry
from .kernels import batch
from .pose import validate_q
from .validation import first_bad


@dataclass(frozen=True)
class InverseDisplacement:
    """Result of Eqs. 2-6 for poses q (..., 5). Leg index is the second-to-last axis where there is one."""

    q: NDArray[np.float64]        # (..., 5) pose parameters
    o: NDArray[np.float64]        # (..., 3) platform centre in {B}
    R: NDArray[np.float64]        # (..., 3, 3) rotation {m} -> {B}
    a: NDArray[np.float64]        # (..., 3, 3) platform joints a_i in {B} (rows i = 1..3)
    e: NDArray[np.float64]        # (..., 3, 3) e_i = a_i - o = R a_i^m
    legs: NDArray[np.float64]     # (..., 3) r_i
    delta: NDArray[np.float64]    # (..., 3, 3) unit leg vectors delta_i
    line: NDArray[np.float64]     # (..., 9) the UPU constraint line: c, Q, d (Eqs. 11b-11e; jacobian.ConstraintLine)

    @property
    def actuators(self) -> NDArray[np.float64]:
        """(r1, r2, r3, alpha, lambda), shape (..., 5)."""
        return np.concatenate([self.legs, self.q[..., 0:1], self.q[..., 2:3]], axis=-1)


def inverse_displacement(geom: Geometry, q: ArrayLike, check_legs: bool = True) -> InverseDisplacement:
    """Leg vectors and lengths of poses q (Eqs. 2, 5a with 4a, 4c); LegLengthError for a leg <= MIN_LEG."""
    q = validate_q(q)
    qf, lead = flat(q)
    n = len(qf)
    R, o, e, a = np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 3, 3))
    legs, delta, line, status = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 9)), np.empty(n, np.int64)
    batch.inverse_displacement(geom.packed, qf, R, o, e, a, legs, delta, line, status)
    if check_legs and np.any(status):
        raise LegLengthError(f"a platform joint coincides with its base joint (leg length <= {MIN_LEG:g} m)"
                             f"{first_bad(unflat(status != 0, lead))}")
    return InverseDisplacement(q=q, o=unflat(o, lead), R=unflat(R, lead), a=unflat(a, lead), e=unflat(e, lead),
                               legs=unflat(legs, lead), delta=unflat(delta, lead), line=unflat(line, lead))


def actuator_positions(geom: Geometry, q: ArrayLike) -> NDArray[np.float64]:
    """(r1, r2, r3, alpha, lambda) of poses q, shape (..., 5)."""
    return inverse_displacement(geom, q).actuators
