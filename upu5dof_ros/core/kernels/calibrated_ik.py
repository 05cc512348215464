"""The calibrated machine's inverse kinematics, per pose: a 6-D pose of the measured frame -> the
chain's five joint values by Gauss-Newton (six equations; what is left is the distance to the calibrated 5-D pose
set), then the SPS distances (kernels.calibrated has the model and the forward side); and a target of the inverse
node as the nominal machine's pose with the same readings (equivalent_pose, calibrated_inverse_chain).
"""
from __future__ import annotations

import math

import numpy as np

from ..constants import CAL_NEWTON_MAX, CAL_NEWTON_STEP, MAX_SOLUTIONS
from . import equations
from . import forward as nominal
from .calibrated import chain, frame_pose, leg_rate_row, nominal_joints, nudge_chain
from .calibrated_motion import closure_jacobian, frame_jacobian
from .chains import finite_span, inverse_chain
from .jit import A1, A2, RO1, kernel, warm_with
from .layout import (CAL_ALPHA, CAL_LAMBDA, CAL_OFFSETS, CAL_R2, CAL_THETA2, CAL_THETA3, CI_POS, CI_POSE_TOL,
                     CI_QUAT, CI_W, CX_EFF, CX_STATIC, CX_STATUS, EQ_ACT, EQ_CLOSURE, EQ_CODE, EQ_ITERATIONS,
                     EQ_NOM_POS, EQ_NOM_QUAT, EQ_POS, EQ_Q, EQ_QUAT, EQ_RES_POS, EQ_RES_ROT, EQ_THETA,
                     TARGET_BAD_INPUT, TARGET_NO_IK, TARGET_NO_NOMINAL, TARGET_OFF_SET, TARGET_OK, TARGET_SINGULAR,
                     G_BASE_RADIUS, G_PLATFORM_RADIUS)
from .linalg6 import solve_square
from .rotations import quaternion_from_matrix, rotvec_from_matrix, unit_quaternion_into
from .simulate import pose_from_actuators


@kernel
def rotation_error(RA, RB, out):
    """The rotation vector of RA RB^T (the turn from RB to RA, base frame), into out (3,)."""
    M = np.empty((3, 3))
    for a in range(3):
        for b in range(3):
            s = 0.0
            for k in range(3):
                s += RA[a, k] * RB[b, k]
            M[a, b] = s
    rotvec_from_matrix(M, out)


@kernel
def inverse_pose(G, cal, pos, quat, out, J):
    """Readings (r1, r2, r3, alpha, lambda) that put the measured frame nearest (pos, quat xyzw): Gauss-Newton on
    the chain's five joints from the nominal solution (the Z-X-Y decomposition of the pose), weighting rotation by
    the platform radius e. Into out (layout.EQ_*): EQ_ACT the readings, EQ_POS, EQ_QUAT the pose reached (the
    projection onto the calibrated 5-D pose set), EQ_RES_POS, EQ_RES_ROT the residuals (m, rad), EQ_THETA the
    passive angles, EQ_ITERATIONS, and EQ_CLOSURE the closure's determinant ratio there, with the actuator Jacobian
    into J (6x5; kernels.calibrated_motion.actuator_jacobian, not written when the ratio is 0). Returns the iterations,
    -1 when it did not converge."""
    e = G[G_PLATFORM_RADIUS]
    x, y, z, w = quat[0], quat[1], quat[2], quat[3]
    Rt = np.empty((3, 3))
    Rt[0, 0], Rt[0, 1], Rt[0, 2] = 1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)
    Rt[1, 0], Rt[1, 1], Rt[1, 2] = 2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)
    Rt[2, 0], Rt[2, 1], Rt[2, 2] = 2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)
    alpha, beta, lam, yo, zo, _ = equations.q_from_position_quaternion(G[G_BASE_RADIUS], pos[0], pos[1], pos[2],
                                                                       x, y, z, w)
    j = np.empty(5)
    nominal_joints(G, np.array([alpha, beta, lam, yo, zo]), j)
    RG, tG, W, P = np.empty((3, 3)), np.empty(3), np.empty((5, 3)), np.empty((5, 3))
    RT, Jg, res, rot = np.empty((3, 3)), np.empty((6, 5)), np.empty(6), np.empty(3)
    N, g, dj, p_out = np.empty((5, 5)), np.empty(5), np.empty(5), np.empty(3)
    iterations = -1
    for it in range(CAL_NEWTON_MAX):
        chain(cal, j, RG, tG, W, P)
        frame_pose(cal, RG, tG, p_out, RT)
        rotation_error(RT, Rt, rot)
        for a in range(3):
            res[a], res[3 + a] = p_out[a] - pos[a], e * rot[a]
        frame_jacobian(cal, W, P, p_out, e, Jg)
        # d log(R R_t^T) = J_l^-1(rot) omega = omega - rot x omega / 2 + rot x (rot x omega) / 12 (small turns):
        # with it Gauss-Newton converges quadratically on the 5-D pose set (the plain omega gives a linear rate
        # equal to the turn left)
        for i in range(5):
            w0, w1, w2 = Jg[3, i], Jg[4, i], Jg[5, i]
            c0, c1, c2 = rot[1] * w2 - rot[2] * w1, rot[2] * w0 - rot[0] * w2, rot[0] * w1 - rot[1] * w0
            d0, d1, d2 = rot[1] * c2 - rot[2] * c1, rot[2] * c0 - rot[0] * c2, rot[0] * c1 - rot[1] * c0
            Jg[3, i], Jg[4, i], Jg[5, i] = (w0 - 0.5 * c0 + d0 / 12.0, w1 - 0.5 * c1 + d1 / 12.0,
                                            w2 - 0.5 * c2 + d2 / 12.0)
        for a in range(5):
            s = 0.0
            for k in range(6):
                s -= Jg[k, a] * res[k]
            g[a] = s
            for b in range(5):
                s = 0.0
                for k in range(6):
                    s += Jg[k, a] * Jg[k, b]
                N[a, b] = s
        _, ratio = solve_square(N, g, dj, False)
        if ratio == 0.0:
            break
        size = 0.0
        for a in range(5):
            j[a] += dj[a]
            size += abs(dj[a])
        if size < CAL_NEWTON_STEP:                   # the last step: the chain follows it to first order
            nudge_chain(RG, tG, W, P, dj)
            iterations = it + 1
            break
    if iterations < 0:
        chain(cal, j, RG, tG, W, P)
    frame_pose(cal, RG, tG, p_out, RT)
    rotation_error(RT, Rt, rot)
    xb, u, row0, row1 = np.empty(3), np.empty(3), np.empty(5), np.empty(5)
    out[EQ_ACT + 0] = leg_rate_row(cal, RG, tG, W, P, 0, xb, u, row0) - cal[CAL_OFFSETS + 0]
    out[EQ_ACT + 1] = j[CAL_R2] - cal[CAL_OFFSETS + 1]
    out[EQ_ACT + 2] = leg_rate_row(cal, RG, tG, W, P, 1, xb, u, row1) - cal[CAL_OFFSETS + 2]
    out[EQ_ACT + 3] = j[CAL_ALPHA] - cal[CAL_OFFSETS + 3]
    out[EQ_ACT + 4] = j[CAL_LAMBDA] - cal[CAL_OFFSETS + 4]
    for a in range(3):
        out[EQ_POS + a] = p_out[a]
    quaternion_from_matrix(RT, out[EQ_QUAT:EQ_QUAT + 4])
    out[EQ_THETA], out[EQ_THETA + 1] = j[CAL_THETA2], j[CAL_THETA3]
    out[EQ_RES_POS] = math.sqrt((p_out[0] - pos[0]) ** 2 + (p_out[1] - pos[1]) ** 2 + (p_out[2] - pos[2]) ** 2)
    out[EQ_RES_ROT] = math.sqrt(rot[0] ** 2 + rot[1] ** 2 + rot[2] ** 2)
    out[EQ_ITERATIONS] = iterations
    out[EQ_CLOSURE] = closure_jacobian(cal, W, P, p_out, row0, row1, J) if iterations > 0 else 0.0
    return iterations


@kernel
def unit_target(target):
    """A target (7,) = position (3), quaternion xyzw (4) checked (the position finite, the quaternion unit by THE
    unit rule, rotations.is_unit) and its quaternion normalised in place. Returns False when it
    is refused (the caller's validators then say why)."""
    return finite_span(target, 0, 3) and unit_quaternion_into(target[3:7])


@warm_with((RO1, RO1, A1, A1, A2))
@kernel
def checked_inverse_pose(G, cal, target, out, J):
    """inverse_pose for target (7,) = position, quaternion xyzw after unit_target: returns its iterations, -1
    when it did not converge (or gave a value that is not finite), -2 when the target is refused (not finite, or
    not a unit quaternion)."""
    if not unit_target(target):
        return -2
    iterations = inverse_pose(G, cal, target[0:3], target[3:7], out, J)
    # inverse_pose's fields: readings and the pose reached, residuals and passive angles
    if not (finite_span(out, 0, EQ_Q) and finite_span(out, EQ_RES_POS, EQ_ITERATIONS)):
        return -1
    return iterations


@kernel
def nominal_pose(G, act, pos, quat, qn):
    """The nominal machine's pose qn (5,) with the readings act (5,), nearest a calibrated pose (pos, quat xyzw) of
    the measured frame: Newton on the nominal legs from its Z-X-Y decomposition
    (kernels.simulate.pose_from_actuators), or, if that fails, the upright nominal mode nearest it. False when
    there is none (the one rule of "the equivalent nominal pose": equivalent_pose, calibrated_tool)."""
    qn[0], qn[1], qn[2], qn[3], qn[4], _ = equations.q_from_position_quaternion(
        G[G_BASE_RADIUS], pos[0], pos[1], pos[2], quat[0], quat[1], quat[2], quat[3])
    R, o, e, a_, legs, delta, line = equations.pose_scratch()
    if pose_from_actuators(G, act, qn, R, o, e, a_, legs, delta, line):
        return True
    modes, up = np.empty((MAX_SOLUTIONS, 5)), np.empty(MAX_SOLUTIONS, np.bool_)
    _, count = nominal.assembly_modes(G, act, modes, up)
    best, best_d = -1, 1e300
    for m in range(count):
        if not up[m]:
            continue
        equations.origin_into(G[G_BASE_RADIUS], modes[m], o)
        d = (o[0] - pos[0]) ** 2 + (o[1] - pos[1]) ** 2 + (o[2] - pos[2]) ** 2
        if d < best_d:
            best, best_d = m, d
    if best < 0:
        return False
    for a in range(5):
        qn[a] = modes[best, a]
    return True


@warm_with((RO1, RO1, A1, A1, A1, A2))
@kernel
def equivalent_pose(G, cal, pos, quat, out, J):
    """A target of the calibrated machine's measured frame (pos, quat xyzw) as the nominal machine's pose with the
    same readings (what the inverse node's nominal pipeline then solves), into out (layout.EQ_*): the calibrated
    IK's part (inverse_pose; J its actuator Jacobian), then the nominal q, position and quaternion. The nominal
    pose: Newton on the nominal legs from the reached pose's Z-X-Y decomposition
    (kernels.simulate.pose_from_actuators), or, if that fails, the upright nominal mode nearest it.
    Returns TARGET_OK, TARGET_NO_IK (calibrated IK did not converge) or TARGET_NO_NOMINAL (no upright nominal
    mode)."""
    if inverse_pose(G, cal, pos, quat, out, J) < 0:
        return TARGET_NO_IK
    act, p_out = out[EQ_ACT:EQ_ACT + 5], out[EQ_POS:EQ_POS + 3]
    qn = np.empty(5)
    if not nominal_pose(G, act, p_out, out[EQ_QUAT:EQ_QUAT + 4], qn):
        return TARGET_NO_NOMINAL
    o = np.empty(3)
    equations.origin_into(G[G_BASE_RADIUS], qn, o)
    for a in range(5):
        out[EQ_Q + a] = qn[a]
    for a in range(3):
        out[EQ_NOM_POS + a] = o[a]
    x, y, z, w = equations.quaternion_from_q(qn)
    out[EQ_NOM_QUAT], out[EQ_NOM_QUAT + 1], out[EQ_NOM_QUAT + 2], out[EQ_NOM_QUAT + 3] = x, y, z, w
    if not finite_span(out, 0, EQ_CODE):
        return TARGET_NO_IK
    return TARGET_OK


@warm_with((RO1, RO1, A1, A1, A1))
@kernel
def calibrated_inverse_chain(G, cal, inp, extra, out):
    """chains.inverse_chain for a target of the calibrated machine's measured frame (inp's CI_POS, CI_QUAT), into
    out (CX_*): the equivalent nominal pose (equivalent_pose, into extra: layout.EQ_*) replaces the target
    in inp, then the nominal chain; the static efforts (Eq. 12b) are then the calibrated machine's, -J^T W with its
    actuator Jacobian (W on the platform at the measured frame's origin), and the total changes by as much. One
    call per target of the inverse node (out all zero when the equivalent pose failed: EQ_CODE says why)."""
    if not unit_target(inp[CI_POS:CI_QUAT + 4]):
        extra[EQ_CODE] = TARGET_BAD_INPUT              # the caller says why
        out[:] = 0.0
        return
    J = np.empty((6, 5))
    code = equivalent_pose(G, cal, inp[CI_POS:CI_POS + 3], inp[CI_QUAT:CI_QUAT + 4], extra, J)
    extra[EQ_CODE] = code
    if code != TARGET_OK:
        out[:] = 0.0
        return
    for a in range(3):
        inp[CI_POS + a] = extra[EQ_NOM_POS + a]
    for a in range(4):
        inp[CI_QUAT + a] = extra[EQ_NOM_QUAT + a]
    inverse_chain(G, inp, out)
    if max(extra[EQ_RES_POS], extra[EQ_RES_ROT] * G[G_PLATFORM_RADIUS]) > inp[CI_POSE_TOL]:
        extra[EQ_CODE] = TARGET_OFF_SET
    if out[CX_STATUS] != 0:
        return
    if extra[EQ_CLOSURE] == 0.0:
        extra[EQ_CODE] = TARGET_SINGULAR
        return
    for k in range(5):
        s = 0.0
        for a in range(6):
            s -= J[a, k] * inp[CI_W + a]
        out[CX_EFF + k] += s - out[CX_STATIC + k]
        out[CX_STATIC + k] = s
