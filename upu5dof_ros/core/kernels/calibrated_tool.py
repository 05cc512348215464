"""The calibrated machine's tool IK over a batch of tips and axes (core.calibration.tool_batch is its typed face;
core.calibration.tool the same solve per point in Python, with the refusal's reasons).

Per point (tip p, unit axis n, base frame; the tool offset d and axis a in the measured frame): Newton on the UPU
chain's five joint values j (kernels.calibrated) against F(j) = [t(j) + R(j) d - p; u . R(j) a; v . R(j) a] = 0,
(u, v) an orthonormal pair across n, the Jacobian from the chain's spatial screws (a revolute joint moves the tip
at W_i x (tip - P_i) and turns the axis at W_i x axis, the prismatic one moves the tip at W_i). It stops at the
step that is below CAL_TOOL_STOP (that step is taken, to first order: kernels.calibrated.nudge_chain), so the
result is exact to rounding (~1e-16), not to the stop: neighbouring points of a finite-difference stencil differ
by their motion only. The readings then come from the chain (the SPS legs' lengths, the UPU's joints, less the
encoder offsets), and the equivalent nominal pose from them (kernels.calibrated_ik.nominal_pose).

The start: the nominal closed form's pose (given per point) as the nominal chain's joints, plus the calibration's
correction at the previous point of the same chunk (the solved joints less that point's nominal ones): the
correction is smooth along a path, so a neighbour's is a start within rounding of second order and Newton needs
a step or two; it converges to the same branch as from the nominal start (the correction is a millimetre).
"""
from __future__ import annotations

import math

import numpy as np

from ..constants import (CAL_TOOL_ITERATIONS, CAL_TOOL_STEP_LIMIT, CAL_TOOL_STOP, CAL_TOOL_TOLERANCE,
                         HALF_PI_DOMAIN, SINGULAR_RATIO)
from .calibrated import chain, frame_pose, leg_rate_row, nominal_joints, nudge_chain
from .calibrated_ik import nominal_pose
from .jit import A1, A2, RO1, batch_kernel, kernel, prange, warm_with
from .layout import (CAL_ALPHA, CAL_LAMBDA, CAL_OFFSETS, CAL_R2, CAL_THETA2, CAL_THETA3, CT_ACT, CT_AXIS, CT_CODE,
                     CT_ITERATIONS, CT_Q, CT_SIZE, CT_THETA, CT_TIP, CTOOL_DOMAIN, CTOOL_NO_CONVERGENCE,
                     CTOOL_NO_NOMINAL, CTOOL_NO_START, CTOOL_OK, CTOOL_SINGULAR)
from .linalg6 import solve_square
from .rotations import quaternion_from_matrix

#: Points per chunk of the batch (one thread's run of warm starts; the first starts from the nominal pose).
CHUNK = 128
#: A neighbour's correction larger than this (rad or m, largest component) is not used as a start.
CORRECTION_LIMIT = 0.05


@kernel
def tool_of_frame(cal, RG, tG, tool, t, RT, tip, ax):
    """The measured frame (t, RT) of the chain's motion (RG, tG) and its tool tip and axis (base frame)."""
    frame_pose(cal, RG, tG, t, RT)
    for k in range(3):
        tip[k] = t[k] + RT[k, 0] * tool[0] + RT[k, 1] * tool[1] + RT[k, 2] * tool[2]
        ax[k] = RT[k, 0] * tool[3] + RT[k, 1] * tool[4] + RT[k, 2] * tool[5]


@kernel
def chain_state():
    """The scratch of one point: the chain (RG, tG, W, P), its measured frame (t, RT), the tip and axis reached."""
    return (np.empty((3, 3)), np.empty(3), np.empty((5, 3)), np.empty((5, 3)), np.empty(3), np.empty((3, 3)),
            np.empty(3), np.empty(3))


@kernel
def tool_state(cal, j, tool, state):
    """The chain at j and its measured frame, tool tip and axis, into state (chain_state)."""
    RG, tG, W, P, t, RT, tip, ax = state
    chain(cal, j, RG, tG, W, P)
    tool_of_frame(cal, RG, tG, tool, t, RT, tip, ax)


@kernel
def tool_newton(cal, tool, p, U, j, state):
    """Newton on j (in place) for the tip p and the axis across the pair U (rows); on return state (chain_state)
    is that at j. Returns (code, iterations)."""
    RG, tG, W, P, t, RT, tip, ax = state
    J, F, dj = np.empty((5, 5)), np.empty(5), np.empty(5)
    tool_state(cal, j, tool, state)
    for it in range(CAL_TOOL_ITERATIONS):
        for k in range(3):
            F[k] = p[k] - tip[k]
        F[3] = -(U[0, 0] * ax[0] + U[0, 1] * ax[1] + U[0, 2] * ax[2])
        F[4] = -(U[1, 0] * ax[0] + U[1, 1] * ax[1] + U[1, 2] * ax[2])
        for i in range(5):
            w0, w1, w2 = W[i, 0], W[i, 1], W[i, 2]
            if i == CAL_R2:
                J[0, i], J[1, i], J[2, i], J[3, i], J[4, i] = w0, w1, w2, 0.0, 0.0
                continue
            d0, d1, d2 = tip[0] - P[i, 0], tip[1] - P[i, 1], tip[2] - P[i, 2]
            J[0, i], J[1, i], J[2, i] = w1 * d2 - w2 * d1, w2 * d0 - w0 * d2, w0 * d1 - w1 * d0
            c0, c1, c2 = w1 * ax[2] - w2 * ax[1], w2 * ax[0] - w0 * ax[2], w0 * ax[1] - w1 * ax[0]
            J[3, i] = U[0, 0] * c0 + U[0, 1] * c1 + U[0, 2] * c2
            J[4, i] = U[1, 0] * c0 + U[1, 1] * c1 + U[1, 2] * c2
        _, ratio = solve_square(J, F, dj, False)
        if not ratio >= SINGULAR_RATIO:
            return CTOOL_SINGULAR, it
        biggest = 0.0
        for k in range(5):
            biggest = max(biggest, abs(dj[k]))
        if not biggest < 1e300:
            return CTOOL_NO_CONVERGENCE, it
        if biggest <= CAL_TOOL_STOP:                 # the last step: taken to first order (exact to ~1e-26)
            for k in range(5):
                j[k] += dj[k]
            nudge_chain(RG, tG, W, P, dj)
            tool_of_frame(cal, RG, tG, tool, t, RT, tip, ax)
            return CTOOL_OK, it + 1
        scale = CAL_TOOL_STEP_LIMIT / biggest if biggest > CAL_TOOL_STEP_LIMIT else 1.0
        for k in range(5):
            j[k] += scale * dj[k]
        tool_state(cal, j, tool, state)
    return CTOOL_NO_CONVERGENCE, CAL_TOOL_ITERATIONS


@kernel
def across(axis, U):
    """U (2, 3): an orthonormal pair perpendicular to the axis (core.calibration.tool._across's rule)."""
    size = math.sqrt(axis[0] ** 2 + axis[1] ** 2 + axis[2] ** 2)
    n = np.empty(3)
    for a in range(3):
        n[a] = axis[a] / size
    k = 0
    for a in range(1, 3):
        if abs(n[a]) < abs(n[k]):
            k = a
    r = np.zeros(3)
    r[k] = 1.0
    u0, u1, u2 = n[1] * r[2] - n[2] * r[1], n[2] * r[0] - n[0] * r[2], n[0] * r[1] - n[1] * r[0]
    s = math.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
    U[0, 0], U[0, 1], U[0, 2] = u0 / s, u1 / s, u2 / s
    U[1, 0] = n[1] * U[0, 2] - n[2] * U[0, 1]
    U[1, 1] = n[2] * U[0, 0] - n[0] * U[0, 2]
    U[1, 2] = n[0] * U[0, 1] - n[1] * U[0, 0]


@kernel
def tool_point(G, cal, tool, p, n, j, row):
    """One point: Newton from the joints j (in place), then the readings, the tip and axis reached and the
    equivalent nominal pose into row (layout.CT_*). Returns the CTOOL_* code (also in row)."""
    state = chain_state()
    RG, tG, W, P, t, RT, tip, ax = state
    U = np.empty((2, 3))
    across(n, U)
    code, iterations = tool_newton(cal, tool, p, U, j, state)
    row[CT_ITERATIONS] = iterations
    if code == CTOOL_NO_CONVERGENCE or code == CTOOL_SINGULAR:
        # the floor of rounding may stay above the stop on an ill-conditioned point: accepted within the tolerance
        dp = math.sqrt((tip[0] - p[0]) ** 2 + (tip[1] - p[1]) ** 2 + (tip[2] - p[2]) ** 2)
        c0, c1, c2 = ax[1] * n[2] - ax[2] * n[1], ax[2] * n[0] - ax[0] * n[2], ax[0] * n[1] - ax[1] * n[0]
        dr = math.atan2(math.sqrt(c0 * c0 + c1 * c1 + c2 * c2), ax[0] * n[0] + ax[1] * n[1] + ax[2] * n[2])
        if code == CTOOL_SINGULAR or not max(dp, dr) <= CAL_TOOL_TOLERANCE:
            row[CT_CODE] = code
            return code
    if not (ax[0] * n[0] + ax[1] * n[1] + ax[2] * n[2] > 0.0 and abs(j[CAL_ALPHA]) < HALF_PI_DOMAIN
            and abs(j[CAL_THETA2] + j[CAL_THETA3]) < HALF_PI_DOMAIN and abs(j[CAL_LAMBDA]) < HALF_PI_DOMAIN):
        row[CT_CODE] = CTOOL_DOMAIN
        return CTOOL_DOMAIN
    xb, u, r0, r1 = np.empty(3), np.empty(3), np.empty(5), np.empty(5)
    act = row[CT_ACT:CT_ACT + 5]
    act[0] = leg_rate_row(cal, RG, tG, W, P, 0, xb, u, r0) - cal[CAL_OFFSETS + 0]
    act[1] = j[CAL_R2] - cal[CAL_OFFSETS + 1]
    act[2] = leg_rate_row(cal, RG, tG, W, P, 1, xb, u, r1) - cal[CAL_OFFSETS + 2]
    act[3] = j[CAL_ALPHA] - cal[CAL_OFFSETS + 3]
    act[4] = j[CAL_LAMBDA] - cal[CAL_OFFSETS + 4]
    for k in range(3):
        row[CT_TIP + k], row[CT_AXIS + k] = tip[k], ax[k]
    row[CT_THETA], row[CT_THETA + 1] = j[CAL_THETA2], j[CAL_THETA3]
    quat = np.empty(4)
    quaternion_from_matrix(RT, quat)
    if not nominal_pose(G, act, t, quat, row[CT_Q:CT_Q + 5]):
        row[CT_CODE] = CTOOL_NO_NOMINAL
        return CTOOL_NO_NOMINAL
    row[CT_CODE] = CTOOL_OK
    return CTOOL_OK


@warm_with((RO1, RO1, A1, A2, A2, A2, A2))
@batch_kernel
def tool_inverse_batch(G, cal, tool, tips, axes, start, out):
    """Every point k: tips[k], axes[k] (unit, base frame) for the tool (6,) = offset, axis (measured frame) from
    the nominal pose start[k] (NaN: none, CTOOL_NO_START) into out[k] (layout.CT_*; NaN but the code and the
    iterations where the code is not CTOOL_OK), in chunks of CHUNK points in parallel, each point after the first
    of a chunk started with its predecessor's correction (module docstring)."""
    n = tips.shape[0]
    for c in prange((n + CHUNK - 1) // CHUNK):
        j, jn, corr = np.empty(5), np.empty(5), np.zeros(5)
        have = False
        for k in range(c * CHUNK, min(n, (c + 1) * CHUNK)):
            row = out[k]
            for a in range(CT_SIZE):
                row[a] = np.nan
            good = True
            for a in range(5):
                if not math.isfinite(start[k, a]):
                    good = False
            if not good:
                row[CT_CODE], row[CT_ITERATIONS] = CTOOL_NO_START, 0
                have = False
                continue
            nominal_joints(G, start[k], jn)
            for a in range(5):
                j[a] = jn[a] + (corr[a] if have else 0.0)
            code = tool_point(G, cal, tool, tips[k], axes[k], j, row)
            if code != CTOOL_OK and have:            # the neighbour's start failed: the nominal one decides
                for a in range(5):
                    j[a] = jn[a]
                code = tool_point(G, cal, tool, tips[k], axes[k], j, row)
            have = code == CTOOL_OK
            if have:
                biggest = 0.0
                for a in range(5):
                    corr[a] = j[a] - jn[a]
                    biggest = max(biggest, abs(corr[a]))
                have = biggest <= CORRECTION_LIMIT
            if code != CTOOL_OK:
                for a in range(CT_SIZE):
                    if a != CT_CODE and a != CT_ITERATIONS:
                        row[a] = np.nan
