"""Forward displacement for one actuator vector: every real assembly mode (see core.forward for the reduction).

With alpha, lambda, r2 fixed, a2 = A2 + r2 (cos(theta) u + sin(theta) Z) and o = a2 - e y(beta); the leg-1 and
leg-3 equations are a_i(beta) + b_i(beta) cos(theta) + d_i(beta) sin(theta) = 0, with a_i, b_i, d_i linear in
(1, cos beta, sin beta) (`leg_coefficients`). Cramer's rule and cos^2 + sin^2 = 1 leave g(beta), a trigonometric
polynomial of degree 3: FK_SAMPLES samples give its coefficients exactly, z^3 g(z) (z = e^{i beta}) is a degree-6
polynomial whose roots come from the Aberth-Ehrlich iteration, and each root near the unit circle is polished by
Newton on the two leg equations and verified by the inverse-displacement round trip.
"""
from __future__ import annotations

import math

import numpy as np

from ..constants import (CIRCLE_TOL, CONTINUUM_TOL, FK_CONTINUUM, FK_DEPENDENT, FK_NEWTON_ACCEPT, FK_NEWTON_ITERATIONS,
                         FK_NEWTON_STOP, FK_NONE, FK_OK, FK_SAMPLES, HALF_PI_DOMAIN, MAX_SOLUTIONS, ROUND_TRIP_TOL,
                         SAME_MODE)
from .equations import pose_scratch, pose_distance, pose_terms
from .layout import G_A, G_BASE_RADIUS, G_BASE_SIDE, G_M, G_PLATFORM_RADIUS, G_PLATFORM_SIDE
from .jit import A1, A2, B1, RO1, kernel, warm_with


@kernel
def leg_coefficients(G, act, C):
    """C (2, 8): for legs 1 and 3, (k0, a1, a2, b0, b1, b2, d1, d2) with a = k0 + a1 cb + a2 sb, b = b0 + b1 cb
    + b2 sb, d = d1 cb + d2 sb (cb, sb of beta)."""
    r2, ca, sa, cl, sl = act[1], math.cos(act[3]), math.sin(act[3]), math.cos(act[4]), math.sin(act[4])
    for n in range(2):
        i = 2 * n
        B0 = G[G_A + 3] - G[G_A + 3 * i]                       # A2 - A_i in the Rz(alpha) frame
        B1 = G[G_A + 4] - G[G_A + 3 * i + 1]
        Bx, By = ca * B0 + sa * B1, -sa * B0 + ca * B1
        m0 = G[G_M + 3 * i] - G[G_M + 3]                       # a_i^m - a_2^m, then Ry(lambda) of it
        m1 = G[G_M + 3 * i + 1] - G[G_M + 4]
        m2 = G[G_M + 3 * i + 2] - G[G_M + 5]
        px, py, pz = cl * m0 + sl * m2, m1, -sl * m0 + cl * m2
        C[n, 0] = (G[G_BASE_SIDE] * G[G_BASE_SIDE] + r2 * r2 + G[G_PLATFORM_SIDE] * G[G_PLATFORM_SIDE] - act[i] * act[i]
                   + 2.0 * Bx * px)
        C[n, 1], C[n, 2] = 2.0 * By * py, -2.0 * By * pz
        C[n, 3], C[n, 4], C[n, 5] = 2.0 * r2 * By, 2.0 * r2 * py, -2.0 * r2 * pz
        C[n, 6], C[n, 7] = 2.0 * r2 * pz, 2.0 * r2 * py


@kernel
def _abd(C, n, cb, sb):
    return (C[n, 0] + C[n, 1] * cb + C[n, 2] * sb, C[n, 3] + C[n, 4] * cb + C[n, 5] * sb,
            C[n, 6] * cb + C[n, 7] * sb)


@kernel
def _dabd(C, n, cb, sb):
    return -C[n, 1] * sb + C[n, 2] * cb, -C[n, 4] * sb + C[n, 5] * cb, -C[n, 6] * sb + C[n, 7] * cb


@kernel
def _cramer(C, cb, sb):
    """(num_c, num_s, det) of b_i c + d_i s = -a_i (legs 1, 3) at beta."""
    a1, b1, d1 = _abd(C, 0, cb, sb)
    a3, b3, d3 = _abd(C, 1, cb, sb)
    return d1 * a3 - a1 * d3, b3 * a1 - b1 * a3, b1 * d3 - b3 * d1


@kernel
def eliminant(C, beta):
    """(g(beta), the scale of its terms) with g = num_c^2 + num_s^2 - det^2: zero exactly at the FK solutions."""
    nc, ns, det = _cramer(C, math.cos(beta), math.sin(beta))
    return nc * nc + ns * ns - det * det, nc * nc + ns * ns + det * det


@kernel
def _initial_roots(a, n, roots):
    """Starting points of the Aberth iteration (Bini): on circles whose radii come from the Newton polygon of
    the coefficients (the upper convex hull of (i, log|a_i|)), so each circle starts near its roots' modulus."""
    lg = np.empty(n + 1)
    for i in range(n + 1):                                  # coefficient of z^i is a[n - i]
        m = abs(a[n - i])
        lg[i] = math.log(m) if m > 0.0 else -1e300
    hull = np.empty(n + 1, dtype=np.int64)
    h = 0
    for i in range(n + 1):
        while h >= 2 and (lg[hull[h - 1]] - lg[hull[h - 2]]) * (i - hull[h - 2]) <= \
                (lg[i] - lg[hull[h - 2]]) * (hull[h - 1] - hull[h - 2]):
            h -= 1
        hull[h] = i
        h += 1
    k = 0
    for j in range(h - 1):
        m = hull[j + 1] - hull[j]
        u = math.exp(min(700.0, max(-700.0, (lg[hull[j]] - lg[hull[j + 1]]) / m)))
        for t in range(m):
            phi = 2.0 * math.pi * t / m + 2.0 * math.pi * j / n + 0.4
            roots[k] = complex(u * math.cos(phi), u * math.sin(phi))
            k += 1


@kernel
def polynomial_roots(c, lo, n, roots):
    """The n roots of sum_k c[lo + k] z^(n - k) (complex, highest power first; c[lo] != 0) into roots[0:n]:
    Aberth-Ehrlich iteration; a root is final once |p(z)| is at the rounding level of Horner's scheme."""
    a = np.empty(n + 1, dtype=np.complex128)
    absa = np.empty(n + 1)
    for k in range(n + 1):
        a[k] = c[lo + k] / c[lo]
        absa[k] = abs(a[k])
    _initial_roots(a, n, roots)
    done = np.zeros(n, dtype=np.bool_)
    for _it in range(100):
        active = 0
        for k in range(n):
            if done[k]:
                continue
            zr, zi = roots[k].real, roots[k].imag
            az = math.sqrt(zr * zr + zi * zi)
            pr, pi, dr, di, bound = a[0].real, a[0].imag, 0.0, 0.0, absa[0]
            for j in range(1, n + 1):                       # Horner for p and p' in real arithmetic
                dr, di = dr * zr - di * zi + pr, dr * zi + di * zr + pi
                pr, pi = pr * zr - pi * zi + a[j].real, pr * zi + pi * zr + a[j].imag
                bound = bound * az + absa[j]
            if math.sqrt(pr * pr + pi * pi) <= 8e-16 * bound:
                done[k] = True
                continue
            active += 1
            dd = dr * dr + di * di
            if dd == 0.0:
                roots[k] = complex(zr + 1e-8 * (1.0 + az), zi)
                continue
            rr, ri = (pr * dr + pi * di) / dd, (pi * dr - pr * di) / dd     # ratio = p / p'
            sr, si = 0.0, 0.0
            for j in range(n):
                if j != k:
                    ur, ui = zr - roots[j].real, zi - roots[j].imag
                    uu = ur * ur + ui * ui
                    if uu > 0.0:
                        sr += ur / uu                              # 1 / u = conj(u) / |u|^2
                        si -= ui / uu
            er, ei = 1.0 - (rr * sr - ri * si), -(rr * si + ri * sr)      # 1 - ratio * s
            ee = er * er + ei * ei
            if ee > 0.0:
                wr, wi = (rr * er + ri * ei) / ee, (ri * er - rr * ei) / ee
            else:
                wr, wi = rr, ri
            roots[k] = complex(zr - wr, zi - wi)
            if math.sqrt(wr * wr + wi * wi) <= 1e-16 * az:
                done[k] = True
        if active == 0:
            break


@kernel
def _newton(C, beta, theta, tol):
    """Newton on the two leg equations from (beta, theta); stops once max |f_i| <= tol. Returns beta, theta, res."""
    res = math.inf
    for it in range(FK_NEWTON_ITERATIONS + 1):
        cb, sb, ct, st = math.cos(beta), math.sin(beta), math.cos(theta), math.sin(theta)
        a1, b1, d1 = _abd(C, 0, cb, sb)
        a3, b3, d3 = _abd(C, 1, cb, sb)
        f1, f3 = a1 + b1 * ct + d1 * st, a3 + b3 * ct + d3 * st
        res = max(abs(f1), abs(f3))
        if res <= tol or it == FK_NEWTON_ITERATIONS:
            break
        da1, db1, dd1 = _dabd(C, 0, cb, sb)
        da3, db3, dd3 = _dabd(C, 1, cb, sb)
        fb1, fb3 = da1 + db1 * ct + dd1 * st, da3 + db3 * ct + dd3 * st
        ft1, ft3 = -b1 * st + d1 * ct, -b3 * st + d3 * ct
        det = fb1 * ft3 - fb3 * ft1
        if det == 0.0:
            break
        beta -= (ft3 * f1 - ft1 * f3) / det
        theta -= (-fb3 * f1 + fb1 * f3) / det
    return beta, theta, res


@warm_with((RO1, A1, A2, B1))
@kernel
def assembly_modes(G, act, out_q, out_upright):
    """Every real assembly mode of actuators act = (r1, r2, r3, alpha, lambda), sorted by beta, into out_q (6, 5)
    and out_upright (6,) (|beta| < pi/2: the pose domain). Returns (status code FK_*, number of modes)."""
    C = np.empty((2, 8))
    leg_coefficients(G, act, C)
    g = np.empty(FK_SAMPLES)
    scale, gmax = 0.0, 0.0
    for k in range(FK_SAMPLES):
        g[k], sk = eliminant(C, 2.0 * math.pi * k / FK_SAMPLES)
        scale = max(scale, sk)
        gmax = max(gmax, abs(g[k]))
    if gmax <= CONTINUUM_TOL * max(scale, 1e-300):
        return FK_CONTINUUM, 0
    poly = np.empty(7, dtype=np.complex128)          # z^3 g(z) = sum_m c_m z^(m + 3), c_-m = conj(c_m)
    for m in range(4):
        cm = 0.0 + 0.0j
        for k in range(FK_SAMPLES):
            phi = -2.0 * math.pi * m * k / FK_SAMPLES
            cm += g[k] * complex(math.cos(phi), math.sin(phi))
        cm /= FK_SAMPLES
        poly[3 - m] = cm
        poly[3 + m] = cm.conjugate()
    biggest = 0.0
    for k in range(7):
        biggest = max(biggest, abs(poly[k]))
    lo, hi = 0, 6
    while hi > lo and abs(poly[lo]) <= 1e-12 * biggest:
        lo += 1                                      # symmetric: drop both ends
        hi -= 1
    roots = np.empty(6, dtype=np.complex128)
    nroots = hi - lo
    if nroots > 0:
        polynomial_roots(poly, lo, nroots, roots)
    kscale = 0.0
    for n in range(2):
        for j in range(8):
            kscale = max(kscale, abs(C[n, j]))
    pose = pose_scratch()
    q = np.empty(5)
    thetas = np.empty(3)
    leg_scale = max(1.0, act[0], act[1], act[2])
    count = 0
    for k in range(nroots):
        z = roots[k]
        if not abs(abs(z) - 1.0) < CIRCLE_TOL:
            continue
        beta0 = math.atan2(z.imag, z.real)
        cb0, sb0 = math.cos(beta0), math.sin(beta0)
        nc, ns, det = _cramer(C, cb0, sb0)
        sign = 1.0 if det >= 0.0 else -1.0
        thetas[0] = math.atan2(sign * ns, sign * nc)               # cos = nc/det, sin = ns/det
        ntheta = 1
        # legs 1 and 3 dependent there (det ~ 0: e.g. beta = lambda = 0, where the mode and its mirror through the
        # base share beta): Cramer gives no theta, so each root of leg 1's own equation a + b cos + d sin = 0 is tried
        a1, b1, d1 = _abd(C, 0, cb0, sb0)
        bd = math.hypot(b1, d1)
        if abs(det) <= FK_DEPENDENT * max(bd * bd, 1e-300) and bd > 0.0 and abs(a1) <= bd:
            base, half = math.atan2(d1, b1), math.acos(max(-1.0, min(1.0, -a1 / bd)))
            thetas[1], thetas[2] = base + half, base - half
            ntheta = 3
        for it in range(ntheta):
            beta, theta, res = _newton(C, beta0, thetas[it], FK_NEWTON_STOP * kscale)
            if not res <= FK_NEWTON_ACCEPT * kscale:
                continue
            count = _keep_mode(G, act, beta, theta, leg_scale, q, pose, out_q, out_upright, count)
    for s in range(count, MAX_SOLUTIONS):
        for j in range(5):
            out_q[s, j] = 0.0
        out_upright[s] = False
    return (FK_OK if count > 0 else FK_NONE), count


@kernel
def _keep_mode(G, act, beta, theta, leg_scale, q, pose, out_q, out_upright, count):
    """Add the mode of a polished (beta, theta) to out_q (sorted by beta) when it passes the inverse-displacement
    round trip and is not one already there; returns the new count. q and pose (equations.pose_scratch) are
    scratch."""
    R, o, e, a, legs, delta, line = pose
    beta = math.atan2(math.sin(beta), math.cos(beta))
    theta = math.atan2(math.sin(theta), math.cos(theta))
    # q from (beta, theta): o - A2 = rho u + h Z with o = a2 - e y(beta)
    rho = act[1] * math.cos(theta) - G[G_PLATFORM_RADIUS] * math.cos(beta)
    q[0], q[1], q[2] = act[3], beta, act[4]
    q[3] = G[G_BASE_RADIUS] + math.cos(act[3]) * rho
    q[4] = act[1] * math.sin(theta) - G[G_PLATFORM_RADIUS] * math.sin(beta)
    if abs(math.cos(beta)) < 1e-12:                            # R4 || R1: Q (and so J) undefined
        return count
    pose_terms(G, q, R, o, e, a, legs, delta, line)            # round trip: r_i(q) must give the legs back
    err = max(abs(legs[0] - act[0]), abs(legs[1] - act[1]), abs(legs[2] - act[2]))
    if not err <= ROUND_TRIP_TOL * leg_scale:
        return count
    for s in range(count):
        d = 0.0
        for j in range(5):
            d = max(d, abs(out_q[s, j] - q[j]))
        if d < SAME_MODE:
            return count
    if count == MAX_SOLUTIONS:
        return count
    pos = count                                                # insertion sort by beta
    while pos > 0 and out_q[pos - 1, 1] > beta:
        for j in range(5):
            out_q[pos, j] = out_q[pos - 1, j]
        out_upright[pos] = out_upright[pos - 1]
        pos -= 1
    for j in range(5):
        out_q[pos, j] = q[j]
    out_upright[pos] = abs(beta) < HALF_PI_DOMAIN
    return count + 1


@kernel
def nearest_upright(G, out_q, out_upright, count, previous):
    """(index, distance) of the upright mode nearest `previous` in pose_distance; (-1, inf) when there is none."""
    best, dist = -1, math.inf
    for s in range(count):
        if out_upright[s]:
            d = pose_distance(G[G_PLATFORM_RADIUS], out_q[s], previous)
            if d < dist:
                best, dist = s, d
    return best, dist


@warm_with((A1,))
@kernel
def actuators_valid(act):
    """The checks of core.forward.validate_actuators on one vector: True when finite, legs > 0, |alpha| < 90 deg."""
    for i in range(5):
        if not math.isfinite(act[i]):
            return False
    return act[0] > 0.0 and act[1] > 0.0 and act[2] > 0.0 and abs(act[3]) < HALF_PI_DOMAIN


@kernel
def track_modes(G, act, previous, out_q, out_upright):
    """One call for a tracking node: validity, every mode (assembly_modes) and the upright one nearest `previous`.
    Returns (valid, status code, number of modes, chosen index or -1, its distance)."""
    if not actuators_valid(act):
        return False, FK_NONE, 0, -1, math.inf
    code, count = assembly_modes(G, act, out_q, out_upright)
    best, dist = nearest_upright(G, out_q, out_upright, count, previous)
    return True, code, count, best, dist
