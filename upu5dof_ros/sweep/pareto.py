"""The non-dominated (Pareto) set: design a dominates b when a is no worse in every objective and better in one."""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray


def non_dominated(F: NDArray[np.float64], chunk: int = 512) -> NDArray[np.bool_]:
    """Mask of the rows of F (n, k), every objective minimised, that no other row dominates (equal rows do not
    dominate each other: both stay). O(n^2 k), in chunks of `chunk` rows."""
    F = np.asarray(F, dtype=float)
    n = len(F)
    keep = np.ones(n, dtype=bool)
    if n == 0 or F.shape[1] == 0:
        return keep
    for start in range(0, n, chunk):
        block = F[start:start + chunk]                                   # (b, k): is row i dominated by any j?
        no_worse = np.all(F[None, :, :] <= block[:, None, :], axis=2)    # (b, n): F[j] <= F[i] everywhere
        better = np.any(F[None, :, :] < block[:, None, :], axis=2)       # (b, n): and < somewhere
        keep[start:start + chunk] = ~np.any(no_worse & better, axis=1)
    return keep
