"""One-call chains for one pose (what a node does per message), built from `equations` and `linalg6`.

A chain returns one flat float64 buffer; the offsets below are its layout, read by core.solve (one source for
both sides). The batch loops over the same per-pose functions are in `batch`.
"""
from __future__ import annotations

import math

import numpy as np

from ..constants import HALF_PI_DOMAIN, MAX_SOLUTIONS, SINGULAR_RATIO
from .equations import (G_E, G_e, jacobian_rows, pose_terms, q_from_position_quaternion, quaternion_from_q,
                        velocity_bias)
from .dynamics import D_ON, D_SIZE, dynamic_efforts
from .forward import track_modes
from .jit import kernel
from .linalg6 import condition_number, solve_square

# Layout of the inverse-chain input: q 0:5 (or a position and a quaternion with IN_FROM_POSE), V, A, W, flags,
# tolerances, the limits (leg_min, leg_max, alpha, beta, lambda [min, max]: Limits.packed) and the mass model
# (MassModel.packed, laid out by kernels.dynamics; all zero = statics).
IN_Q, IN_V, IN_A, IN_W, IN_PROJECT, IN_ACCEL_GIVEN, IN_TWIST_TOL, IN_ACCEL_TOL = 0, 5, 11, 17, 23, 24, 25, 26
IN_POS, IN_QUAT, IN_FROM_POSE, IN_POSE_TOL, IN_LIMITS, IN_CHECK_LIMITS, IN_MASS = 27, 30, 34, 35, 36, 44, 45
IN_SIZE = IN_MASS + D_SIZE
# Outputs. STATUS: CHAIN_* below; the input checks come first, in the order of the inputs.
(X_STATUS, X_TWIST_RES, X_ACCEL_RES, X_TWIST_PROJECTED, X_ACCEL_PROJECTED, X_DET, X_RATIO, X_COND) = range(8)
X_R, X_O, X_E, X_A, X_LEGS, X_DELTA, X_LINE = 8, 17, 20, 29, 38, 41, 50
X_J, X_V, X_ACC, X_RATES, X_AIN, X_EFF, X_ACT, X_CWRENCH = 59, 95, 101, 107, 112, 118, 124, 129
X_Q, X_POSE_RES, X_POSE_PROJECTED, X_INSIDE = 135, 140, 141, 142
# X_EFF is the total; its parts: static (Eq. 12b, the external wrench), gravity and inertial (kernels.dynamics).
X_STATIC, X_GRAVITY, X_INERTIAL, X_SIZE = 143, 149, 155, 161
CHAIN_OK, CHAIN_LEG, CHAIN_TWIST, CHAIN_ACCEL = 0, 1, 2, 3
CHAIN_NONFINITE_Q, CHAIN_DOMAIN, CHAIN_NONFINITE_V, CHAIN_NONFINITE_A, CHAIN_NONFINITE_W = 4, 5, 6, 7, 8
CHAIN_NONFINITE_POS, CHAIN_NONFINITE_QUAT, CHAIN_POSE, CHAIN_NONFINITE_RESULT = 9, 10, 11, 12


@kernel
def inside_limits(L, q, legs):
    """True when legs (3,) and the angles of q are within the packed limits L (Limits.packed)."""
    for i in range(3):
        if not (L[0] <= legs[i] <= L[1]):
            return False
    return L[2] <= q[0] <= L[3] and L[4] <= q[1] <= L[5] and L[6] <= q[2] <= L[7]


@kernel
def _finite(x, lo, hi):
    for i in range(lo, hi):
        if not math.isfinite(x[i]):
            return False
    return True


@kernel
def _inverse_acceleration(J, bias, A, ain):
    """a_in = J A + V^T H V (Eq. 17)."""
    for i in range(6):
        s = bias[i]
        for j in range(6):
            s += J[i, j] * A[j]
        ain[i] = s


@kernel
def inverse_chain(G, inp):
    """IK, J, constraint policy on the twist and acceleration, actuator rates and accelerations (Eqs. 12a, 17),
    efforts (Eq. 12b; with a mass model, plus gravity and inertia) and the condition number for one pose: the flat
    buffer laid out above."""
    out = np.zeros(X_SIZE)
    project = inp[IN_PROJECT] != 0.0
    q = out[X_Q:X_Q + 5]
    if inp[IN_FROM_POSE] != 0.0:                      # a position and a unit quaternion: Z-X-Y decomposition
        if not _finite(inp, IN_POS, IN_POS + 3):
            out[X_STATUS] = CHAIN_NONFINITE_POS
            return out
        if not _finite(inp, IN_QUAT, IN_QUAT + 4):
            out[X_STATUS] = CHAIN_NONFINITE_QUAT
            return out
        q[0], q[1], q[2], q[3], q[4], res = q_from_position_quaternion(
            G[G_E], inp[IN_POS], inp[IN_POS + 1], inp[IN_POS + 2], inp[IN_QUAT], inp[IN_QUAT + 1],
            inp[IN_QUAT + 2], inp[IN_QUAT + 3])
        out[X_POSE_RES] = res
        if abs(res) > inp[IN_POSE_TOL]:              # off the constraint: Xo is recomputed, or rejected
            if not project:
                out[X_STATUS] = CHAIN_POSE
                return out
            out[X_POSE_PROJECTED] = 1.0
    else:
        for j in range(5):
            q[j] = inp[IN_Q + j]
    for code, lo, hi in ((CHAIN_NONFINITE_Q, X_Q, X_Q + 5), (CHAIN_NONFINITE_V, IN_V, IN_V + 6),
                         (CHAIN_NONFINITE_A, IN_A, IN_A + 6), (CHAIN_NONFINITE_W, IN_W, IN_W + 6)):
        if not _finite(out if code == CHAIN_NONFINITE_Q else inp, lo, hi):
            out[X_STATUS] = code
            return out
        if code == CHAIN_NONFINITE_Q and not (abs(q[0]) < HALF_PI_DOMAIN and abs(q[1]) < HALF_PI_DOMAIN):
            out[X_STATUS] = CHAIN_DOMAIN
            return out
    R, o, e, a = np.empty((3, 3)), np.empty(3), np.empty((3, 3)), np.empty((3, 3))
    legs, delta, line, J = np.empty(3), np.empty((3, 3)), np.empty(9), np.empty((6, 6))
    if pose_terms(G, q, R, o, e, a, legs, delta, line) != 0:
        out[X_STATUS] = CHAIN_LEG
        return out
    jacobian_rows(q, e, delta, line, J)
    V = inp[IN_V:IN_V + 6].copy()
    A = inp[IN_A:IN_A + 6].copy()
    res = 0.0
    for j in range(6):
        res += J[5, j] * V[j]
    out[X_TWIST_RES] = res
    if abs(res) > inp[IN_TWIST_TOL]:
        if not project:
            out[X_STATUS] = CHAIN_TWIST
            return out
        V[0] -= res / J[5, 0]                        # keep omega, v_y, v_z; recompute v_x (rate form of Xo)
        out[X_TWIST_PROJECTED] = 1.0
    bias, ain = np.empty(6), np.empty(6)
    velocity_bias(G, q, e, delta, legs, line, V, bias)
    _inverse_acceleration(J, bias, A, ain)
    out[X_ACCEL_RES] = ain[5]
    given = inp[IN_ACCEL_GIVEN] != 0.0
    if not given or abs(ain[5]) > inp[IN_ACCEL_TOL]:
        if given and not project:
            out[X_STATUS] = CHAIN_ACCEL
            return out
        A[0] -= ain[5] / J[5, 0]                     # keep epsilon, a_y, a_z; recompute a_x
        out[X_ACCEL_PROJECTED] = 1.0 if given else 0.0
        _inverse_acceleration(J, bias, A, ain)
    rhs, f = np.empty(6), np.empty(6)
    for i in range(6):
        rhs[i] = -inp[IN_W + i]
    det, ratio = solve_square(J, rhs, f, True)        # J^T f + [F; T] = 0 (Eq. 12b)
    out[X_DET], out[X_RATIO] = det, ratio
    for i in range(6):
        out[X_STATIC + i] = f[i]
    if inp[IN_MASS + D_ON] != 0.0:                    # inverse dynamics: f = static + gravity + inertial
        fi, fg = out[X_INERTIAL:X_INERTIAL + 6], out[X_GRAVITY:X_GRAVITY + 6]
        alpha_rate = J[3, 3] * V[3] + J[3, 4] * V[4] + J[3, 5] * V[5]
        dynamic_efforts(inp[IN_MASS:IN_MASS + D_SIZE], R, e, delta, legs, J, V, A, alpha_rate, ain[3], fi, fg)
        for i in range(6):
            f[i] += fg[i] + fi[i]
    out[X_COND] = condition_number(G[G_e], J)
    for i in range(3):
        for k in range(3):
            out[X_R + 3 * i + k] = R[i, k]
            out[X_E + 3 * i + k] = e[i, k]
            out[X_A + 3 * i + k] = a[i, k]
            out[X_DELTA + 3 * i + k] = delta[i, k]
        out[X_O + i] = o[i]
        out[X_LEGS + i] = legs[i]
        out[X_ACT + i] = legs[i]
    out[X_ACT + 3], out[X_ACT + 4] = q[0], q[2]
    if inp[IN_CHECK_LIMITS] != 0.0:
        out[X_INSIDE] = 1.0 if inside_limits(inp[IN_LIMITS:IN_LIMITS + 8], q, legs) else 0.0
    for k in range(9):
        out[X_LINE + k] = line[k]
    for i in range(6):
        for j in range(6):
            out[X_J + 6 * i + j] = J[i, j]
        out[X_V + i] = V[i]
        out[X_ACC + i] = A[i]
        out[X_AIN + i] = ain[i]
        out[X_EFF + i] = f[i]
    for i in range(5):
        s = 0.0
        for j in range(6):
            s += J[i, j] * V[j]
        out[X_RATES + i] = s
    fx, fy, fz = f[5] * line[0], f[5] * line[1], f[5] * line[2]     # the UPU constraint force Fc c ...
    dx, dy, dz = line[6], line[7], line[8]                          # ... and its moment d x Fc c about o
    out[X_CWRENCH], out[X_CWRENCH + 1], out[X_CWRENCH + 2] = fx, fy, fz
    out[X_CWRENCH + 3], out[X_CWRENCH + 4], out[X_CWRENCH + 5] = dy * fz - dz * fy, dz * fx - dx * fz, dx * fy - dy * fx
    if not (_finite(out, X_R, X_SIZE) and _finite(out, X_STATUS, X_COND)):   # the condition number may be inf
        out[X_STATUS] = CHAIN_NONFINITE_RESULT
    return out


# Layout of the forward-motion buffer (one known assembly mode q, optional actuator rates and accelerations).
M_STATUS, M_COND, M_DET, M_POS, M_TWIST, M_ACCEL, M_SIZE = 0, 1, 2, 3, 6, 12, 18
MOTION_OK, MOTION_SINGULAR_VELOCITY, MOTION_SINGULAR_ACCEL = 0, 1, 2


@kernel
def forward_motion(G, q, rates, accels, has_rates, has_accels):
    """Position, condition number, forward velocity and acceleration (Eqs. 12a, 17) of one assembly mode q."""
    out = np.zeros(M_SIZE)
    R, o, e, a = np.empty((3, 3)), np.empty(3), np.empty((3, 3)), np.empty((3, 3))
    legs, delta, line, J = np.empty(3), np.empty((3, 3)), np.empty(9), np.empty((6, 6))
    pose_terms(G, q, R, o, e, a, legs, delta, line)
    jacobian_rows(q, e, delta, line, J)
    out[M_COND] = condition_number(G[G_e], J)
    for k in range(3):
        out[M_POS + k] = o[k]
    if not (has_rates or has_accels):
        return out
    rhs, V = np.zeros(6), np.empty(6)
    if has_rates:
        for k in range(5):
            rhs[k] = rates[k]
    det, ratio = solve_square(J, rhs, V, False)
    out[M_DET] = det
    if not ratio >= SINGULAR_RATIO:
        out[M_STATUS] = MOTION_SINGULAR_VELOCITY
        return out
    for k in range(6):
        out[M_TWIST + k] = V[k]
    if has_accels:
        bias, acc = np.empty(6), np.empty(6)
        velocity_bias(G, q, e, delta, legs, line, V, bias)
        for k in range(5):
            rhs[k] = accels[k] - bias[k]
        rhs[5] = -bias[5]
        solve_square(J, rhs, acc, False)
        for k in range(6):
            out[M_ACCEL + k] = acc[k]
    return out


# Layout of the forward-chain input (one measurement of a tracking node) and output.
FIN_ACT, FIN_RATES, FIN_ACCELS, FIN_PREV, FIN_HAS_RATES, FIN_HAS_ACCELS, FIN_LIMITS, FIN_SIZE = \
    0, 5, 10, 15, 20, 21, 22, 30
FX_VALID, FX_STATUS, FX_COUNT, FX_BEST, FX_JUMP, FX_MODES, FX_UPRIGHT, FX_MOTION, FX_QUAT, FX_INSIDE, FX_SIZE = \
    0, 1, 2, 3, 4, 5, 35, 41, 59, 63, 64
FK_INVALID_ACTUATORS, FK_VALID, FK_INVALID_RATES, FK_NONFINITE_RESULT = 0, 1, 2, 3


@kernel
def forward_chain(G, inp):
    """Every assembly mode of one actuator vector, the upright one nearest the previous pose, its motion
    (forward_motion) and quaternion, and whether it is inside the packed limits: one call per measurement."""
    out = np.zeros(FX_SIZE)
    act = inp[FIN_ACT:FIN_ACT + 5]
    if not (_finite(inp, FIN_RATES, FIN_ACCELS + 5) and _finite(inp, FIN_PREV, FIN_PREV + 5)):
        out[FX_VALID] = FK_INVALID_RATES
        return out
    Q, U = np.empty((MAX_SOLUTIONS, 5)), np.empty(MAX_SOLUTIONS, dtype=np.bool_)
    valid, code, count, best, dist = track_modes(G, act, inp[FIN_PREV:FIN_PREV + 5], Q, U)
    if not valid:
        out[FX_VALID] = FK_INVALID_ACTUATORS
        return out
    out[FX_VALID] = FK_VALID
    out[FX_STATUS], out[FX_COUNT], out[FX_BEST], out[FX_JUMP] = code, count, best, dist
    for s in range(MAX_SOLUTIONS):
        for j in range(5):
            out[FX_MODES + 5 * s + j] = Q[s, j]
        out[FX_UPRIGHT + s] = 1.0 if U[s] else 0.0
    if best < 0:
        return out
    q = Q[best]
    motion = forward_motion(G, q, inp[FIN_RATES:FIN_RATES + 5], inp[FIN_ACCELS:FIN_ACCELS + 5],
                            inp[FIN_HAS_RATES] != 0.0, inp[FIN_HAS_ACCELS] != 0.0)
    if not _finite(motion, M_POS, M_SIZE):             # the condition number (M_COND) may be inf
        out[FX_VALID] = FK_NONFINITE_RESULT
        return out
    for j in range(M_SIZE):
        out[FX_MOTION + j] = motion[j]
    out[FX_QUAT], out[FX_QUAT + 1], out[FX_QUAT + 2], out[FX_QUAT + 3] = quaternion_from_q(q)
    out[FX_INSIDE] = 1.0 if inside_limits(inp[FIN_LIMITS:FIN_LIMITS + 8], q, act) else 0.0
    return out
