"""Exact closed-form distances between the clearance model's primitive shapes (core.clearance has the model).

Every shape is a core (a segment, a triangle or a box) swept by a sphere of a radius: a capsule is a segment with a
radius, a plate a triangle with half its thickness. The distance of two swept shapes is the distance of their
cores less the two radii, so only the cores' distances are computed here, each in closed form (no sampling, no
iteration):
- segment-segment: Ericson, Real-Time Collision Detection (2005), 5.1.9, with its parallel and degenerate cases;
- point-triangle: Ericson 5.1.5 (the Voronoi regions of the triangle);
- segment-triangle: zero where the segment crosses the triangle, else the least of its end points against the
  triangle and the segment against the triangle's three edges;
- triangle-triangle: the least of the six edges against the other triangle;
- segment-box: the squared distance to the box along the segment is piecewise quadratic between the parameters
  where the segment crosses the box's six face planes; each piece is minimised in closed form. A segment that enters
  the box gets the signed depth max_k(|x_k| - h_k), convex and piecewise linear along it, minimised over its
  breakpoints.

Points are passed as x, y, z floats or as rows of small arrays; results are tuples (no allocation).
"""
from __future__ import annotations

import math

from .jit import kernel

#: Squared lengths below this (m^2) make a segment a point, and a relative cross product below PARALLEL_REL makes
#: two segments parallel: there every parameter gives the same distance, to rounding.
POINT_SQ = 1e-30
PARALLEL_REL = 1e-14
#: Below this relative cross product (sin^2 of the angle) the segments count as nearly parallel: there the interior
#: solution is ill-conditioned, and the four end points against the other segment are tried as well.
NEAR_PARALLEL_REL = 1e-6


@kernel
def clamp01(x):
    if x < 0.0:
        return 0.0
    if x > 1.0:
        return 1.0
    return x


@kernel
def segment_segment_xyz(p1x, p1y, p1z, q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z):
    """(squared distance, s, t) of the closest points p1 + s (q1 - p1) and p2 + t (q2 - p2), s, t in [0, 1]
    (Ericson 5.1.9), from the end points' coordinates."""
    d1x, d1y, d1z = q1x - p1x, q1y - p1y, q1z - p1z
    d2x, d2y, d2z = q2x - p2x, q2y - p2y, q2z - p2z
    rx, ry, rz = p1x - p2x, p1y - p2y, p1z - p2z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    if a <= POINT_SQ and e <= POINT_SQ:
        s, t = 0.0, 0.0
    elif a <= POINT_SQ:
        s, t = 0.0, clamp01(f / e)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= POINT_SQ:
            s, t = clamp01(-c / a), 0.0
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denom = a * e - b * b
            s = clamp01((b * f - c * e) / denom) if denom > PARALLEL_REL * a * e else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                t, s = 0.0, clamp01(-c / a)
            elif t > 1.0:
                t, s = 1.0, clamp01((b - c) / a)
    dx = rx + s * d1x - t * d2x
    dy = ry + s * d1y - t * d2y
    dz = rz + s * d1z - t * d2z
    best = dx * dx + dy * dy + dz * dz
    if a > POINT_SQ and e > POINT_SQ and a * e - (d1x * d2x + d1y * d2y + d1z * d2z) ** 2 <= NEAR_PARALLEL_REL * a * e:
        for k in range(4):                  # nearly parallel: the minimum may sit at an end point of either
            if k < 2:                       # an end of segment 1 against segment 2
                s2 = float(k)
                t2 = clamp01(((rx + s2 * d1x) * d2x + (ry + s2 * d1y) * d2y + (rz + s2 * d1z) * d2z) / e)
            else:                           # an end of segment 2 against segment 1
                t2 = float(k - 2)
                s2 = clamp01(-((rx - t2 * d2x) * d1x + (ry - t2 * d2y) * d1y + (rz - t2 * d2z) * d1z) / a)
            ex, ey, ez = rx + s2 * d1x - t2 * d2x, ry + s2 * d1y - t2 * d2y, rz + s2 * d1z - t2 * d2z
            d = ex * ex + ey * ey + ez * ez
            if d < best:
                best, s, t = d, s2, t2
    return best, s, t


@kernel
def segment_segment(p1, q1, p2, q2):
    """segment_segment_xyz of end points given as arrays (3)."""
    return segment_segment_xyz(p1[0], p1[1], p1[2], q1[0], q1[1], q1[2], p2[0], p2[1], p2[2], q2[0], q2[1], q2[2])


@kernel
def point_triangle(px, py, pz, a, b, c):
    """The point of triangle (a, b, c) closest to p (Ericson 5.1.5), as (x, y, z)."""
    abx, aby, abz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    acx, acy, acz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    apx, apy, apz = px - a[0], py - a[1], pz - a[2]
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return a[0], a[1], a[2]
    bpx, bpy, bpz = px - b[0], py - b[1], pz - b[2]
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return b[0], b[1], b[2]
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3)
        return a[0] + v * abx, a[1] + v * aby, a[2] + v * abz
    cpx, cpy, cpz = px - c[0], py - c[1], pz - c[2]
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return c[0], c[1], c[2]
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6)
        return a[0] + w * acx, a[1] + w * acy, a[2] + w * acz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        w = (d4 - d3) / ((d4 - d3) + (d5 - d6))
        return b[0] + w * (c[0] - b[0]), b[1] + w * (c[1] - b[1]), b[2] + w * (c[2] - b[2])
    denom = 1.0 / (va + vb + vc)
    v, w = vb * denom, vc * denom
    return (a[0] + abx * v + acx * w, a[1] + aby * v + acy * w, a[2] + abz * v + acz * w)


@kernel
def _inside(nx, ny, nz, a, b, c, x, y, z):
    """Whether point (x, y, z) of the triangle's plane lies in triangle (a, b, c) of normal n (edges included)."""
    s0 = nx * ((b[1] - a[1]) * (z - a[2]) - (b[2] - a[2]) * (y - a[1])) \
        + ny * ((b[2] - a[2]) * (x - a[0]) - (b[0] - a[0]) * (z - a[2])) \
        + nz * ((b[0] - a[0]) * (y - a[1]) - (b[1] - a[1]) * (x - a[0]))
    s1 = nx * ((c[1] - b[1]) * (z - b[2]) - (c[2] - b[2]) * (y - b[1])) \
        + ny * ((c[2] - b[2]) * (x - b[0]) - (c[0] - b[0]) * (z - b[2])) \
        + nz * ((c[0] - b[0]) * (y - b[1]) - (c[1] - b[1]) * (x - b[0]))
    s2 = nx * ((a[1] - c[1]) * (z - c[2]) - (a[2] - c[2]) * (y - c[1])) \
        + ny * ((a[2] - c[2]) * (x - c[0]) - (a[0] - c[0]) * (z - c[2])) \
        + nz * ((a[0] - c[0]) * (y - c[1]) - (a[1] - c[1]) * (x - c[0]))
    return s0 >= 0.0 and s1 >= 0.0 and s2 >= 0.0


@kernel
def segment_triangle(p, q, a, b, c):
    """(squared distance, segment point xyz, triangle point xyz) of segment p-q and triangle (a, b, c).

    Through the plane: zero where the crossing point lies in the triangle. On one side of it: when the end point
    nearer the plane projects into the triangle, that projection is the answer (every other point of the segment
    is farther from the plane, hence from the triangle); else the least of the end points against the triangle and
    the segment against the three edges."""
    abx, aby, abz = b[0] - a[0], b[1] - a[1], b[2] - a[2]
    acx, acy, acz = c[0] - a[0], c[1] - a[1], c[2] - a[2]
    nx, ny, nz = aby * acz - abz * acy, abz * acx - abx * acz, abx * acy - aby * acx
    nn = nx * nx + ny * ny + nz * nz
    sp = nx * (p[0] - a[0]) + ny * (p[1] - a[1]) + nz * (p[2] - a[2])
    sq = nx * (q[0] - a[0]) + ny * (q[1] - a[1]) + nz * (q[2] - a[2])
    if nn > 0.0 and sp != sq:
        if sp * sq <= 0.0:                              # through the plane (or touching it)
            u = sp / (sp - sq)
            x, y, z = p[0] + u * (q[0] - p[0]), p[1] + u * (q[1] - p[1]), p[2] + u * (q[2] - p[2])
            if _inside(nx, ny, nz, a, b, c, x, y, z):
                return 0.0, x, y, z, x, y, z
        else:                                           # one side: the nearer end point's foot
            e, se = (p, sp) if abs(sp) <= abs(sq) else (q, sq)
            f = se / nn
            x, y, z = e[0] - f * nx, e[1] - f * ny, e[2] - f * nz
            if _inside(nx, ny, nz, a, b, c, x, y, z):
                return se * f, e[0], e[1], e[2], x, y, z
    best = math.inf
    s1x = s1y = s1z = s2x = s2y = s2z = 0.0
    for k in range(2):                                  # the end points against the triangle
        e = p if k == 0 else q
        tx, ty, tz = point_triangle(e[0], e[1], e[2], a, b, c)
        d = (e[0] - tx) ** 2 + (e[1] - ty) ** 2 + (e[2] - tz) ** 2
        if d < best:
            best, s1x, s1y, s1z, s2x, s2y, s2z = d, e[0], e[1], e[2], tx, ty, tz
    for k in range(3):                                  # the segment against the edges
        u = a if k == 0 else (b if k == 1 else c)
        v = b if k == 0 else (c if k == 1 else a)
        d, s, t = segment_segment(p, q, u, v)
        if d < best:
            best = d
            s1x, s1y, s1z = p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1]), p[2] + s * (q[2] - p[2])
            s2x, s2y, s2z = u[0] + t * (v[0] - u[0]), u[1] + t * (v[1] - u[1]), u[2] + t * (v[2] - u[2])
    return best, s1x, s1y, s1z, s2x, s2y, s2z


@kernel
def triangle_triangle(T1, T2):
    """(squared distance, point of T1 xyz, point of T2 xyz) of triangles T1, T2 (rows: the vertices)."""
    best = math.inf
    r = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(3):
        d, x1, y1, z1, x2, y2, z2 = segment_triangle(T1[k], T1[(k + 1) % 3], T2[0], T2[1], T2[2])
        if d < best:
            best, r = d, (x1, y1, z1, x2, y2, z2)
    for k in range(3):
        d, x2, y2, z2, x1, y1, z1 = segment_triangle(T2[k], T2[(k + 1) % 3], T1[0], T1[1], T1[2])
        if d < best:
            best, r = d, (x1, y1, z1, x2, y2, z2)
    return best, r[0], r[1], r[2], r[3], r[4], r[5]


@kernel
def _excess_sq(x, h):
    """The squared distance of a box-frame point x (3) to the box [-h, h] (3)."""
    out = 0.0
    for k in range(3):
        if x[k] > h[k]:
            out += (x[k] - h[k]) ** 2
        elif x[k] < -h[k]:
            out += (x[k] + h[k]) ** 2
    return out


@kernel
def segment_box(p, d, h, ts, x):
    """The distance of the segment p + t d (t in [0, 1], box frame) to the box [-h, h]: (signed distance, t).

    Outside, the Euclidean distance; where the segment enters the box, the (negative) depth of its deepest point,
    max_k(|x_k| - h_k). ts (>= 20) and x (3) are scratch."""
    n = 2
    ts[0], ts[1] = 0.0, 1.0
    for k in range(3):
        if d[k] != 0.0:
            for side in (-1.0, 1.0):
                t = (side * h[k] - p[k]) / d[k]
                if 0.0 < t < 1.0:
                    ts[n] = t
                    n += 1
    for i in range(1, n):                               # insertion sort of the breakpoints
        v = ts[i]
        j = i - 1
        while j >= 0 and ts[j] > v:
            ts[j + 1] = ts[j]
            j -= 1
        ts[j + 1] = v
    best, tbest = math.inf, 0.0
    for i in range(n - 1):                              # each piece: a quadratic A t^2 + B t + C
        t0, t1 = ts[i], ts[i + 1]
        tm = 0.5 * (t0 + t1)
        A = B = 0.0
        outside = False
        for k in range(3):
            xm = p[k] + tm * d[k]
            if xm > h[k] or xm < -h[k]:
                c = p[k] - h[k] if xm > h[k] else p[k] + h[k]
                A += d[k] * d[k]
                B += 2.0 * c * d[k]
                outside = True
        if not outside:                                 # this piece runs inside the box: the segment enters it
            best, tbest = 0.0, tm
            break
        t = t0 if A <= 0.0 else min(max(-B / (2.0 * A), t0), t1)
        for k in range(3):
            x[k] = p[k] + t * d[k]
        f = _excess_sq(x, h)
        if f < best:
            best, tbest = f, t
    for t in (0.0, 1.0):                                # the end points themselves (a piece of length zero)
        if best == 0.0:
            break
        for k in range(3):
            x[k] = p[k] + t * d[k]
        f = _excess_sq(x, h)
        if f < best:
            best, tbest = f, t
    if best > 0.0:
        return math.sqrt(best), tbest
    # inside: g(t) = max over the six planes of s x_k(t) - h_k, minimised at an end point or where two planes meet
    n = 2
    ts[0], ts[1] = 0.0, 1.0
    for k in range(3):
        for sk in (-1.0, 1.0):
            for m in range(k, 3):
                for sm in (-1.0, 1.0):
                    if m == k and sm <= sk:
                        continue
                    den = sk * d[k] - sm * d[m]
                    if den != 0.0:
                        t = (sm * p[m] - h[m] - sk * p[k] + h[k]) / den
                        if 0.0 < t < 1.0:
                            ts[n] = t
                            n += 1
    gbest, tbest = math.inf, 0.0
    for i in range(n):
        t = ts[i]
        g = -math.inf
        for k in range(3):
            g = max(g, abs(p[k] + t * d[k]) - h[k])
        if g < gbest:
            gbest, tbest = g, t
    return gbest, tbest
