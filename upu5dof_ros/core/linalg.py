"""Small batch linear-algebra helpers: hat matrices (Eq. 13) and a solve that refuses singular systems."""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .batching import broadcast_lead, flat, unflat
from .constants import SINGULAR_RATIO
from .errors import SingularPoseError
from .kernels import batch
from .validation import first_bad


def hat(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """Skew-symmetric matrices (..., 3, 3) with hat(a) @ b = a x b (Eq. 13); one vector (3,) is built in one call
    (six indexed writes cost more than the matrix itself on a per-pose path)."""
    if v.shape == (3,):
        x, y, z = v.tolist()
        return np.array(((0.0, -z, y), (z, 0.0, -x), (-y, x, 0.0)))
    H = np.zeros(v.shape[:-1] + (3, 3))
    H[..., 0, 1], H[..., 0, 2] = -v[..., 2], v[..., 1]
    H[..., 1, 0], H[..., 1, 2] = v[..., 2], -v[..., 0]
    H[..., 2, 0], H[..., 2, 1] = -v[..., 1], v[..., 0]
    return H


def solve_batch(M: NDArray[np.float64], rhs: NDArray[np.float64], transpose: bool = False):
    """(x, det, Hadamard ratio) of M x = rhs (M^T x = rhs if transpose) for M (..., n, n), rhs (..., n), by the
    kernel linalg6.solve_square; x is 0 where the ratio is below SINGULAR_RATIO."""
    lead, (M, rhs) = broadcast_lead((np.asarray(M, float), 2), (np.asarray(rhs, float), 1))
    Mf, rf = flat(M, 2)[0], flat(rhs)[0]
    x, det, ratio = np.empty(rf.shape), np.empty(len(rf)), np.empty(len(rf))
    batch.solve(Mf, rf, bool(transpose), x, det, ratio)
    return unflat(x, lead), det.reshape(lead), ratio.reshape(lead)


def is_singular(M: NDArray[np.float64], transpose: bool = False) -> NDArray[np.bool_]:
    """True where the square matrices M (..., n, n) are numerically singular (Hadamard ratio test)."""
    return ~(solve_batch(M, np.zeros(M.shape[:-1]), transpose)[2] >= SINGULAR_RATIO)


def solve_checked(M: NDArray[np.float64], rhs: NDArray[np.float64], what: str, transpose: bool = False
                  ) -> NDArray[np.float64]:
    """x with M x = rhs (or M^T x = rhs); SingularPoseError (naming `what`) if M is singular."""
    x, _, ratio = solve_batch(M, rhs, transpose)
    bad = ~(ratio >= SINGULAR_RATIO)
    if np.any(bad):
        raise SingularPoseError(f"{what} needs J^-1 but J is singular at this pose (|det J| / prod(row norms) < "
                                f"{SINGULAR_RATIO:g}){first_bad(bad)}")
    return x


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
