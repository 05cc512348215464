"""The calibrated machine's velocities: the chain's Jacobian of the measured frame, the actuator Jacobian
(readings' rates -> the measured frame's twist; the passive rates from the two SPS closures by the implicit
function theorem), and what a tracking node publishes (measured_motion). Positions are in kernels.calibrated.
"""
from __future__ import annotations

import numpy as np

from ..constants import CAL_SINGULAR
from .calibrated import chain, frame_pose, joints_from, leg_rate_row, nominal_passive, track_mode_into
from .jit import A1, A2, BOOL, RO1, kernel, warm_with
from .layout import (CAL_ALPHA, CAL_LAMBDA, CAL_R2, CAL_THETA2, CAL_THETA3, MEASURED_NO_MODE, MEASURED_OK,
                     MEASURED_SINGULAR)


@kernel
def frame_jacobian(cal, W, P, pos, e, J):
    """The chain's Jacobian (6x5) of the measured frame: rows 0:3 the velocity of its origin pos, rows 3:6 its
    angular velocity times the length e (unit-free Gauss-Newton), per unit rate of each chain joint."""
    for i in range(5):
        if i == CAL_R2:
            for a in range(3):
                J[a, i], J[3 + a, i] = W[i, a], 0.0
        else:
            d0, d1, d2 = pos[0] - P[i, 0], pos[1] - P[i, 1], pos[2] - P[i, 2]
            J[0, i] = W[i, 1] * d2 - W[i, 2] * d1
            J[1, i] = W[i, 2] * d0 - W[i, 0] * d2
            J[2, i] = W[i, 0] * d1 - W[i, 1] * d0
            for a in range(3):
                J[3 + a, i] = e * W[i, a]


@warm_with((RO1, A1, A1, A2))
@kernel
def actuator_jacobian(cal, act, theta, J):
    """J (6x5): the measured frame's twist (velocity of its origin, angular velocity; base frame) per unit rate of
    each reading (r1, r2, r3, alpha, lambda) at the mode with passive angles theta; the passive rates follow from
    the two closures (implicit function theorem). Returns the closure's determinant ratio (0: singular)."""
    j, RG, tG, W, P = np.empty(5), np.empty((3, 3)), np.empty(3), np.empty((5, 3)), np.empty((5, 3))
    joints_from(cal, act, theta[0], theta[1], j)
    chain(cal, j, RG, tG, W, P)
    pos, RT = np.empty(3), np.empty((3, 3))
    frame_pose(cal, RG, tG, pos, RT)
    x, u, row0, row1 = np.empty(3), np.empty(3), np.empty(5), np.empty(5)
    leg_rate_row(cal, RG, tG, W, P, 0, x, u, row0)
    leg_rate_row(cal, RG, tG, W, P, 1, x, u, row1)
    return closure_jacobian(cal, W, P, pos, row0, row1, J)


@kernel
def closure_jacobian(cal, W, P, pos, row0, row1, J):
    """actuator_jacobian at a chain state already evaluated: the joints' axes W and points P, the measured frame's
    origin pos and the two legs' rate rows (leg_rate_row). Returns the closure's determinant ratio (0: singular,
    J not written)."""
    S = np.empty((6, 5))
    frame_jacobian(cal, W, P, pos, 1.0, S)
    a, b, c, d = row0[CAL_THETA2], row0[CAL_THETA3], row1[CAL_THETA2], row1[CAL_THETA3]
    det = a * d - b * c
    scale = abs(a * d) + abs(b * c)
    if not abs(det) > CAL_SINGULAR * (scale + 1e-300):
        return 0.0
    # chain joint rates per reading rate: column k of D (5x5), readings r1 r2 r3 alpha lambda
    D = np.zeros((5, 5))
    D[CAL_ALPHA, 3], D[CAL_R2, 1], D[CAL_LAMBDA, 4] = 1.0, 1.0, 1.0
    for k in range(5):
        # closure rows: row_k . jdot (active part) + Fth thetadot = rdot_k
        f0 = (1.0 if k == 0 else 0.0) - (row0[CAL_ALPHA] * D[CAL_ALPHA, k] + row0[CAL_R2] * D[CAL_R2, k]
                                        + row0[CAL_LAMBDA] * D[CAL_LAMBDA, k])
        f1 = (1.0 if k == 2 else 0.0) - (row1[CAL_ALPHA] * D[CAL_ALPHA, k] + row1[CAL_R2] * D[CAL_R2, k]
                                        + row1[CAL_LAMBDA] * D[CAL_LAMBDA, k])
        D[CAL_THETA2, k] = (d * f0 - b * f1) / det
        D[CAL_THETA3, k] = (-c * f0 + a * f1) / det
    for r in range(6):
        for k in range(5):
            s = 0.0
            for i in range(5):
                s += S[r, i] * D[i, k]
            J[r, k] = s
    return abs(det) / scale


@warm_with((RO1, RO1, A1, A1, A1, BOOL, A1, A1))
@kernel
def measured_motion(G, cal, act, q, rates, has_rates, row, twist):
    """What a tracking node publishes on the calibrated machine: the calibrated mode reached by Newton from the
    nominal mode q of the same readings (its passive angles), into row (CF_*), and with rates its twist J rates
    into twist (6,), J from the solve's own chain state (closure_jacobian). Returns MEASURED_OK, MEASURED_NO_MODE
    when Newton did not converge, MEASURED_SINGULAR when the closure is singular (kernels.layout)."""
    theta = np.empty(2)
    theta[0], theta[1] = nominal_passive(G, q)
    j, RG, tG, W, P = np.empty(5), np.empty((3, 3)), np.empty(3), np.empty((5, 3)), np.empty((5, 3))
    if not track_mode_into(cal, act, theta, row, j, RG, tG, W, P):
        return MEASURED_NO_MODE
    if has_rates:
        pos, RT = np.empty(3), np.empty((3, 3))
        frame_pose(cal, RG, tG, pos, RT)
        x, u, row0, row1 = np.empty(3), np.empty(3), np.empty(5), np.empty(5)
        leg_rate_row(cal, RG, tG, W, P, 0, x, u, row0)
        leg_rate_row(cal, RG, tG, W, P, 1, x, u, row1)
        J = np.empty((6, 5))
        if closure_jacobian(cal, W, P, pos, row0, row1, J) == 0.0:
            return MEASURED_SINGULAR
        for a in range(6):
            s = 0.0
            for k in range(5):
                s += J[a, k] * rates[k]
            twist[a] = s
    return MEASURED_OK
