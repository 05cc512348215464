"""One servo period of jogging (core.jog has the rules and the typed face): the twist made admissible, the drives'
rates it asks scaled uniformly to the velocity limits, the conditioning and the braking curves of the stroke and
angle limits, ramped within the acceleration limits, and the pose moved by their twist."""
from __future__ import annotations

import math

import numpy as np

from .jit import A1, A2, BOOL, FLOAT, kernel, warm_with
from .layout import (JOG_ACCELERATION, JOG_CONDITION, JOG_LIMIT, JOG_VELOCITY, JP_A_LIM, JP_BETA, JP_C_MAX, JP_DT,
                     JP_LOWER, JP_MARGIN, JP_SLACK, JP_SLOWDOWN, JP_UPPER, JP_V_LIM)
from .linalg6 import mat_vec_into, solve_square

# The kernel's parameters come packed (JP_* of kernels.layout: the limits, the period, the slowdown, fixed for a
# jogger), its return value is the JOG_* bits (what bound the step).


@warm_with((FLOAT, FLOAT, FLOAT, FLOAT))
@kernel
def braking_speed(d, a, dt, slack):
    """The largest speed from which steps of dt, each slower by slack a dt, stop within d: v^2 / (2 a') + v dt / 2
    = d with a' = slack a (the discrete sqrt(2 a d))."""
    if d <= 0.0:
        return 0.0
    a = a * slack
    return a * (-0.5 * dt + math.sqrt(0.25 * dt * dt + 2.0 * d / a))


@warm_with((A1, A1, A2, A1, FLOAT, A1, A1, BOOL, A1, A1, A1))
@kernel
def jog_kernel(P, q, J, act, condition, prev, twist, has_twist, q_out, V_out, rates_out):
    """The step from pose q (J, actuator positions act and the condition number there, the previous rates prev)
    towards twist (if has_twist) under the parameters P (JP_*), into q_out (5), V_out (6), rates_out (5); returns
    the JOG_* bits of what bound it."""
    dt, slowdown, c_max = P[JP_DT], P[JP_SLOWDOWN], P[JP_C_MAX]
    lower, upper, v_lim, a_lim = P[JP_LOWER:JP_LOWER + 5], P[JP_UPPER:JP_UPPER + 5], P[JP_V_LIM:JP_V_LIM + 5], \
        P[JP_A_LIM:JP_A_LIM + 5]
    beta_lo, beta_hi, margin, slack = P[JP_BETA], P[JP_BETA + 1], P[JP_MARGIN], P[JP_SLACK]
    flags = 0
    desired = np.zeros(5)
    rhs = np.zeros(6)
    ca, sa, cb, sb = math.cos(q[0]), math.sin(q[0]), math.cos(q[1]), math.sin(q[1])
    if has_twist:
        V = twist.copy()
        residual = 0.0
        for j in range(6):
            residual += J[5, j] * V[j]
        V[0] -= residual / J[5, 0]                      # admissible: omega, v_y, v_z kept (the 'project' rule)
        mat_vec_into(J, V, 5, desired)
        factor = 1.0
        for i in range(5):
            if abs(desired[i]) > v_lim[i]:
                factor = min(factor, v_lim[i] / abs(desired[i]))
                flags |= JOG_VELOCITY
        if condition > slowdown:
            factor *= max(0.0, (c_max - condition) / (c_max - slowdown)) if c_max > slowdown else 0.0
            flags |= JOG_CONDITION
        brake = 1.0
        for i in range(5):
            r = desired[i] * factor
            if r != 0.0:
                d = (upper[i] - act[i] if r > 0.0 else act[i] - lower[i]) - margin
                brake = min(brake, braking_speed(d, a_lim[i], dt, slack) / abs(r))
        if factor > 0.0:                                 # beta: no drive sets it; the angles' smaller acceleration
            for i in range(5):
                rhs[i] = desired[i] * factor
            Vs = np.zeros(6)
            solve_square(J, rhs, Vs, False)
            beta_rate = Vs[3] * ca + Vs[4] * sa
            if beta_rate != 0.0:
                d = (beta_hi - q[1] if beta_rate > 0.0 else q[1] - beta_lo) - margin
                brake = min(brake, braking_speed(d, min(a_lim[3], a_lim[4]), dt, slack) / abs(beta_rate))
        if brake < 1.0:
            flags |= JOG_LIMIT
        for i in range(5):
            desired[i] *= factor * brake
    ramp = 1.0
    for i in range(5):
        change = abs(desired[i] - prev[i])
        if change > a_lim[i] * dt:
            ramp = min(ramp, a_lim[i] * dt / change)
            flags |= JOG_ACCELERATION
    for i in range(5):
        rates_out[i] = prev[i] + ramp * (desired[i] - prev[i])
        rhs[i] = rates_out[i]
    rhs[5] = 0.0
    solve_square(J, rhs, V_out, False)                   # V = J^-1 [w; 0] (Eq. 12a)
    wx, wy, wz = V_out[3], V_out[4], V_out[5]
    beta_dot = wx * ca + wy * sa                         # omega = Z alpha_dot + X1 beta_dot + y lambda_dot (10a)
    lambda_dot = (wy * ca - wx * sa) / cb
    alpha_dot = wz - sb * lambda_dot
    q_out[0] = q[0] + alpha_dot * dt
    q_out[1] = q[1] + beta_dot * dt
    q_out[2] = q[2] + lambda_dot * dt
    q_out[3] = q[3] + V_out[1] * dt
    q_out[4] = q[4] + V_out[2] * dt
    return flags
