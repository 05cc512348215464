"""Reshape between the core's (..., k) arrays and the kernels' C-contiguous (N, k) arrays."""
from __future__ import annotations

from typing import Tuple

import numpy as np
from numpy.typing import NDArray


def flat(x: NDArray[np.float64], trailing: int = 1) -> Tuple[NDArray[np.float64], Tuple[int, ...]]:
    """(x as a C-contiguous float64 array with one leading axis, the original leading shape).

    `trailing` is how many trailing axes belong to one pose (1 for vectors, 2 for matrices).
    """
    lead = x.shape[:x.ndim - trailing]
    return np.ascontiguousarray(x, dtype=np.float64).reshape((-1,) + x.shape[x.ndim - trailing:]), lead


def unflat(x: NDArray, lead: Tuple[int, ...]) -> NDArray:
    """Undo `flat`: (N, ...) -> lead + (...)."""
    return x.reshape(lead + x.shape[1:])


def broadcast_lead(*arrays_and_trailing) -> Tuple[Tuple[int, ...], list]:
    """Broadcast the leading shapes of (array, trailing) pairs: (common lead shape, arrays broadcast to it)."""
    leads = [a.shape[:a.ndim - t] for a, t in arrays_and_trailing]
    lead = np.broadcast_shapes(*leads)
    return lead, [np.broadcast_to(a, lead + a.shape[a.ndim - t:]) for a, t in arrays_and_trailing]
