"""Input checks shared by the core functions: shapes and finiteness, with messages that name the offending row."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import rotations
from .errors import InputShapeError, NonFiniteInputError


def as_array(x: ArrayLike, last: int, name: str) -> NDArray[np.float64]:
    """Return x as float64 with trailing dimension `last`, refusing NaN/Inf."""
    a = np.asarray(x, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != last:
        raise InputShapeError(f"{name} must have {last} values in its last axis, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise NonFiniteInputError(f"{name} contains NaN or Inf{_where(~np.isfinite(a).all(axis=-1))}")
    return a


def _where(bad: NDArray[np.bool_]) -> str:
    """' (first at index k)' for batch inputs, '' for a single one."""
    if bad.ndim == 0:
        return ""
    idx = np.argwhere(bad)[0]
    return f" (first at index {tuple(int(i) for i in idx) if len(idx) > 1 else int(idx[0])})"


def first_bad(bad: NDArray[np.bool_]) -> str:
    """Public form of the index suffix used in error messages."""
    return _where(bad)


def one_vector(x: ArrayLike, n: int, name: str) -> NDArray[np.float64]:
    """One vector of n floats (finiteness is the kernel's check; shape errors are those of as_array)."""
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (n,):
        a = as_array(a, n, name)                      # raises the batch path's error for a wrong last axis
        raise InputShapeError(f"{name}: one vector of {n} values expected here, got shape {a.shape}; use the core "
                              f"functions for batches")
    return a


def unit_quaternion(quaternion: ArrayLike) -> NDArray[np.float64]:
    """One quaternion xyzw (4,) normalised, or InputShapeError (rotations.NotUnitError) unless it is unit by THE unit
    rule, rotations.is_unit (the nodes' rule: a command is never silently changed)."""
    quat = as_array(quaternion, 4, "quaternion (x, y, z, w)")
    if quat.shape != (4,):
        raise rotations.NotUnitError(rotations.not_unit_reason("quaternion (x, y, z, w)", "quaternion",
                                                               float(np.linalg.norm(quat))))
    return rotations.unit_quaternion(quat)
