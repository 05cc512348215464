"""Inverse displacement (Eqs. 2, 3, 5a): a_i = R a_i^m + o, r_i = |a_i - A_i|, delta_i, e_i, from the vector forms.

The printed scalar expansions 5b, 5c and 6 contain typos (see errata); they are not used.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .errors import LegLengthError
from .geometry import Geometry
from .pose import position_from_q, rotation_matrix, validate_q
from .validation import first_bad

#: Legs shorter than this (m) are degenerate: delta_i = (a_i - A_i)/r_i is undefined.
MIN_LEG = 1e-9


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

    @property
    def actuators(self) -> NDArray[np.float64]:
        """(r1, r2, r3, alpha, lambda), shape (..., 5)."""
        return np.concatenate([self.legs, self.q[..., 0:1], self.q[..., 2:3]], axis=-1)


def inverse_displacement(geom: Geometry, q: ArrayLike) -> InverseDisplacement:
    """Leg vectors and lengths of poses q (Eqs. 2, 5a with 4a, 4c)."""
    q = validate_q(q)
    o = position_from_q(geom, q)
    R = rotation_matrix(q[..., 0], q[..., 1], q[..., 2])
    e = np.einsum("...jk,ik->...ij", R, geom.platform_joints)
    a = e + o[..., None, :]
    leg = a - geom.base_joints
    r = np.linalg.norm(leg, axis=-1)
    bad = r <= MIN_LEG
    if np.any(bad):
        raise LegLengthError(f"a platform joint coincides with its base joint (leg length <= {MIN_LEG:g} m)"
                             f"{first_bad(bad.any(axis=-1))}")
    return InverseDisplacement(q=q, o=o, R=R, a=a, e=e, legs=r, delta=leg / r[..., None])


def actuator_positions(geom: Geometry, q: ArrayLike) -> NDArray[np.float64]:
    """(r1, r2, r3, alpha, lambda) of poses q, shape (..., 5)."""
    return inverse_displacement(geom, q).actuators
