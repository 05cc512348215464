"""One-call chains for one pose (what a node does per message), built from `equations` and `linalg6`.

A chain fills one flat float64 buffer its caller allocates (the convention of kernels.layout, where the buffers
are declared; read by core.solve and core.motion). The batch loops over the same per-pose functions are in `batch`.
"""
from __future__ import annotations

import math

import numpy as np

from ..constants import HALF_PI_DOMAIN, MAX_SOLUTIONS, SINGULAR_RATIO
from .equations import (pose_scratch, jacobian_rows, pose_terms, q_from_position_quaternion, quaternion_from_q,
                        velocity_bias)
from .dynamics import dynamic_efforts
from .forward import track_modes
from .jit import A1, BOOL, INT, RO1, kernel, warm_with
from .layout import (CHAIN_ACCEL, CHAIN_DOMAIN, CHAIN_LEG, CHAIN_NONFINITE_A, CHAIN_NONFINITE_POS,
                     CHAIN_NONFINITE_Q, CHAIN_NONFINITE_QUAT, CHAIN_NONFINITE_RESULT, CHAIN_NONFINITE_V,
                     CHAIN_NONFINITE_W, CHAIN_POSE, CHAIN_TWIST, CI_A, CI_ACCEL_GIVEN, CI_ACCEL_TOL,
                     CI_CHECK_LIMITS, CI_FROM_POSE, CI_LIMITS, CI_MASS, CI_POS, CI_POSE_TOL, CI_PROJECT, CI_Q,
                     CI_QUAT, CI_TWIST_TOL, CI_V, CI_W, CX_A, CX_ACC, CX_ACCEL_PROJECTED, CX_ACCEL_RES, CX_ACT,
                     CX_AIN, CX_COND, CX_CWRENCH, CX_DELTA, CX_DET, CX_E, CX_EFF, CX_GRAVITY, CX_INERTIAL,
                     CX_INSIDE, CX_J, CX_LEGS, CX_LINE, CX_O, CX_POSE_PROJECTED, CX_POSE_RES, CX_Q, CX_R, CX_RATES,
                     CX_RATIO, CX_SIZE, CX_STATIC, CX_STATUS, CX_TWIST_PROJECTED, CX_TWIST_RES, CX_V, D_ON, D_SIZE,
                     FC_INVALID_ACTUATORS, FC_INVALID_RATES, FC_NONFINITE_RESULT, FC_VALID, FIN_ACCELS, FIN_ACT,
                     FIN_HAS_ACCELS, FIN_HAS_RATES, FIN_LIMITS, FIN_PREV, FIN_RATES, FM_ACCEL, FM_COND, FM_DET,
                     FM_POS, FM_SIZE, FM_STATUS, FM_TWIST, FX_BEST, FX_COUNT, FX_INSIDE, FX_JUMP, FX_MODES,
                     FX_MOTION, FX_QUAT, FX_SIZE, FX_STATUS, FX_UPRIGHT, FX_VALID, G_BASE_RADIUS, G_PLATFORM_RADIUS,
                     MOTION_SINGULAR_VELOCITY)
from .linalg6 import affine_into, condition_number, mat_vec_into, solve_square

# The buffers below (CI_, CX_, FM_, FIN_, FX_) are laid out in kernels.layout.


@kernel
def inside_limits(L, q, legs):
    """True when legs (3,) and the angles of q are within the packed limits L (Limits.packed)."""
    for i in range(3):
        if not (L[0] <= legs[i] <= L[1]):
            return False
    return L[2] <= q[0] <= L[3] and L[4] <= q[1] <= L[5] and L[6] <= q[2] <= L[7]


@warm_with((A1, INT, INT))
@kernel
def finite_span(x, lo, hi):
    """True when x[lo:hi] is all finite (the kernels' one input and output check)."""
    for i in range(lo, hi):
        if not math.isfinite(x[i]):
            return False
    return True


@warm_with((RO1, A1, A1))
@kernel
def inverse_chain(G, inp, out):
    """IK, J, constraint policy on the twist and acceleration, actuator rates and accelerations (Eqs. 12a, 17),
    efforts (Eq. 12b; with a mass model, plus gravity and inertia) and the condition number for one pose into out,
    the flat buffer CX_* of kernels.layout (every field written: zero where the chain stopped)."""
    for i in range(CX_SIZE):
        out[i] = 0.0
    project = inp[CI_PROJECT] != 0.0
    q = out[CX_Q:CX_Q + 5]
    if inp[CI_FROM_POSE] != 0.0:                      # a position and a unit quaternion: Z-X-Y decomposition
        if not finite_span(inp, CI_POS, CI_POS + 3):
            out[CX_STATUS] = CHAIN_NONFINITE_POS
            return
        if not finite_span(inp, CI_QUAT, CI_QUAT + 4):
            out[CX_STATUS] = CHAIN_NONFINITE_QUAT
            return
        q[0], q[1], q[2], q[3], q[4], res = q_from_position_quaternion(
            G[G_BASE_RADIUS], inp[CI_POS], inp[CI_POS + 1], inp[CI_POS + 2], inp[CI_QUAT], inp[CI_QUAT + 1],
            inp[CI_QUAT + 2], inp[CI_QUAT + 3])
        out[CX_POSE_RES] = res
        if abs(res) > inp[CI_POSE_TOL]:              # off the constraint: Xo is recomputed, or rejected
            if not project:
                out[CX_STATUS] = CHAIN_POSE
                return
            out[CX_POSE_PROJECTED] = 1.0
    else:
        for j in range(5):
            q[j] = inp[CI_Q + j]
    for code, lo, hi in ((CHAIN_NONFINITE_Q, CX_Q, CX_Q + 5), (CHAIN_NONFINITE_V, CI_V, CI_V + 6),
                         (CHAIN_NONFINITE_A, CI_A, CI_A + 6), (CHAIN_NONFINITE_W, CI_W, CI_W + 6)):
        if not finite_span(out if code == CHAIN_NONFINITE_Q else inp, lo, hi):
            out[CX_STATUS] = code
            return
        if code == CHAIN_NONFINITE_Q and not (abs(q[0]) < HALF_PI_DOMAIN and abs(q[1]) < HALF_PI_DOMAIN):
            out[CX_STATUS] = CHAIN_DOMAIN
            return
    R, o, e, a, legs, delta, line = pose_scratch()
    J = np.empty((6, 6))
    if pose_terms(G, q, R, o, e, a, legs, delta, line) != 0:
        out[CX_STATUS] = CHAIN_LEG
        return
    jacobian_rows(q, e, delta, line, J)
    V = inp[CI_V:CI_V + 6].copy()
    A = inp[CI_A:CI_A + 6].copy()
    res = 0.0
    for j in range(6):
        res += J[5, j] * V[j]
    out[CX_TWIST_RES] = res
    if abs(res) > inp[CI_TWIST_TOL]:
        if not project:
            out[CX_STATUS] = CHAIN_TWIST
            return
        V[0] -= res / J[5, 0]                        # keep omega, v_y, v_z; recompute v_x (rate form of Xo)
        out[CX_TWIST_PROJECTED] = 1.0
    bias, ain = np.empty(6), np.empty(6)
    velocity_bias(G, q, e, delta, legs, line, V, bias)
    affine_into(J, A, bias, 6, ain)
    out[CX_ACCEL_RES] = ain[5]
    given = inp[CI_ACCEL_GIVEN] != 0.0
    if not given or abs(ain[5]) > inp[CI_ACCEL_TOL]:
        if given and not project:
            out[CX_STATUS] = CHAIN_ACCEL
            return
        A[0] -= ain[5] / J[5, 0]                     # keep epsilon, a_y, a_z; recompute a_x
        out[CX_ACCEL_PROJECTED] = 1.0 if given else 0.0
        affine_into(J, A, bias, 6, ain)
    rhs, f = np.empty(6), np.empty(6)
    for i in range(6):
        rhs[i] = -inp[CI_W + i]
    det, ratio = solve_square(J, rhs, f, True)        # J^T f + [F; T] = 0 (Eq. 12b)
    out[CX_DET], out[CX_RATIO] = det, ratio
    for i in range(6):
        out[CX_STATIC + i] = f[i]
    if inp[CI_MASS + D_ON] != 0.0:                    # inverse dynamics: f = static + gravity + inertial
        fi, fg = out[CX_INERTIAL:CX_INERTIAL + 6], out[CX_GRAVITY:CX_GRAVITY + 6]
        alpha_rate = J[3, 3] * V[3] + J[3, 4] * V[4] + J[3, 5] * V[5]
        dynamic_efforts(inp[CI_MASS:CI_MASS + D_SIZE], R, e, delta, legs, J, V, A, alpha_rate, ain[3], fi, fg)
        for i in range(6):
            f[i] += fg[i] + fi[i]
    out[CX_COND] = condition_number(G[G_PLATFORM_RADIUS], J)
    for i in range(3):
        for k in range(3):
            out[CX_R + 3 * i + k] = R[i, k]
            out[CX_E + 3 * i + k] = e[i, k]
            out[CX_A + 3 * i + k] = a[i, k]
            out[CX_DELTA + 3 * i + k] = delta[i, k]
        out[CX_O + i] = o[i]
        out[CX_LEGS + i] = legs[i]
        out[CX_ACT + i] = legs[i]
    out[CX_ACT + 3], out[CX_ACT + 4] = q[0], q[2]
    if inp[CI_CHECK_LIMITS] != 0.0:
        out[CX_INSIDE] = 1.0 if inside_limits(inp[CI_LIMITS:CI_LIMITS + 8], q, legs) else 0.0
    for k in range(9):
        out[CX_LINE + k] = line[k]
    for i in range(6):
        for j in range(6):
            out[CX_J + 6 * i + j] = J[i, j]
        out[CX_V + i] = V[i]
        out[CX_ACC + i] = A[i]
        out[CX_AIN + i] = ain[i]
        out[CX_EFF + i] = f[i]
    mat_vec_into(J, V, 5, out[CX_RATES:CX_RATES + 5])
    fx, fy, fz = f[5] * line[0], f[5] * line[1], f[5] * line[2]     # the UPU constraint force Fc c ...
    dx, dy, dz = line[6], line[7], line[8]                          # ... and its moment d x Fc c about o
    out[CX_CWRENCH], out[CX_CWRENCH + 1], out[CX_CWRENCH + 2] = fx, fy, fz
    out[CX_CWRENCH + 3], out[CX_CWRENCH + 4], out[CX_CWRENCH + 5] = (dy * fz - dz * fy, dz * fx - dx * fz,
                                                                     dx * fy - dy * fx)
    # the condition number (CX_COND) may be inf
    if not (finite_span(out, CX_R, CX_SIZE) and finite_span(out, CX_STATUS, CX_COND)):
        out[CX_STATUS] = CHAIN_NONFINITE_RESULT


@warm_with((RO1, A1, A1, A1, BOOL, BOOL, A1))
@kernel
def forward_motion(G, q, rates, accels, has_rates, has_accels, out):
    """Position, condition number, forward velocity and acceleration (Eqs. 12a, 17) of one assembly mode q into out
    (FM_*; every field written: zero where not computed)."""
    for i in range(FM_SIZE):
        out[i] = 0.0
    R, o, e, a, legs, delta, line = pose_scratch()
    J = np.empty((6, 6))
    pose_terms(G, q, R, o, e, a, legs, delta, line)
    jacobian_rows(q, e, delta, line, J)
    out[FM_COND] = condition_number(G[G_PLATFORM_RADIUS], J)
    for k in range(3):
        out[FM_POS + k] = o[k]
    if not (has_rates or has_accels):
        return
    rhs, V = np.zeros(6), np.empty(6)
    if has_rates:
        for k in range(5):
            rhs[k] = rates[k]
    det, ratio = solve_square(J, rhs, V, False)
    out[FM_DET] = det
    if not ratio >= SINGULAR_RATIO:
        out[FM_STATUS] = MOTION_SINGULAR_VELOCITY
        return
    for k in range(6):
        out[FM_TWIST + k] = V[k]
    if has_accels:
        bias, acc = np.empty(6), np.empty(6)
        velocity_bias(G, q, e, delta, legs, line, V, bias)
        for k in range(5):
            rhs[k] = accels[k] - bias[k]
        rhs[5] = -bias[5]
        solve_square(J, rhs, acc, False)
        for k in range(6):
            out[FM_ACCEL + k] = acc[k]


@warm_with((RO1, A1, A1))
@kernel
def forward_chain(G, inp, out):
    """Every assembly mode of one actuator vector, the upright one nearest the previous pose, its motion
    (forward_motion) and quaternion, and whether it is inside the packed limits, into out (FX_*; every field
    written: zero where not computed): one call per measurement."""
    for i in range(FX_SIZE):
        out[i] = 0.0
    act = inp[FIN_ACT:FIN_ACT + 5]
    if not (finite_span(inp, FIN_RATES, FIN_ACCELS + 5) and finite_span(inp, FIN_PREV, FIN_PREV + 5)):
        out[FX_VALID] = FC_INVALID_RATES
        return
    Q, U = np.empty((MAX_SOLUTIONS, 5)), np.empty(MAX_SOLUTIONS, dtype=np.bool_)
    valid, code, count, best, dist = track_modes(G, act, inp[FIN_PREV:FIN_PREV + 5], Q, U)
    if not valid:
        out[FX_VALID] = FC_INVALID_ACTUATORS
        return
    out[FX_VALID] = FC_VALID
    out[FX_STATUS], out[FX_COUNT], out[FX_BEST], out[FX_JUMP] = code, count, best, dist
    for s in range(MAX_SOLUTIONS):
        for j in range(5):
            out[FX_MODES + 5 * s + j] = Q[s, j]
        out[FX_UPRIGHT + s] = 1.0 if U[s] else 0.0
    if best < 0:
        return
    q = Q[best]
    motion = np.empty(FM_SIZE)
    forward_motion(G, q, inp[FIN_RATES:FIN_RATES + 5], inp[FIN_ACCELS:FIN_ACCELS + 5], inp[FIN_HAS_RATES] != 0.0,
                   inp[FIN_HAS_ACCELS] != 0.0, motion)
    if not finite_span(motion, FM_POS, FM_SIZE):             # the condition number (FM_COND) may be inf
        out[FX_VALID] = FC_NONFINITE_RESULT
        return
    for j in range(FM_SIZE):
        out[FX_MOTION + j] = motion[j]
    out[FX_QUAT], out[FX_QUAT + 1], out[FX_QUAT + 2], out[FX_QUAT + 3] = quaternion_from_q(q)
    out[FX_INSIDE] = 1.0 if inside_limits(inp[FIN_LIMITS:FIN_LIMITS + 8], q, act) else 0.0
