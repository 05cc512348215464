"""The mass model of the seven bodies (platform, and per leg a lower and an upper body), and the split of the
dynamic efforts. Conventions (docs/dynamics.md): each leg body is axisymmetric about its leg axis; the SPS
legs do not spin about their axis (their axial inertia plays no part); the UPU leg turns with its joints
(omega = alpha_dot Z + theta_dot c), so its axial inertia counts. All masses zero is statics exactly.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Tuple

import numpy as np
from numpy.typing import NDArray

from .constants import INERTIA_TOLERANCE
from .errors import MassModelError
from .kernels import layout


#: The parameter (msg_config, ROS) of each MassModel field: the names in error messages and in config.mass_model.
PARAMETER_OF = {"gravity": "dynamics.gravity", "platform_mass": "dynamics.platform.mass",
                "platform_com": "dynamics.platform.com", "platform_inertia": "dynamics.platform.inertia",
                "lower_mass": "dynamics.legs.lower_mass", "lower_com": "dynamics.legs.lower_com",
                "lower_inertia": "dynamics.legs.lower_inertia", "upper_mass": "dynamics.legs.upper_mass",
                "upper_com": "dynamics.legs.upper_com", "upper_inertia": "dynamics.legs.upper_inertia"}
_SIZES = {"gravity": 3, "platform_com": 3, "platform_inertia": 6, "lower_inertia": 2, "upper_inertia": 2}
_NONNEGATIVE = ("platform_mass", "lower_mass", "upper_mass", "lower_inertia", "upper_inertia")


def _checked(field: str, value):
    """The field's value as floats (a tuple for vectors); MassModelError naming the parameter when invalid."""
    name, n = PARAMETER_OF[field], _SIZES.get(field)
    try:
        out = tuple(float(v) for v in value) if n else (float(value),)
    except (TypeError, ValueError):
        raise MassModelError(f"{name} must be {n or 1} number(s), got {value!r}") from None
    if n and len(out) != n or not all(np.isfinite(out)):
        raise MassModelError(f"{name} must be {n or 1} finite number(s), got {value!r}")
    if field in _NONNEGATIVE and min(out) < 0.0:
        raise MassModelError(f"{name} must be >= 0, got {value!r}")
    return out if n else out[0]


@dataclass(frozen=True)
class MassModel:
    """Masses (kg), centres of mass (m) and inertias (kg m^2) of the platform and of each leg's two bodies (the
    same for the three legs), and gravity (m/s^2, base frame)."""

    gravity: Tuple[float, float, float] = (0.0, 0.0, -9.81)
    platform_mass: float = 0.0
    platform_com: Tuple[float, float, float] = (0.0, 0.0, 0.0)      # platform frame, from o
    platform_inertia: Tuple[float, ...] = (0.0,) * 6                 # about the CoM: Ixx Iyy Izz Ixy Ixz Iyz
    lower_mass: float = 0.0                                          # the cylinder, hinged at A_i
    lower_com: float = 0.0                                           # from A_i along the leg
    lower_inertia: Tuple[float, float] = (0.0, 0.0)                  # about its CoM: transverse, axial
    upper_mass: float = 0.0                                          # the rod, hinged at a_i
    upper_com: float = 0.0                                           # from a_i towards A_i
    upper_inertia: Tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        for name in PARAMETER_OF:
            object.__setattr__(self, name, _checked(name, getattr(self, name)))
        I = self.platform_tensor
        scale = max(float(np.abs(I).max()), 1e-300)
        eig = np.linalg.eigvalsh(I)
        if eig[0] < -INERTIA_TOLERANCE * scale or any(
                eig[k] > eig[(k + 1) % 3] + eig[(k + 2) % 3] + INERTIA_TOLERANCE * scale for k in range(3)):
            raise MassModelError(f"{PARAMETER_OF['platform_inertia']} {list(self.platform_inertia)} is not a rigid "
                                f"body's inertia (principal moments {eig.tolist()} must be >= 0 and obey the triangle "
                                f"inequality)")

    @property
    def platform_tensor(self) -> NDArray[np.float64]:
        """The platform's 3x3 inertia about its CoM, platform axes."""
        xx, yy, zz, xy, xz, yz = self.platform_inertia
        return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])

    @property
    def is_static(self) -> bool:
        """True when every mass is zero: the efforts are the static ones (Eq. 12b) exactly."""
        return self.platform_mass == 0.0 and self.lower_mass == 0.0 and self.upper_mass == 0.0

    def summary(self) -> str:
        """One line for logs: the masses, or that the efforts are static."""
        if self.is_static:
            return "no masses (static efforts, Eq. 12b)"
        return (f"masses: platform {self.platform_mass:g} kg, each leg {self.lower_mass:g} + {self.upper_mass:g} kg; "
                f"gravity {list(self.gravity)} m/s^2")

    @cached_property
    def packed(self) -> NDArray[np.float64]:
        """The flat layout D_* of core.kernels.layout."""
        D = np.zeros(layout.D_SIZE)
        D[layout.D_GRAVITY:layout.D_GRAVITY + 3] = self.gravity
        D[layout.D_P_MASS] = self.platform_mass
        D[layout.D_P_COM:layout.D_P_COM + 3] = self.platform_com
        D[layout.D_P_INERTIA:layout.D_P_INERTIA + 6] = self.platform_inertia
        D[layout.D_L_MASS], D[layout.D_L_COM], (D[layout.D_L_IT], D[layout.D_L_IA]) = (self.lower_mass, self.lower_com,
                                                                                        self.lower_inertia)
        D[layout.D_U_MASS], D[layout.D_U_COM], (D[layout.D_U_IT], D[layout.D_U_IA]) = (self.upper_mass, self.upper_com,
                                                                                        self.upper_inertia)
        D[layout.D_ON] = 0.0 if self.is_static else 1.0
        D.setflags(write=False)
        return D


#: No masses: statics.
STATICS = MassModel()


@dataclass(frozen=True)
class DynamicEfforts:
    """[Fa1 Fa2 Fa3 T_alpha T_lambda Fc] on the platform (N, N m), (..., 6): total = static + gravity + inertial.
    static balances the external wrench (Eq. 12b), gravity carries the bodies' weight, inertial accelerates them."""

    total: NDArray[np.float64]
    static: NDArray[np.float64]
    gravity: NDArray[np.float64]
    inertial: NDArray[np.float64]

    def copy(self) -> "DynamicEfforts":
        """The same parts as arrays of their own (not views of a chain buffer)."""
        return DynamicEfforts(np.array(self.total), np.array(self.static), np.array(self.gravity),
                              np.array(self.inertial))

    def as_dict(self) -> dict:
        """The JSON form of the CLI's `dynamics` block (efforts without Fc, and Fc as constraint_force)."""
        return {"efforts": self.total[..., :5].tolist(), "static": self.static[..., :5].tolist(),
                "gravity": self.gravity[..., :5].tolist(), "inertial": self.inertial[..., :5].tolist(),
                "constraint_force": {"total": self.total[..., 5].tolist(), "static": self.static[..., 5].tolist(),
                                     "gravity": self.gravity[..., 5].tolist(),
                                     "inertial": self.inertial[..., 5].tolist()}}
