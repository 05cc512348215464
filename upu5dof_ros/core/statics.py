"""Statics: actuator efforts and constraint force (Eq. 12b), the paper's Tc, Tb (Eq. 12c), and the true rod-2 loads.

Efforts [Fa1, Fa2, Fa3, T_alpha, T_lambda, Fc] are what the legs exert ON the platform to balance an external
wrench (F, T) applied at o: J^T f + [F; T] = 0. Fc is the signed force along c on the line through Q.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .inverse import InverseDisplacement
from .jacobian import ConstraintLine
from .linalg import cross, solve_checked
from .validation import as_array


def actuator_efforts(J: NDArray[np.float64], wrench: ArrayLike) -> NDArray[np.float64]:
    """[Fa1, Fa2, Fa3, T_alpha, T_lambda, Fc] = -(J^T)^-1 [F; T] (Eq. 12b), N and N m."""
    w = as_array(wrench, 6, "wrench")
    return solve_checked(J, np.broadcast_to(-w, J.shape[:-1]), "statics", transpose=True)


def paper_constraint_torque(ik: InverseDisplacement, line: ConstraintLine, efforts: NDArray[np.float64]
                            ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Tc = -[(Q - a2) x Fc c + T_alpha R1] . delta2 and Tb = Fc r2 as printed in Eq. 12c (with its 'q' read as Q).

    These are the paper's quantities; neither is the rod's torsion or bending moment (see rod_loads).
    """
    Fc, Ta = efforts[..., 5], efforts[..., 3]
    moment = cross(line.Q - ik.a[..., 1, :], Fc[..., None] * line.c)
    moment[..., 2] += Ta
    Tc = -np.einsum("...j,...j->...", moment, ik.delta[..., 1, :])
    return Tc, Fc * ik.legs[..., 1]


@dataclass(frozen=True)
class RodLoads:
    """Loads carried by the UPU rod r2: torsion about delta2 and bending moments (vectors and magnitudes) at a2, A2."""

    force: NDArray[np.float64]            # (..., 3) force the UPU leg exerts on the platform
    moment_o: NDArray[np.float64]         # (..., 3) its moment about o
    torsion: NDArray[np.float64]          # (..., ) moment about the rod axis (same at every section)
    bending_platform: NDArray[np.float64]  # (..., 3) bending-moment vector at a2
    bending_base: NDArray[np.float64]      # (..., 3) bending-moment vector at A2

    @property
    def bending_platform_norm(self) -> NDArray[np.float64]:
        return np.linalg.norm(self.bending_platform, axis=-1)

    @property
    def bending_base_norm(self) -> NDArray[np.float64]:
        return np.linalg.norm(self.bending_base, axis=-1)


def rod_loads(J: NDArray[np.float64], efforts: NDArray[np.float64], ik: InverseDisplacement,
              base_joint_2: NDArray[np.float64]) -> RodLoads:
    """Wrench of the UPU leg w2 = Fa2 J2 + T_alpha J4 + T_lambda J5 + Fc J6 (rows of Eq. 12a) and its rod loads."""
    k = [1, 3, 4, 5]
    w2 = np.einsum("...k,...kj->...j", efforts[..., k], J[..., k, :])
    F, Mo = w2[..., 0:3], w2[..., 3:6]
    d2 = ik.delta[..., 1, :]

    def moment_at(p: NDArray[np.float64]) -> NDArray[np.float64]:
        return Mo + cross(ik.o - p, F)

    def bending(M: NDArray[np.float64]) -> NDArray[np.float64]:
        return M - np.einsum("...j,...j->...", M, d2)[..., None] * d2

    Ma2 = moment_at(ik.a[..., 1, :])
    return RodLoads(force=F, moment_o=Mo, torsion=np.einsum("...j,...j->...", Ma2, d2),
                    bending_platform=bending(Ma2), bending_base=bending(moment_at(base_joint_2)))
