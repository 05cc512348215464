"""Small batch linear-algebra helpers: hat matrices (Eq. 13) and a solve that refuses singular systems."""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .errors import SingularPoseError
from .validation import first_bad

#: A square system whose Hadamard ratio |det M| / prod(row norms) is below this is treated as singular.
#: (The ratio is 1 for orthogonal rows and 0 for singular M; it is invariant to scaling the rows, e.g. units.)
SINGULAR_RATIO = 1e-12


def hat(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Skew-symmetric matrices (..., 3, 3) with hat(a) @ b = a x b (Eq. 13)."""
    H = np.zeros(v.shape[:-1] + (3, 3))
    H[..., 0, 1], H[..., 0, 2] = -v[..., 2], v[..., 1]
    H[..., 1, 0], H[..., 1, 2] = v[..., 2], -v[..., 0]
    H[..., 2, 0], H[..., 2, 1] = -v[..., 1], v[..., 0]
    return H


def hadamard_ratio(M: NDArray[np.float64]) -> NDArray[np.float64]:
    """|det M| / prod of the row 2-norms (...,): in [0, 1], a cheap (LU, no SVD) measure of distance to singular."""
    norms = np.prod(np.linalg.norm(M, axis=-1), axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(norms > 0, np.abs(np.linalg.det(M)) / np.where(norms > 0, norms, 1.0), 0.0)


def is_singular(M: NDArray[np.float64]) -> NDArray[np.bool_]:
    """True where the square matrices M (..., n, n) are numerically singular (Hadamard ratio test)."""
    return hadamard_ratio(M) < SINGULAR_RATIO


def solve_checked(M: NDArray[np.float64], rhs: NDArray[np.float64], what: str) -> NDArray[np.float64]:
    """x with M x = rhs for M (..., n, n), rhs (..., n); SingularPoseError (naming `what`) if M is singular."""
    bad = is_singular(M)
    if np.any(bad):
        raise SingularPoseError(f"{what} needs J^-1 but J is singular at this pose (|det J| / prod(row norms) < "
                                f"{SINGULAR_RATIO:g}){first_bad(bad)}")
    return np.linalg.solve(M, rhs[..., None])[..., 0]


def cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """a x b over the last axis (numpy's np.cross costs ~40 us per call on 3-vectors; this ~5 us)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def vector(*components) -> NDArray[np.float64]:
    """Stack scalars/arrays (broadcast) along a new last axis, cheaper than np.stack for a few components."""
    shape = np.broadcast_shapes(*(np.shape(c) for c in components))
    out = np.empty(shape + (len(components),))
    for k, c in enumerate(components):
        out[..., k] = c
    return out


def matrix(rows) -> NDArray[np.float64]:
    """A (..., m, n) array from m rows of n scalars/arrays (broadcast)."""
    shape = np.broadcast_shapes(*(np.shape(c) for row in rows for c in row))
    out = np.empty(shape + (len(rows), len(rows[0])))
    for i, row in enumerate(rows):
        for j, c in enumerate(row):
            out[..., i, j] = c
    return out
