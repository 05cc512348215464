"""The simulated machine, compiled: pose from actuators by Newton tracking, forward dynamics, drive servo, hard
stops and a fixed-step RK4 integrator, n steps per call. core.simulation wraps it (pack_parameters, CommandRows,
run_steps -> StepOutput); nothing else calls it.

State: actuator positions x = (r1, r2, r3, alpha, lambda) and rates v. Each right-hand-side evaluation finds the pose
q with alpha = x[3], lambda = x[4] and (beta, Yo, Zo) by Newton from the previous pose (the tracking FK's polish
step, so the assembly mode is kept), then the accelerations from kernels.dynamics.forward_dynamics.

Buffers (kernels.layout): S, the packed parameters, by the SP_* offsets; commands come sampled at half steps
(t, t + h/2, ...), C (2 n + 1, SC_SIZE) with rows [position reference (5), velocity reference (5), feed-forward
effort (5)] at SC_POS, SC_VEL, SC_EFF; the output by SO_*, its status one of SIM_*. Hard stops (limits of r1..r3,
alpha, lambda) are inelastic: a state past a limit is put back on it, and a rate into it is removed by an impulse
through the mass matrix (the other actuators feel it).
"""
from __future__ import annotations

import math

import numpy as np

from ..constants import HALF_PI_DOMAIN, SIM_CONDITION_EVERY, SIM_NEWTON_ITERATIONS, SIM_NEWTON_TOL, SINGULAR_RATIO
from .dynamics import forward_dynamics
from .equations import pose_scratch, jacobian_rows, pose_terms, velocity_bias
from .jit import A1, A2, INT, RO1, kernel, warm_with
from .layout import (SC_EFF, SC_POS, SC_VEL, SIM_ILL_CONDITIONED, SIM_NONFINITE, SIM_NO_POSE, SIM_OK, SIM_SINGULAR,
                     SO_COND, SO_CONTACT, SO_EFFORT, SO_STATUS, SO_STEPS, SP_H, SP_HI, SP_KD, SP_KP, SP_LO, SP_MAX,
                     SP_MAX_COND)
from .linalg6 import condition_number, solve_square



@kernel
def pose_from_actuators(G, x, q, R, o, e, a, legs, delta, line):
    """q (in place, from its current value) with alpha = x[3], lambda = x[4] and legs r(q) = x[0:3]: Newton on
    (beta, Yo, Zo). Leaves the pose terms of the final q in R .. line. True when converged."""
    q[0], q[2] = x[3], x[4]
    P, F, dy = np.empty((3, 3)), np.empty(3), np.empty(3)
    ca, sa = math.cos(q[0]), math.sin(q[0])
    ta = sa / ca
    for _ in range(SIM_NEWTON_ITERATIONS):
        if not (abs(q[1]) < HALF_PI_DOMAIN and pose_terms(G, q, R, o, e, a, legs, delta, line) == 0):
            return False
        worst = 0.0
        for i in range(3):
            F[i] = legs[i] - x[i]
            worst = max(worst, abs(F[i]))
            ex, ey, ez = e[i, 0], e[i, 1], e[i, 2]
            P[i, 0] = delta[i, 0] * sa * ez - delta[i, 1] * ca * ez + delta[i, 2] * (ca * ey - sa * ex)  # c x e_i
            P[i, 1] = -delta[i, 0] * ta + delta[i, 1]                                                  # d o / d Yo
            P[i, 2] = delta[i, 2]
        if worst <= SIM_NEWTON_TOL * (1.0 + abs(x[0])):
            return True
        solve_square(P, F, dy, False)
        q[1] -= dy[0]
        q[3] -= dy[1]
        q[4] -= dy[2]
    return False


@kernel
def _accelerations(G, D, S, W, x, v, q, cmd, tau, acc):
    """acc (5,) at state (x, v) with command row cmd: the servo's efforts (saturated, into tau). Returns a SIM_*
    status."""
    R, o, e, a, legs, delta, line = pose_scratch()
    J, bias = np.empty((6, 6)), np.empty(6)
    if not pose_from_actuators(G, x, q, R, o, e, a, legs, delta, line):
        return SIM_NO_POSE
    jacobian_rows(q, e, delta, line, J)
    rhs, V = np.zeros(6), np.empty(6)
    for k in range(5):
        rhs[k] = v[k]
    det, ratio = solve_square(J, rhs, V, False)
    if not ratio >= SINGULAR_RATIO:
        return SIM_SINGULAR
    velocity_bias(G, q, e, delta, legs, line, V, bias)
    for k in range(5):
        u = S[SP_KP + k] * (cmd[SC_POS + k] - x[k]) + S[SP_KD + k] * (cmd[SC_VEL + k] - v[k]) + cmd[SC_EFF + k]
        limit = S[SP_MAX + k]
        tau[k] = min(limit, max(-limit, u))
    ratio, fc = forward_dynamics(D, R, e, delta, legs, J, bias, V, tau, W, acc)
    if not ratio >= SINGULAR_RATIO:
        return SIM_SINGULAR
    for k in range(5):
        if not math.isfinite(acc[k]):
            return SIM_NONFINITE
    return SIM_OK


@kernel
def _stop_impact(D, R, e, delta, legs, line, q, ys, j):
    """The impulse along actuator j that brings its rate to zero: dv = -M^-1 e_j v_j / (M^-1)_jj, with M^-1 e_j the
    accelerations' response to a unit effort on j (two forward_dynamics calls at rest, so gravity cancels)."""
    J = np.empty((6, 6))
    jacobian_rows(q, e, delta, line, J)
    zero6, zero5, unit = np.zeros(6), np.zeros(5), np.zeros(5)
    unit[j] = 1.0
    a0, a1 = np.empty(5), np.empty(5)
    r0, _ = forward_dynamics(D, R, e, delta, legs, J, zero6, zero6, zero5, zero6, a0)
    r1, _ = forward_dynamics(D, R, e, delta, legs, J, zero6, zero6, unit, zero6, a1)
    if not (r0 >= SINGULAR_RATIO and r1 >= SINGULAR_RATIO) or not a1[j] - a0[j] > 0.0:
        ys[5 + j] = 0.0                               # no usable response: stop the one rate
        return
    scale = ys[5 + j] / (a1[j] - a0[j])
    for k in range(5):
        ys[5 + k] -= scale * (a1[k] - a0[k])


@kernel
def condition_at(G, q):
    """The unit-free condition number of J at pose q (inf when not computable)."""
    R, o, e, a, legs, delta, line = pose_scratch()
    J = np.empty((6, 6))
    if pose_terms(G, q, R, o, e, a, legs, delta, line) != 0:
        return math.inf
    jacobian_rows(q, e, delta, line, J)
    return condition_number(G[1], J)


@warm_with((RO1, RO1, A1, A1, A1, A1, A2, INT, A1))
@kernel
def simulate_steps(G, D, S, W, y, q, C, n, out):
    """Up to n RK4 steps of h = S[SP_H] from state y = [x (5), v (5)] (in place) and pose guess q (in place), with
    commands C sampled at half steps. Stops when the condition number (checked every SIM_CONDITION_EVERY steps and at
    the first) is above S[SP_MAX_COND], or at any failure (J singular in a stage, pose tracking lost, non-finite
    accelerations), leaving y and q at the last good state; out is laid out by SO_* (status, steps done, the efforts
    applied at the last step, the contact per actuator during the call, the condition number at the last step's
    start). Returns the status (SIM_*)."""
    h = S[SP_H]
    k1, k2, k3, k4 = np.empty(10), np.empty(10), np.empty(10), np.empty(10)
    ys, tau, scratch, contact, c_any = np.empty(10), np.empty(5), np.empty(5), np.empty(5), np.zeros(5)
    qs = q.copy()
    out[SO_STATUS] = SIM_OK
    done = 0
    for s in range(n):
        if s % SIM_CONDITION_EVERY == 0:
            cond = condition_at(G, q)
            out[SO_COND] = cond
            if not cond <= S[SP_MAX_COND]:
                out[SO_STATUS] = SIM_ILL_CONDITIONED
                break
        status = SIM_OK
        for stage in range(4):
            if stage == 0:
                for j in range(10):
                    ys[j] = y[j]
                row = 2 * s
            else:
                f = 1.0 if stage == 3 else 0.5
                prev = k1 if stage == 1 else (k2 if stage == 2 else k3)
                for j in range(10):
                    ys[j] = y[j] + f * h * prev[j]
                row = 2 * s + (2 if stage == 3 else 1)
            k = k1 if stage == 0 else (k2 if stage == 1 else (k3 if stage == 2 else k4))
            for j in range(5):
                k[j] = ys[5 + j]
            status = _accelerations(G, D, S, W, ys[0:5], ys[5:10], qs, C[row], tau if stage == 0 else scratch,
                                    k[5:10])
            if status != SIM_OK:
                break
        if status != SIM_OK:
            out[SO_STATUS] = status
            break
        for j in range(10):
            ys[j] = y[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
        for j in range(5):                            # hard stops: back onto the limit ...
            contact[j] = 1.0 if ys[j] > S[SP_HI + j] else (-1.0 if ys[j] < S[SP_LO + j] else 0.0)
            if contact[j] != 0.0:
                ys[j] = S[SP_HI + j] if contact[j] > 0.0 else S[SP_LO + j]
                c_any[j] = contact[j]
        # the pose of the new state, tracked from the last stage's
        R, o, e, a, legs, delta, line = pose_scratch()
        if not pose_from_actuators(G, ys[0:5], qs, R, o, e, a, legs, delta, line):
            out[SO_STATUS] = SIM_NO_POSE
            break
        for j in range(5):                            # ... and an inelastic impact if still moving into it
            if contact[j] * ys[5 + j] > 0.0:
                _stop_impact(D, R, e, delta, legs, line, qs, ys, j)
        for j in range(10):
            y[j] = ys[j]
        for j in range(5):
            q[j] = qs[j]
        done += 1
        for j in range(5):
            out[SO_EFFORT + j] = tau[j]
    out[SO_STEPS] = done
    for j in range(5):
        out[SO_CONTACT + j] = c_any[j]
    return out[SO_STATUS]
