"""The calibrated machine's kinematics, per pose: the UPU leg as the serial chain it is, a product of
exponentials of five joint screws in the base frame,

    G(j) = exp(xi_0 j_0) exp(xi_1 j_1) exp(xi_2 j_2) exp(xi_3 j_3) exp(xi_4 j_4),   T = G(j) H,

j = (alpha, theta2, r2, theta3, lambda) (R1 motor, R2 passive, P, R3 passive, R4 motor; joint value = reading +
encoder offset), H the measured frame at zero joint values; and the two SPS legs as distances between ball
centres, |G(j) a_k^0 - A_k| = r_k + offset_k (k = 1, 3). Nominally (every calibration parameter zero) the screws
are R1 = Z, R2 = X, P = Z, R3 = X, R4 = Y through A_2 and theta2 + theta3 = beta, the paper's Eqs. 3-4.

FK: a 2-D Newton solve of the closures in (theta2, theta3) per assembly mode, started from the nominal modes
(kernels.forward) or from the previous solution (tracking). The actuator Jacobian (by the implicit function
theorem) is in kernels.calibrated_motion, IK of a 6-D pose in kernels.calibrated_ik.
The model is one packed float64 array (layout.CAL_*), built by core.calibration.
"""
from __future__ import annotations

import math

import numpy as np

from ..constants import (CAL_GRID, CAL_GRID_SPAN, CAL_NEWTON_MAX, CAL_NEWTON_STEP, CAL_SAME_MODE, CAL_SINGULAR,
                         CAL_STEP_LIMIT, FK_OK, MAX_SOLUTIONS)
from . import equations
from . import forward as nominal
from .jit import A1, A2, A3, FLOAT, RO1, kernel, warm_with
from .layout import (CAL_ALPHA, CAL_AXES, CAL_BASE_BALLS, CAL_HOME_BALLS, CAL_HOME_R, CAL_HOME_T, CAL_LAMBDA,
                     CAL_OFFSETS, CAL_POINTS, CAL_R2, CAL_THETA2, CAL_THETA3, CF_POS, CF_QUAT, CF_THETA, CF_UPRIGHT,
                     G_A, G_BASE_RADIUS, G_M)
from .rotations import matrix_from_axis_angle, quaternion_from_matrix


@kernel
def joint_motion(cal, i, value, R, t):
    """(R, t) of joint i moved by `value`: a rotation about axis i through point i (Rodrigues), or for the
    prismatic joint (i == CAL_R2) a translation along its direction."""
    wx, wy, wz = cal[CAL_AXES + 3 * i], cal[CAL_AXES + 3 * i + 1], cal[CAL_AXES + 3 * i + 2]
    if i == CAL_R2:
        for a in range(3):
            for b in range(3):
                R[a, b] = 1.0 if a == b else 0.0
        t[0], t[1], t[2] = value * wx, value * wy, value * wz
        return
    matrix_from_axis_angle(wx, wy, wz, value, R)
    for a in range(3):
        p = cal[CAL_POINTS + 3 * i + a]
        for b in range(3):
            p -= R[a, b] * cal[CAL_POINTS + 3 * i + b]
        t[a] = p


@warm_with((RO1, A1, A2, A1, A2, A2))
@kernel
def chain(cal, j, RG, tG, W, P):
    """G(j) as RG (3x3), tG (3), and every joint's axis W[i] and point P[i] in the base frame at j (each screw moved
    by the joints before it: the columns of the chain's spatial Jacobian). The hot path of FK and IK: it composes
    in place (kernels.calibrated.prefixes keeps every prefix, for the identification's Jacobian)."""
    Ri, ti, Rn = np.empty((3, 3)), np.empty(3), np.empty((3, 3))
    for a in range(3):
        tG[a] = 0.0
        for b in range(3):
            RG[a, b] = 1.0 if a == b else 0.0
    for i in range(5):
        for a in range(3):
            w, p = 0.0, tG[a]
            for b in range(3):
                w += RG[a, b] * cal[CAL_AXES + 3 * i + b]
                p += RG[a, b] * cal[CAL_POINTS + 3 * i + b]
            W[i, a], P[i, a] = w, p
        joint_motion(cal, i, j[i], Ri, ti)
        for a in range(3):
            tt = tG[a]
            for b in range(3):
                tt += RG[a, b] * ti[b]
                s = 0.0
                for k in range(3):
                    s += RG[a, k] * Ri[k, b]
                Rn[a, b] = s
            tG[a] = tt
        for a in range(3):
            for b in range(3):
                RG[a, b] = Rn[a, b]


@warm_with((RO1, A1, A3))
@kernel
def prefixes(cal, j, out):
    """out[i] (3x4: rotation, then translation) = g_0 ... g_{i-1}, the motion of the joints before joint i at j
    (out[0] = identity, out[5] = G(j)): what the identification's Jacobian moves each screw's error by."""
    Ri, ti = np.empty((3, 3)), np.empty(3)
    for a in range(3):
        for b in range(4):
            out[0, a, b] = 1.0 if a == b else 0.0
    for i in range(5):
        joint_motion(cal, i, j[i], Ri, ti)
        for a in range(3):
            t = out[i, a, 3]
            for b in range(3):
                t += out[i, a, b] * ti[b]
                s = 0.0
                for k in range(3):
                    s += out[i, a, k] * Ri[k, b]
                out[i + 1, a, b] = s
            out[i + 1, a, 3] = t


@kernel
def moved(RG, tG, cal, start, x):
    """x = G cal[start:start + 3] (a point given at zero joint values, moved by the chain)."""
    for a in range(3):
        s = tG[a]
        for b in range(3):
            s += RG[a, b] * cal[start + b]
        x[a] = s


@warm_with((RO1, A1, FLOAT, FLOAT, A1))
@kernel
def joints_from(cal, act, theta2, theta3, j):
    """The chain's joint values j (5,) from the readings act = (r1, r2, r3, alpha, lambda) and the passive angles."""
    j[CAL_ALPHA] = act[3] + cal[CAL_OFFSETS + 3]
    j[CAL_THETA2] = theta2
    j[CAL_R2] = act[1] + cal[CAL_OFFSETS + 1]
    j[CAL_THETA3] = theta3
    j[CAL_LAMBDA] = act[4] + cal[CAL_OFFSETS + 4]


@kernel
def leg_rate_row(cal, RG, tG, W, P, k, x, u, row):
    """For SPS leg k (0: leg 1, 1: leg 3) at the chain state: x its platform ball, u the unit vector from its base
    ball, and row[i] = d|x - A| / dj_i for the five chain joints."""
    moved(RG, tG, cal, CAL_HOME_BALLS + 3 * k, x)
    n = 0.0
    for a in range(3):
        u[a] = x[a] - cal[CAL_BASE_BALLS + 3 * k + a]
        n += u[a] * u[a]
    n = math.sqrt(n)
    inv = 1.0 / n if n > 0.0 else 0.0                # a zero-length leg (no valid reading gives one)
    for a in range(3):
        u[a] *= inv
    for i in range(5):
        if i == CAL_R2:
            row[i] = u[0] * W[i, 0] + u[1] * W[i, 1] + u[2] * W[i, 2]
        else:
            d0, d1, d2 = x[0] - P[i, 0], x[1] - P[i, 1], x[2] - P[i, 2]
            v0, v1, v2 = W[i, 1] * d2 - W[i, 2] * d1, W[i, 2] * d0 - W[i, 0] * d2, W[i, 0] * d1 - W[i, 1] * d0
            row[i] = u[0] * v0 + u[1] * v1 + u[2] * v2
    return n


@kernel
def solve_passive(cal, act, theta, j, RG, tG, W, P):
    """Newton on the two SPS closures in (theta2, theta3) from theta (2,), in place; on return j, RG, tG, W, P are
    the chain at the solution. Returns the iterations used, or -1 when it did not converge (no such mode, or a
    singular closure)."""
    x, u, row0, row1 = np.empty(3), np.empty(3), np.empty(5), np.empty(5)
    for it in range(CAL_NEWTON_MAX):
        joints_from(cal, act, theta[0], theta[1], j)
        chain(cal, j, RG, tG, W, P)
        f0 = leg_rate_row(cal, RG, tG, W, P, 0, x, u, row0) - (act[0] + cal[CAL_OFFSETS + 0])
        f1 = leg_rate_row(cal, RG, tG, W, P, 1, x, u, row1) - (act[2] + cal[CAL_OFFSETS + 2])
        a, b, c, d = row0[CAL_THETA2], row0[CAL_THETA3], row1[CAL_THETA2], row1[CAL_THETA3]
        det = a * d - b * c
        if not abs(det) > CAL_SINGULAR * (abs(a * d) + abs(b * c) + 1e-300):
            return -1
        d0 = -(d * f0 - b * f1) / det
        d1 = -(-c * f0 + a * f1) / det
        size = abs(d0) + abs(d1)
        if not size < 1e300:
            return -1
        if size > CAL_STEP_LIMIT:
            d0, d1 = d0 * CAL_STEP_LIMIT / size, d1 * CAL_STEP_LIMIT / size
        theta[0] += d0
        theta[1] += d1
        if size < CAL_NEWTON_STEP:                   # the last step: the chain follows it to first order
            j[CAL_THETA2] += d0
            j[CAL_THETA3] += d1
            step = np.zeros(5)
            step[CAL_THETA2], step[CAL_THETA3] = d0, d1
            nudge_chain(RG, tG, W, P, step)
            return it + 1
    return -1


@kernel
def nudge_chain(RG, tG, W, P, dj):
    """The chain's motion (RG, tG) moved by a joint step dj (5,) to first order, by its spatial twist
    sum_i xi_i dj_i (xi_i from W[i], P[i]): exact to O(|dj|^2) (1e-18 for a last Newton step below
    CAL_NEWTON_STEP), so that a converged Newton solve does not pay one more chain evaluation. W and P stay those
    of the state before (the Jacobians they give move by O(|dj|))."""
    w0, w1, w2, v0, v1, v2 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    for i in range(5):
        s = dj[i]
        if i == CAL_R2:
            v0, v1, v2 = v0 + W[i, 0] * s, v1 + W[i, 1] * s, v2 + W[i, 2] * s
        else:
            w0, w1, w2 = w0 + W[i, 0] * s, w1 + W[i, 1] * s, w2 + W[i, 2] * s
            # the velocity of the point at the base origin: -W x P
            v0 -= (W[i, 1] * P[i, 2] - W[i, 2] * P[i, 1]) * s
            v1 -= (W[i, 2] * P[i, 0] - W[i, 0] * P[i, 2]) * s
            v2 -= (W[i, 0] * P[i, 1] - W[i, 1] * P[i, 0]) * s
    for b in range(3):
        r0, r1, r2 = RG[0, b], RG[1, b], RG[2, b]
        RG[0, b] += w1 * r2 - w2 * r1
        RG[1, b] += w2 * r0 - w0 * r2
        RG[2, b] += w0 * r1 - w1 * r0
    t0, t1, t2 = tG[0], tG[1], tG[2]
    tG[0] += w1 * t2 - w2 * t1 + v0
    tG[1] += w2 * t0 - w0 * t2 + v1
    tG[2] += w0 * t1 - w1 * t0 + v2


@warm_with((RO1, A2, A1, A1, A2))
@kernel
def frame_pose(cal, RG, tG, pos, RT):
    """The measured frame T = G H: its origin pos (3) and rotation RT (3x3)."""
    moved(RG, tG, cal, CAL_HOME_T, pos)
    for a in range(3):
        for b in range(3):
            r = 0.0
            for k in range(3):
                r += RG[a, k] * cal[CAL_HOME_R + 3 * k + b]
            RT[a, b] = r


@kernel
def nominal_passive(G, q):
    """(theta2, theta3) of the nominal machine at pose q: the UPU leg a_2 - A_2 = r2 Rz(alpha) Rx(theta2) Z, and
    theta3 = beta - theta2."""
    R, o = np.empty((3, 3)), np.empty(3)
    equations.rotation_into(q, R)
    equations.origin_into(G[G_BASE_RADIUS], q, o)
    d = np.empty(3)
    for a in range(3):
        s = o[a] - G[G_A + 3 + a]
        for b in range(3):
            s += R[a, b] * G[G_M + 3 + b]
        d[a] = s
    ca, sa = math.cos(q[0]), math.sin(q[0])
    dy = -sa * d[0] + ca * d[1]                      # Rz(-alpha) d
    theta2 = math.atan2(-dy, d[2])
    return theta2, q[1] - theta2


@kernel
def nominal_joints(G, q, j):
    """The nominal machine's chain joint values j (5,) = (alpha, theta2, r2, theta3, lambda) at pose q: the start
    of the calibrated IK (kernels.calibrated_ik.inverse_pose) and of the calibrated tool IK
    (kernels.calibrated_tool)."""
    theta2, theta3 = nominal_passive(G, q)
    R, o = np.empty((3, 3)), np.empty(3)
    equations.rotation_into(q, R)
    equations.origin_into(G[G_BASE_RADIUS], q, o)
    r2 = 0.0
    for a in range(3):
        s = o[a]
        for b in range(3):
            s += R[a, b] * G[G_M + 3 + b]
        r2 += (s - G[G_A + 3 + a]) ** 2
    j[CAL_ALPHA], j[CAL_THETA2], j[CAL_R2], j[CAL_THETA3], j[CAL_LAMBDA] = q[0], theta2, math.sqrt(r2), theta3, q[2]


@kernel
def write_mode(cal, RG, tG, theta, upright, row):
    """One row of calibrated_modes' output (layout.CF_*) from the chain at a solution."""
    pos, RT, quat = np.empty(3), np.empty((3, 3)), np.empty(4)
    frame_pose(cal, RG, tG, pos, RT)
    quaternion_from_matrix(RT, quat)
    row[CF_THETA], row[CF_THETA + 1] = theta[0], theta[1]
    for a in range(3):
        row[CF_POS + a] = pos[a]
    for a in range(4):
        row[CF_QUAT + a] = quat[a]
    row[CF_UPRIGHT] = 1.0 if upright else 0.0


@warm_with((RO1, RO1, A1, A2))
@kernel
def calibrated_modes(G, cal, act, out):
    """Every assembly mode of the calibrated machine for readings act (5,) into out (6, CF_SIZE), in the order of
    the nominal modes they start from (kernels.forward on the joint values: readings + offsets), or from a grid
    of passive angles (upright modes) when none of those leads to one. Returns (FK_OK when a mode was found, else
    the nominal status code; the number of modes found)."""
    true_act = np.empty(5)
    for a in range(5):
        true_act[a] = act[a] + cal[CAL_OFFSETS + a]
    qn, up = np.empty((MAX_SOLUTIONS, 5)), np.empty(MAX_SOLUTIONS, np.bool_)
    code, count = nominal.assembly_modes(G, true_act, qn, up)
    j, RG, tG, W, P = np.empty(5), np.empty((3, 3)), np.empty(3), np.empty((5, 3)), np.empty((5, 3))
    theta = np.empty(2)
    n = 0
    for m in range(count):
        theta[0], theta[1] = nominal_passive(G, qn[m])
        if solve_passive(cal, act, theta, j, RG, tG, W, P) < 0:
            continue
        twin = False
        for k in range(n):
            if abs(out[k, CF_THETA] - theta[0]) + abs(out[k, CF_THETA + 1] - theta[1]) < CAL_SAME_MODE:
                twin = True
        if not twin:
            write_mode(cal, RG, tG, theta, up[m], out[n])
            n += 1
    if n == 0:
        # no nominal mode led to one (readings where the nominal machine does not assemble but the built one
        # does, near a fold): Newton from a grid of passive angles, the upright modes only
        for a in range(CAL_GRID):
            for b in range(CAL_GRID):
                theta[0] = CAL_GRID_SPAN * (2.0 * a / (CAL_GRID - 1) - 1.0)
                theta[1] = CAL_GRID_SPAN * (2.0 * b / (CAL_GRID - 1) - 1.0)
                if solve_passive(cal, act, theta, j, RG, tG, W, P) < 0 or n == MAX_SOLUTIONS:
                    continue
                upright = abs(theta[0] + theta[1]) < 0.5 * math.pi
                twin = not upright
                for k in range(n):
                    if abs(out[k, CF_THETA] - theta[0]) + abs(out[k, CF_THETA + 1] - theta[1]) < CAL_SAME_MODE:
                        twin = True
                if not twin:
                    write_mode(cal, RG, tG, theta, True, out[n])
                    n += 1
    return (FK_OK if n > 0 else code), n


@warm_with((RO1, A1, A1, A1))
@kernel
def track_mode(cal, act, theta, row):
    """The calibrated mode nearest the previous passive angles theta (2,) (Newton from them, in place), into row.
    Returns False when Newton did not converge (the caller falls back to calibrated_modes)."""
    j, RG, tG, W, P = np.empty(5), np.empty((3, 3)), np.empty(3), np.empty((5, 3)), np.empty((5, 3))
    return track_mode_into(cal, act, theta, row, j, RG, tG, W, P)


@kernel
def track_mode_into(cal, act, theta, row, j, RG, tG, W, P):
    """track_mode with the chain's buffers given: on success they hold the chain at the mode (for its Jacobian)."""
    if solve_passive(cal, act, theta, j, RG, tG, W, P) < 0:
        return False
    write_mode(cal, RG, tG, theta, abs(theta[0] + theta[1]) < 0.5 * math.pi, row)
    return True
