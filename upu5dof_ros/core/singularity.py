"""Singularity measures: det J, a unit-free condition number, and the alpha = lambda = 0 singular slice.

Normalisation: J maps (v, omega) to (leg rates, angle rates, constraint residual). With the characteristic length
Lc = e (platform circumradius), J_nd = diag(1/Lc, 1/Lc, 1/Lc, 1, 1, 1/Lc) J diag(Lc, Lc, Lc, 1, 1, 1) is
dimensionless; each row of J_nd is then scaled to unit 2-norm (so the choice of actuator units drops out too) and
the condition number is sigma_max / sigma_min of the result. It is unchanged when every length is scaled by one
factor (for example metres -> millimetres), because Lc scales with the machine.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .batching import flat
from .geometry import Geometry
from .kernels import batch


def jacobian_determinant(J: NDArray[np.float64]) -> NDArray[np.float64]:
    """det J (..., ) in SI units (m^2 for this J)."""
    return np.linalg.det(J)


def normalized_jacobian(geom: Geometry, J: NDArray[np.float64]) -> NDArray[np.float64]:
    """Dimensionless, row-normalised J (see module docstring)."""
    Lc = geom.e
    row = np.array([1 / Lc, 1 / Lc, 1 / Lc, 1.0, 1.0, 1 / Lc])
    col = np.array([Lc, Lc, Lc, 1.0, 1.0, 1.0])
    Jn = J * row[:, None] * col[None, :]
    return Jn / np.linalg.norm(Jn, axis=-1, keepdims=True)


def condition_number(geom: Geometry, J: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit-free condition number (..., ) of J; inf where J is exactly singular (kernel: linalg6.condition_number;
    `normalized_jacobian` is the same scaling in matrix form, for the tests and for plots)."""
    Jf, lead = flat(np.asarray(J, dtype=np.float64), 2)
    out = np.empty(len(Jf))
    batch.condition(geom.e, Jf, out)
    return out.reshape(lead)


def on_symmetric_slice(q: NDArray[np.float64], tolerance: float = 1e-9) -> NDArray[np.bool_]:
    """True where alpha = lambda = 0 (within tolerance): J is singular on this whole slice (self-motion, errata)."""
    return (np.abs(q[..., 0]) <= tolerance) & (np.abs(q[..., 2]) <= tolerance)
