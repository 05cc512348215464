"""Forward displacement: every real assembly mode (beta, Yo, Zo) for actuators (r1, r2, r3, alpha, lambda).

Reduction (not in the paper, which leaves FK to SolidWorks): with alpha, lambda, r2 fixed, the UPU leg puts a2 on
the circle a2 = A2 + r2 (cos(theta) u + sin(theta) Z), u = Rz(alpha) Y, and o = a2 - e y(beta). The leg-1 and
leg-3 equations |a_i - A_i|^2 = r_i^2 are then  a_i(beta) + b_i(beta) cos(theta) + d_i(beta) sin(theta) = 0,
with a_i, b_i, d_i linear in (1, cos beta, sin beta). Eliminating (cos theta, sin theta) by Cramer's rule and
cos^2 + sin^2 = 1 leaves a trigonometric polynomial g(beta). Its degree is 3, not the 4 that a count of factors
suggests: the cos/sin(beta) parts of (b_i, d_i) are the same rotation of fixed vectors, so the e^{4i beta}
coefficient cancels identically (test_forward pins this). So there are at most 6 complex assembly modes.
Its coefficients come exactly from 8 samples; its roots from the Aberth iteration on z^3 g (z = e^{i beta});
each real root is polished by Newton on the original two equations and verified by an inverse-displacement round
trip (core.kernels.forward, one source for the single call, the batch and the tracking).

Every real mode is reported. Modes with |beta| >= 90 deg are real too (the platform flipped through the UPU's
serial singularity R1 || R4; alpha and lambda are still the motor angles, so q is well defined) and are flagged
`upright = False`; `solutions()` gives the upright ones (the pose domain of the rest of the core), and
`solutions(upright_only=False)` all of them. alpha = lambda = 0 with r1 = r3 is a continuum (self-motion).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .batching import broadcast_lead, flat, unflat
from .constants import (DEGREE, FK_OK, HALF_PI_DOMAIN, MAX_SOLUTIONS, ROUND_TRIP_TOL,  # noqa: F401
                        STATUS_CONTINUUM, STATUS_NONE, STATUS_OK, STATUSES)
from .errors import LegLengthError, PoseDomainError
from .geometry import Geometry
from .kernels import batch
from .kernels import forward as kernel
from .validation import as_array, first_bad


@dataclass(frozen=True)
class ForwardSolutions:
    """All real FK solutions for one or many actuator vectors (batch: leading axis N, padded to 6 per row)."""

    q: NDArray[np.float64]          # (..., 6, 5) solutions sorted by beta; rows beyond the modes are zeros
    valid: NDArray[np.bool_]        # (..., 6) which rows of q are upright solutions (|beta| < 90 deg)
    upright: NDArray[np.bool_]      # (..., 6) same as valid (kept for clarity beside `real`)
    real: NDArray[np.bool_]         # (..., 6) which rows are real assembly modes, upright or flipped
    count: NDArray[np.int64]        # (..., ) number of upright solutions
    status: NDArray[np.str_]        # (..., ) 'ok' (some real mode) | 'no_solution' | 'continuum'
    n_outside_domain: NDArray[np.int64]  # (..., ) real modes with |beta| >= 90 deg (flipped)

    def solutions(self, index: int | tuple = (), upright_only: bool = True) -> NDArray[np.float64]:
        """The (k, 5) solutions of one row (no index for a scalar call): upright ones, or every real mode."""
        return self.q[index][(self.upright if upright_only else self.real)[index]]


def validate_actuators(act: ArrayLike) -> NDArray[np.float64]:
    """(..., 5) float64 actuators (r1, r2, r3, alpha, lambda): finite, positive legs, |alpha| < 90 deg."""
    act = as_array(act, 5, "actuators (r1, r2, r3, alpha, lambda)")
    bad = ~np.all(act[..., 0:3] > 0.0, axis=-1)
    if np.any(bad):
        raise LegLengthError(f"leg lengths must be positive{first_bad(bad)}")
    bad = ~(np.abs(act[..., 3]) < HALF_PI_DOMAIN)
    if np.any(bad):
        raise PoseDomainError(f"|alpha| must be below 90 deg{first_bad(bad)}")
    return act


_FIRST = np.arange(MAX_SOLUTIONS + 1)[:, None] > np.arange(MAX_SOLUTIONS)   # _FIRST[c]: the first c rows
_FIRST.flags.writeable = False


def forward_displacement(geom: Geometry, actuators: ArrayLike) -> ForwardSolutions:
    """All real assembly modes for actuators (..., 5) = (r1, r2, r3, alpha, lambda) (m, m, m, rad, rad)."""
    act = np.asarray(actuators, dtype=np.float64)
    if act.shape == (5,) and kernel.actuators_valid(act):            # one vector: the checks in the kernel
        af, lead, n = act[None, :], (), 1
    else:
        af, lead = flat(validate_actuators(act))
        n = len(af)
    q, up = np.empty((n, MAX_SOLUTIONS, 5)), np.empty((n, MAX_SOLUTIONS), bool)
    count, status = np.empty(n, np.int64), np.empty(n, np.int64)
    if n == 1 and lead == ():                        # one call: no parallel loop, light packing
        code, c = kernel.assembly_modes(geom.packed, af[0], q[0], up[0])
        real = _FIRST[c]
        upright = real & up[0]
        nu = int(np.count_nonzero(upright))
        return ForwardSolutions(q=q[0], valid=upright, upright=upright, real=real, count=np.int64(nu),
                                status=np.str_(STATUSES[code]), n_outside_domain=np.int64(c - nu))
    batch.forward(geom.packed, af, q, up, count, status)
    real = np.arange(MAX_SOLUTIONS) < count[:, None]
    upright = real & up
    return ForwardSolutions(q=unflat(q, lead), valid=unflat(upright, lead), upright=unflat(upright, lead),
                            real=unflat(real, lead), count=upright.sum(-1).reshape(lead),
                            status=np.array(STATUSES)[status].reshape(lead),
                            n_outside_domain=(real & ~up).sum(-1).reshape(lead))


def eliminant_values(geom: Geometry, actuators: ArrayLike, betas: ArrayLike
                     ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """g(beta) and the scale of its terms, (..., m) each, for actuators (..., 5) at angles betas (m,)."""
    af, lead = flat(validate_actuators(actuators))
    b = np.ascontiguousarray(betas, dtype=np.float64)
    g, scale = np.empty((len(af), len(b))), np.empty((len(af), len(b)))
    batch.eliminant_samples(geom.packed, af, b, g, scale)
    return unflat(g, lead), unflat(scale, lead)


def pose_distance(geom: Geometry, qa: ArrayLike, qb: ArrayLike) -> NDArray[np.float64]:
    """Unit-free distance between poses: angles in rad, Yo and Zo divided by the platform radius e."""
    lead, (qa, qb) = broadcast_lead((np.asarray(qa, float), 1), (np.asarray(qb, float), 1))
    out = np.empty(int(np.prod(lead, dtype=np.int64)))
    batch.distances(geom.e, flat(qa)[0], flat(qb)[0], out)
    return out.reshape(lead)
