"""Inverse and forward acceleration (Eq. 17) with V^T H V from the vector forms (the Hessian layers h1..h6 of Eqs.
14b, 15b, 15c, 16b-16g as arrays are the tests' oracles, test/reference_model.py).

a_in = J A + V^T H V = [a_r1, a_r2, a_r3, alpha_ddot, lambda_ddot, 0]. The acceleration functions take the bias
b = V^T H V from `velocity_bias_direct` (the six numbers from the vector forms, without building H: the kernel every
fast path uses). The matrix-form derivation (the H layers, with the corrected J_d of Eq. 16d: entry (2,3) of the
3x3 is -c_a, not -1) is test/reference_model.py's, and the tests hold the kernel to it.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .geometry import Geometry
from .inverse import InverseDisplacement
from .batching import broadcast_lead, flat, unflat
from .jacobian import ConstraintLine
from .kernels import batch
from .linalg import solve_checked
from .validation import as_array


def velocity_bias_direct(geom: Geometry, ik: InverseDisplacement, line: ConstraintLine, V: ArrayLike
                         ) -> NDArray[np.float64]:
    """V^T H V (..., 6) from the vector forms, without H (kernel: equations.velocity_bias, Eqs. 14b, 15a, 15c, 16a).

    Legs: delta.(w x (w x e)) + (|v_a|^2 - (delta.v_a)^2) / r with v_a = v + w x e (Eq. 14b's content);
    angles: (M w) . (N w) (Eqs. 15a, 15c); constraint: c_dot.v + (d_dot x c + d x c_dot).w (Eq. 16a).
    """
    V = as_array(V, 6, "twist")
    cline = np.concatenate(np.broadcast_arrays(line.c, line.Q, line.d), axis=-1)
    lead, (q, e, delta, legs, cline, V) = broadcast_lead((ik.q, 1), (ik.e, 2), (ik.delta, 2), (ik.legs, 1),
                                                         (cline, 1), (V, 1))
    out = np.empty(flat(V)[0].shape)
    batch.bias(geom.packed, flat(q)[0], flat(e, 2)[0], flat(delta, 2)[0], flat(legs)[0], flat(cline)[0],
               flat(V)[0], out)
    return unflat(out, lead)


def forward_acceleration(J: NDArray[np.float64], bias: NDArray[np.float64], actuator_accels: ArrayLike
                         ) -> NDArray[np.float64]:
    """A = J^-1 (a_in - V^T H V) (Eq. 17) with a_in = [a_r1, a_r2, a_r3, alpha_ddot, lambda_ddot, 0]."""
    acc = as_array(actuator_accels, 5, "actuator accelerations")
    a_in = np.concatenate([acc, np.zeros(acc.shape[:-1] + (1,))], axis=-1)
    return solve_checked(J, a_in - bias, "forward acceleration")


