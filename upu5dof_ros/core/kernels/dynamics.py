"""Inverse dynamics of the seven bodies, by virtual work (Tsai's method), written once for every path.

Each body's twist is a linear function of the platform twist V = [v; omega]; the body's inertial wrench (its
Newton-Euler wrench at the centre of mass) and its weight are mapped back through that function to a generalised
force on V (6,), and the efforts follow from J^T f = Q (J of Eq. 12a), as in statics. Bodies:
- the platform (mass, CoM offset R c^m from o, inertia R I^m R^T);
- per leg, the lower body (hinged at A_i, CoM at lower_com along u = delta_i) and the upper body (hinged at a_i, CoM
  at upper_com from a_i towards A_i), axisymmetric about u. SPS legs (1, 3) do not spin about u; the UPU leg (2)
  turns with omega = alpha_dot Z + theta_dot c, whose axial part is alpha_dot (Z . u) u.
The sixth row of J (the constraint) is the rate of a virtual prismatic joint along c between the UPU leg's upper
body and the platform, so Fc is the constraint force on the platform; the five efforts do not depend on that choice.

D, the packed mass model (core.dynamics.MassModel.packed), is laid out by the D_* offsets of kernels.layout. The pose
terms (R, e, delta, legs) come as separate arrays, not as equations.pose_scratch's tuple: the simulator's RK4 calls
these in its inner loop, and the tuple measured ~8 % slower there (docs/architecture.md "Buffers and warm-up").
"""
from __future__ import annotations

import numpy as np

from ..constants import SINGULAR_RATIO
from .equations import pose_scratch, jacobian_rows, pose_terms, velocity_bias
from .jit import A1, RO1, kernel, warm_with
from .layout import (DS_G, DS_H, DS_M, DS_MC, D_GRAVITY, D_L_MASS, D_P_COM, D_P_INERTIA, D_P_MASS, D_U_MASS, FD_ACC,
                     FD_FC, FD_RATIO, FD_SIZE, UPU_LEG)
from .linalg6 import affine_into, mat_vec_into, solve_square


@kernel
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@kernel
def _add_wrench(Q, f0, f1, f2, p0, p1, p2, t0, t1, t2):
    """Q += [f; t + p x f]: a force f at offset p from o, plus a torque t, as a generalised force on V."""
    c0, c1, c2 = _cross(p0, p1, p2, f0, f1, f2)
    Q[0] += f0
    Q[1] += f1
    Q[2] += f2
    Q[3] += t0 + c0
    Q[4] += t1 + c1
    Q[5] += t2 + c2


@kernel
def _platform(D, R, V, A, Qi, Qg):
    """The platform's inertial and gravity generalised forces (added to Qi, Qg)."""
    m = D[D_P_MASS]
    cw = np.empty(3)
    for k in range(3):
        cw[k] = R[k, 0] * D[D_P_COM] + R[k, 1] * D[D_P_COM + 1] + R[k, 2] * D[D_P_COM + 2]
    Im = np.empty((3, 3))
    Im[0, 0], Im[1, 1], Im[2, 2] = D[D_P_INERTIA], D[D_P_INERTIA + 1], D[D_P_INERTIA + 2]
    Im[0, 1] = Im[1, 0] = D[D_P_INERTIA + 3]
    Im[0, 2] = Im[2, 0] = D[D_P_INERTIA + 4]
    Im[1, 2] = Im[2, 1] = D[D_P_INERTIA + 5]
    w0, w1, w2, e0, e1, e2 = V[3], V[4], V[5], A[3], A[4], A[5]
    wb = np.empty(3)                                  # omega and epsilon in platform axes: I^m R^T (.)
    eb = np.empty(3)
    for k in range(3):
        wb[k] = R[0, k] * w0 + R[1, k] * w1 + R[2, k] * w2
        eb[k] = R[0, k] * e0 + R[1, k] * e1 + R[2, k] * e2
    Iw, Ie = np.empty(3), np.empty(3)                 # I omega, I epsilon in base axes
    for k in range(3):
        sw, se = 0.0, 0.0
        for j in range(3):
            t = 0.0
            u = 0.0
            for l in range(3):
                t += Im[j, l] * wb[l]
                u += Im[j, l] * eb[l]
            sw += R[k, j] * t
            se += R[k, j] * u
        Iw[k], Ie[k] = sw, se
    g0, g1, g2 = _cross(w0, w1, w2, Iw[0], Iw[1], Iw[2])
    tau0, tau1, tau2 = Ie[0] + g0, Ie[1] + g1, Ie[2] + g2          # Euler: I eps + omega x I omega
    x0, x1, x2 = _cross(w0, w1, w2, cw[0], cw[1], cw[2])
    y0, y1, y2 = _cross(w0, w1, w2, x0, x1, x2)
    z0, z1, z2 = _cross(e0, e1, e2, cw[0], cw[1], cw[2])
    F0, F1, F2 = m * (A[0] + z0 + y0), m * (A[1] + z1 + y1), m * (A[2] + z2 + y2)
    _add_wrench(Qi, F0, F1, F2, cw[0], cw[1], cw[2], tau0, tau1, tau2)
    _add_wrench(Qg, -m * D[D_GRAVITY], -m * D[D_GRAVITY + 1], -m * D[D_GRAVITY + 2], cw[0], cw[1], cw[2],
                0.0, 0.0, 0.0)


@kernel
def _leg(D, i, e, delta, legs, J, V, A, alpha_rate, alpha_accel, Qi, Qg):
    """Leg i's two bodies: their inertial and gravity generalised forces (added to Qi, Qg)."""
    u, r = delta[i], legs[i]
    ex, ey, ez = e[i, 0], e[i, 1], e[i, 2]
    v0, v1, v2, w0, w1, w2 = V[0], V[1], V[2], V[3], V[4], V[5]
    we0, we1, we2 = _cross(w0, w1, w2, ex, ey, ez)
    va0, va1, va2 = v0 + we0, v1 + we1, v2 + we2                     # velocity of a_i
    x0, x1, x2 = _cross(A[3], A[4], A[5], ex, ey, ez)
    y0, y1, y2 = _cross(w0, w1, w2, we0, we1, we2)
    aa0, aa1, aa2 = A[0] + x0 + y0, A[1] + x1 + y1, A[2] + x2 + y2   # acceleration of a_i
    rd = u[0] * va0 + u[1] * va1 + u[2] * va2
    ud0, ud1, ud2 = (va0 - rd * u[0]) / r, (va1 - rd * u[1]) / r, (va2 - rd * u[2]) / r
    rdd = u[0] * aa0 + u[1] * aa1 + u[2] * aa2 + r * (ud0 * ud0 + ud1 * ud1 + ud2 * ud2)
    udd0 = (aa0 - rdd * u[0] - 2.0 * rd * ud0) / r
    udd1 = (aa1 - rdd * u[1] - 2.0 * rd * ud1) / r
    udd2 = (aa2 - rdd * u[2] - 2.0 * rd * ud2) / r
    om0, om1, om2 = _cross(u[0], u[1], u[2], ud0, ud1, ud2)          # swing: u x u_dot
    al0, al1, al2 = _cross(u[0], u[1], u[2], udd0, udd1, udd2)
    axial_inertia = 0.0
    zu = 0.0
    if i == UPU_LEG:                                  # spin alpha_dot (Z . u) about u, and its rate
        zu = u[2]
        s = alpha_rate * zu
        sd = alpha_accel * zu + alpha_rate * ud2
        om0, om1, om2 = om0 + s * u[0], om1 + s * u[1], om2 + s * u[2]
        al0, al1, al2 = al0 + sd * u[0] + s * ud0, al1 + sd * u[1] + s * ud1, al2 + sd * u[2] + s * ud2
        axial_inertia = 1.0
    gi0 = gi1 = gi2 = 0.0                             # d(power)/d(v_a): inertial and gravity parts
    gg0 = gg1 = gg2 = 0.0
    tu = 0.0                                          # axial torque (UPU spin)
    for body in range(2):
        at = D_L_MASS if body == 0 else D_U_MASS
        m, c, It, Ia = D[at], D[at + 1], D[at + 2], D[at + 3] * axial_inertia
        if body == 0:                                 # CoM at A + c u: velocity (c / r)(v_a - rd u)
            k_ax, k_tr = 0.0, c / r
            ac0, ac1, ac2 = c * udd0, c * udd1, c * udd2
        else:                                         # CoM at A + (r - c) u
            k_ax, k_tr = 1.0, (r - c) / r
            ac0 = rdd * u[0] + 2.0 * rd * ud0 + (r - c) * udd0
            ac1 = rdd * u[1] + 2.0 * rd * ud1 + (r - c) * udd1
            ac2 = rdd * u[2] + 2.0 * rd * ud2 + (r - c) * udd2
        wu = om0 * u[0] + om1 * u[1] + om2 * u[2]
        au = al0 * u[0] + al1 * u[1] + al2 * u[2]
        Iw0, Iw1, Iw2 = (It * om0 + (Ia - It) * wu * u[0], It * om1 + (Ia - It) * wu * u[1],
                         It * om2 + (Ia - It) * wu * u[2])
        g0, g1, g2 = _cross(om0, om1, om2, Iw0, Iw1, Iw2)
        t0 = It * al0 + (Ia - It) * au * u[0] + g0
        t1 = It * al1 + (Ia - It) * au * u[1] + g1
        t2 = It * al2 + (Ia - It) * au * u[2] + g2
        F0, F1, F2 = m * ac0, m * ac1, m * ac2
        Fu = F0 * u[0] + F1 * u[1] + F2 * u[2]
        c0, c1, c2 = _cross(t0, t1, t2, u[0], u[1], u[2])            # tau . (u x v_a) / r = v_a . (tau x u) / r
        gi0 += k_ax * Fu * u[0] + k_tr * (F0 - Fu * u[0]) + c0 / r
        gi1 += k_ax * Fu * u[1] + k_tr * (F1 - Fu * u[1]) + c1 / r
        gi2 += k_ax * Fu * u[2] + k_tr * (F2 - Fu * u[2]) + c2 / r
        tu += t0 * u[0] + t1 * u[1] + t2 * u[2]
        G0, G1, G2 = -m * D[D_GRAVITY], -m * D[D_GRAVITY + 1], -m * D[D_GRAVITY + 2]
        Gu = G0 * u[0] + G1 * u[1] + G2 * u[2]
        gg0 += k_ax * Gu * u[0] + k_tr * (G0 - Gu * u[0])
        gg1 += k_ax * Gu * u[1] + k_tr * (G1 - Gu * u[1])
        gg2 += k_ax * Gu * u[2] + k_tr * (G2 - Gu * u[2])
    for g0, g1, g2, Q, spin in ((gi0, gi1, gi2, Qi, tu * zu), (gg0, gg1, gg2, Qg, 0.0)):
        _add_wrench(Q, g0, g1, g2, ex, ey, ez, 0.0, 0.0, 0.0)         # v_a = v + omega x e_i
        if i == UPU_LEG:                              # the leg's a_2 is the platform's less the virtual slide
            cg = g0 * J[5, 0] + g1 * J[5, 1] + g2 * J[5, 2]          # c . g (row 6 of J starts with c)
            for j in range(6):
                Q[j] += spin * J[3, j] - cg * J[5, j]


@kernel
def generalised_forces(D, R, e, delta, legs, J, V, A, alpha_rate, alpha_accel, Qi, Qg):
    """Qi, Qg (6,): the inertial and the gravity generalised forces on the platform twist, all seven bodies."""
    for j in range(6):
        Qi[j] = 0.0
        Qg[j] = 0.0
    _platform(D, R, V, A, Qi, Qg)
    for i in range(3):
        _leg(D, i, e, delta, legs, J, V, A, alpha_rate, alpha_accel, Qi, Qg)


@kernel
def dynamic_efforts(D, R, e, delta, legs, J, V, A, alpha_rate, alpha_accel, inertial, gravity):
    """The inertial and gravity parts of [Fa1 Fa2 Fa3 T_alpha T_lambda Fc]: J^T f = Q for each (like Eq. 12b)."""
    Qi, Qg = np.empty(6), np.empty(6)
    generalised_forces(D, R, e, delta, legs, J, V, A, alpha_rate, alpha_accel, Qi, Qg)
    solve_square(J, Qi, inertial, True)
    solve_square(J, Qg, gravity, True)


# actuator_terms' output is laid out by DS_* in kernels.layout.


@kernel
def actuator_terms(D, R, e, delta, legs, J, bias, V, out):
    """M(q), h(q, v) and gravity so that efforts = M a_act + h + gravity + static, a_act the actuator accelerations
    (five; the constraint row of J A + bias is zero). Column k of M: J^-T MV A_k with J A_k = e_k (twist_mass_matrix:
    the inertial efforts at rest for a_act = e_k)."""
    inertial, gravity, rhs, A, Qi = np.empty(6), np.empty(6), np.empty(6), np.empty(6), np.empty(6)
    MV = np.empty((6, 6))
    twist_mass_matrix(D, R, e, delta, legs, J, MV)
    for k in range(5):
        for j in range(6):
            rhs[j] = 1.0 if j == k else 0.0
        solve_square(J, rhs, A, False)
        mat_vec_into(MV, A, 6, Qi)
        solve_square(J, Qi, inertial, True)
        for j in range(5):
            out[DS_M + 5 * j + k] = inertial[j]
        out[DS_MC + k] = inertial[5]
    for j in range(6):
        rhs[j] = -bias[j]
    solve_square(J, rhs, A, False)                    # the acceleration with a_act = 0
    alpha_rate = J[3, 3] * V[3] + J[3, 4] * V[4] + J[3, 5] * V[5]
    dynamic_efforts(D, R, e, delta, legs, J, V, A, alpha_rate, 0.0, inertial, gravity)
    for j in range(6):
        out[DS_H + j] = inertial[j]
        out[DS_G + j] = gravity[j]


@warm_with((RO1, RO1, A1, A1, A1))
@kernel
def actuator_chain(G, D, q, V, out):
    """actuator_terms at pose q with admissible twist V, from the pose up (pose_terms, J, V^T H V), into out
    (DS_*): one call."""
    R, o, e, a, legs, delta, line = pose_scratch()
    J, bias = np.empty((6, 6)), np.empty(6)
    pose_terms(G, q, R, o, e, a, legs, delta, line)
    jacobian_rows(q, e, delta, line, J)
    velocity_bias(G, q, e, delta, legs, line, V, bias)
    actuator_terms(D, R, e, delta, legs, J, bias, V, out)


@kernel
def twist_mass_matrix(D, R, e, delta, legs, J, MV):
    """MV (6x6): the inertial generalised force of unit platform accelerations at rest, Qi = MV A (V = 0)."""
    A, Qi, Qg, zero = np.empty(6), np.empty(6), np.empty(6), np.zeros(6)
    for j in range(6):
        for k in range(6):
            A[k] = 1.0 if k == j else 0.0
        generalised_forces(D, R, e, delta, legs, J, zero, A, 0.0, J[3, j], Qi, Qg)
        for k in range(6):
            MV[k, j] = Qi[k]


@kernel
def forward_dynamics(D, R, e, delta, legs, J, bias, V, tau, W, acc):
    """Actuator accelerations acc (5,) under efforts tau (5,) and the external wrench W at o, at a pose with
    admissible twist V (J V = [rates; 0]) and bias = V^T H V. The platform acceleration A and Fc solve
        MV A + Qv + Qg - W = J^T [tau; Fc],   J[5] A + bias[5] = 0     (the inverse dynamics, read backwards)
    with Qv the velocity products (A = 0); then acc = J[:5] A + bias[:5]. Returns the Hadamard ratio of the system
    (below SINGULAR_RATIO: singular, acc left at zero) and Fc."""
    K, rhs, x = np.empty((7, 7)), np.empty(7), np.empty(7)
    MV = np.empty((6, 6))
    twist_mass_matrix(D, R, e, delta, legs, J, MV)
    Qv, Qg, zero = np.empty(6), np.empty(6), np.zeros(6)
    alpha_rate = J[3, 3] * V[3] + J[3, 4] * V[4] + J[3, 5] * V[5]
    generalised_forces(D, R, e, delta, legs, J, V, zero, alpha_rate, bias[3], Qv, Qg)
    for i in range(6):
        s = W[i] - Qv[i] - Qg[i]
        for k in range(5):
            s += J[k, i] * tau[k]
        rhs[i] = s
        for j in range(6):
            K[i, j] = MV[i, j]
        K[i, 6] = -J[5, i]
        K[6, i] = J[5, i]
    K[6, 6] = 0.0
    rhs[6] = -bias[5]
    det, ratio = solve_square(K, rhs, x, False)
    affine_into(J, x, bias, 5, acc)
    if not ratio >= SINGULAR_RATIO:
        for k in range(5):
            acc[k] = 0.0
    return ratio, x[6]


@warm_with((RO1, RO1, A1, A1, A1, A1, A1))
@kernel
def forward_dynamics_chain(G, D, q, V, tau, W, out):
    """forward_dynamics at pose q with admissible twist V, from the pose up, into out (FD_*: the actuator
    accelerations, Fc, the Hadamard ratio)."""
    R, o, e, a, legs, delta, line = pose_scratch()
    J, bias = np.empty((6, 6)), np.empty(6)
    pose_terms(G, q, R, o, e, a, legs, delta, line)
    jacobian_rows(q, e, delta, line, J)
    velocity_bias(G, q, e, delta, legs, line, V, bias)
    for k in range(FD_SIZE):
        out[k] = 0.0
    out[FD_RATIO], out[FD_FC] = forward_dynamics(D, R, e, delta, legs, J, bias, V, tau, W, out[FD_ACC:FD_ACC + 5])
