"""The clearance model's kernel: the bodies placed at a pose q, and the exact distance of every checked pair
(core.clearance has the typed face and the model's description; kernels.distance the primitive distances).

The packed bodies B, the work buffer and the result row are declared once below (BODY, WORK, OUT: kernels.buffer,
as kernels.layout declares the others): the offsets are made from the declarations, so a new field is one line.
Buffers are caller-preallocated (core.clearance.ClearanceData), the convention of kernels.layout.
"""
from __future__ import annotations

import math

import numpy as np

from .distance import segment_box, segment_segment_xyz, segment_triangle, triangle_triangle
from .equations import origin_into, rotation_into
from .buffer import Buffer
from .jit import A1, A2, I1, RI2, RO1, batch_kernel, kernel, prange, warm_with
from .layout import G_A, G_BASE_RADIUS, G_M


#: The packed bodies (core.clearance.Bodies.packed): per-leg values (legs 1, 2, 3) first, metres throughout.
BODY = Buffer("B", "packed bodies (core.clearance.Bodies.packed)")
B_CYL_R = BODY.field("cylinder_radius", 3, "cylinder radius, legs 1, 2, 3")
B_CYL_L = BODY.field("cylinder_length", 3, "cylinder length, legs 1, 2, 3")
B_ROD_R = BODY.field("rod_radius", 3, "rod radius, legs 1, 2, 3")
B_ROD_L = BODY.field("rod_length", 3, "rod length, legs 1, 2, 3")
B_PLAT_T = BODY.field("platform_thickness", 1, "platform plate thickness")
B_BASE_T = BODY.field("base_thickness", 1, "base plate thickness")
B_TOOL_O = BODY.field("tool_offset", 3, "the tool frame's origin (platform frame)")
B_TOOL_AX = BODY.field("tool_axis", 3, "the tool's unit axis (platform frame)")
B_TOOL_L = BODY.field("tool_length", 1, "tool length")
B_TOOL_R = BODY.field("tool_radius", 1, "tool radius")
B_SPIN_L = BODY.field("spindle_length", 1, "spindle length")
B_SPIN_R = BODY.field("spindle_radius", 1, "spindle radius")
B_WP_P = BODY.field("workpiece_position", 3, "the part frame's origin (base frame)")
B_WP_R = BODY.field("workpiece_rotation", (3, 3), "its rotation (row-major)")
B_WP_H = BODY.field("workpiece_half", 3, "the part box's half sizes (0: no box)")
BODY_SIZE = BODY.end()
#: {field: (start, stop)}: what core.clearance.Bodies packs by.
BODY_AT = {f.name: (f.offset, f.stop) for f in BODY.fields.values()}

#: The bodies, by index: the legs' cylinders and rods (2 i, 2 i + 1 for leg i + 1), the plates, tool, spindle, part.
BODY_NAMES = ("r1_cylinder", "r1_rod", "r2_cylinder", "r2_rod", "r3_cylinder", "r3_rod",
              "platform", "base", "tool", "spindle", "workpiece")
PLATFORM, BASE, TOOL, SPINDLE, WORKPIECE = 6, 7, 8, 9, 10
#: What each body's core is: a segment (capsule), a triangle (plate) or a box.
CAPSULE, PLATE, BOX = 0, 1, 2
BODY_KIND = np.array([CAPSULE] * 6 + [PLATE, PLATE, CAPSULE, CAPSULE, BOX], dtype=np.int64)
BODY_KIND.flags.writeable = False

#: The work buffer: each body's core and radius at the pose, the box's frame, scratch.
WORK = Buffer("W", "the clearance kernel's work buffer")
W_SEG = WORK.field("segments", (11, 2, 3), "each body's core segment, end points (base frame)")
W_RAD = WORK.field("radius", 11, "each body's radius about its core")
W_TRI = WORK.field("triangles", (2, 3, 3), "the plates' triangles (platform, base)")
W_BOX_C = WORK.field("box_center", 3, "the part box's centre")
W_BOX_R = WORK.field("box_axes", (3, 3), "its axes (columns)")
W_BOX_H = WORK.field("box_half", 3, "its half sizes")
W_PLANE = WORK.field("planes", 8, "per plate: its unit normal (3) and offset n . x on its mid-plane")
W_ROT = WORK.field("rotation", (3, 3), "the platform's rotation")
W_ORIGIN = WORK.field("origin", 3, "the platform's origin")
W_SCRATCH = WORK.field("scratch", 32, "scratch")
WORK_SIZE = WORK.end()

#: The result row.
OUT = Buffer("OUT", "the clearance result row")
OUT_DISTANCE = OUT.field("DISTANCE", 1, "the smallest signed distance (m; negative: penetration depth)")
OUT_PAIR = OUT.field("PAIR", 1, "its pair's index in the pair table")
OUT_P1 = OUT.field("P1", 3, "the closest point on the pair's first body (base frame)")
OUT_P2 = OUT.field("P2", 3, "on the second")
OUT_SIZE = OUT.end()


@kernel
def place_bodies(G, q, B, W):
    """Every body's core at pose q into W: segments (11, 2, 3) and radii (11), the plates' triangles (2, 3, 3),
    the box's centre and axes (columns). Returns 0, or 1 when a leg is shorter than 1e-9 m (no direction)."""
    seg = W[W_SEG:W_SEG + 66].reshape((11, 2, 3))
    rad = W[W_RAD:W_RAD + 11]
    tri = W[W_TRI:W_TRI + 18].reshape((2, 3, 3))
    R = W[W_ROT:W_ROT + 9].reshape((3, 3))
    o = W[W_ORIGIN:W_ORIGIN + 3]
    rotation_into(q, R)
    origin_into(G[G_BASE_RADIUS], q, o)
    tp, tb = B[B_PLAT_T], B[B_BASE_T]
    status = 0
    for i in range(3):
        A0, A1, A2 = G[G_A + 3 * i], G[G_A + 3 * i + 1], G[G_A + 3 * i + 2]
        m0, m1, m2 = G[G_M + 3 * i], G[G_M + 3 * i + 1], G[G_M + 3 * i + 2]
        a0 = R[0, 0] * m0 + R[0, 1] * m1 + R[0, 2] * m2 + o[0]
        a1 = R[1, 0] * m0 + R[1, 1] * m1 + R[1, 2] * m2 + o[1]
        a2 = R[2, 0] * m0 + R[2, 1] * m1 + R[2, 2] * m2 + o[2]
        r = math.sqrt((a0 - A0) ** 2 + (a1 - A1) ** 2 + (a2 - A2) ** 2)
        if not r > 1e-9:
            status = 1
            r = 1e-9
        u0, u1, u2 = (a0 - A0) / r, (a1 - A1) / r, (a2 - A2) / r
        lc, lr = B[B_CYL_L + i], B[B_ROD_L + i]
        c, d = 2 * i, 2 * i + 1
        seg[c, 0, 0], seg[c, 0, 1], seg[c, 0, 2] = A0, A1, A2
        seg[c, 1, 0], seg[c, 1, 1], seg[c, 1, 2] = A0 + lc * u0, A1 + lc * u1, A2 + lc * u2
        seg[d, 0, 0], seg[d, 0, 1], seg[d, 0, 2] = a0, a1, a2
        seg[d, 1, 0], seg[d, 1, 1], seg[d, 1, 2] = a0 - lr * u0, a1 - lr * u1, a2 - lr * u2
        rad[c], rad[d] = B[B_CYL_R + i], B[B_ROD_R + i]
        # the plates: the joints' triangles, their mid-planes half a thickness off (the platform's above its joints
        # along its z, the base's below)
        tri[0, i, 0] = a0 + 0.5 * tp * R[0, 2]
        tri[0, i, 1] = a1 + 0.5 * tp * R[1, 2]
        tri[0, i, 2] = a2 + 0.5 * tp * R[2, 2]
        tri[1, i, 0], tri[1, i, 1], tri[1, i, 2] = A0, A1, A2 - 0.5 * tb
    rad[PLATFORM], rad[BASE] = 0.5 * tp, 0.5 * tb
    for k in range(2):                                  # the plates' planes, for the pair loop's lower bounds
        abx, aby, abz = tri[k, 1, 0] - tri[k, 0, 0], tri[k, 1, 1] - tri[k, 0, 1], tri[k, 1, 2] - tri[k, 0, 2]
        acx, acy, acz = tri[k, 2, 0] - tri[k, 0, 0], tri[k, 2, 1] - tri[k, 0, 1], tri[k, 2, 2] - tri[k, 0, 2]
        nx, ny, nz = aby * acz - abz * acy, abz * acx - abx * acz, abx * acy - aby * acx
        nn = math.sqrt(nx * nx + ny * ny + nz * nz)
        if not nn > 0.0:                                # a degenerate plate: no plane (its bounds are -inf)
            nn = math.inf
        W[W_PLANE + 4 * k], W[W_PLANE + 4 * k + 1], W[W_PLANE + 4 * k + 2] = nx / nn, ny / nn, nz / nn
        W[W_PLANE + 4 * k + 3] = (nx * tri[k, 0, 0] + ny * tri[k, 0, 1] + nz * tri[k, 0, 2]) / nn
    # tool and spindle: from the tip along the tool axis
    t0 = o[0] + R[0, 0] * B[B_TOOL_O] + R[0, 1] * B[B_TOOL_O + 1] + R[0, 2] * B[B_TOOL_O + 2]
    t1 = o[1] + R[1, 0] * B[B_TOOL_O] + R[1, 1] * B[B_TOOL_O + 1] + R[1, 2] * B[B_TOOL_O + 2]
    t2 = o[2] + R[2, 0] * B[B_TOOL_O] + R[2, 1] * B[B_TOOL_O + 1] + R[2, 2] * B[B_TOOL_O + 2]
    n0 = R[0, 0] * B[B_TOOL_AX] + R[0, 1] * B[B_TOOL_AX + 1] + R[0, 2] * B[B_TOOL_AX + 2]
    n1 = R[1, 0] * B[B_TOOL_AX] + R[1, 1] * B[B_TOOL_AX + 1] + R[1, 2] * B[B_TOOL_AX + 2]
    n2 = R[2, 0] * B[B_TOOL_AX] + R[2, 1] * B[B_TOOL_AX + 1] + R[2, 2] * B[B_TOOL_AX + 2]
    lt, ls = B[B_TOOL_L], B[B_SPIN_L]
    seg[TOOL, 0, 0], seg[TOOL, 0, 1], seg[TOOL, 0, 2] = t0, t1, t2
    seg[TOOL, 1, 0], seg[TOOL, 1, 1], seg[TOOL, 1, 2] = t0 + lt * n0, t1 + lt * n1, t2 + lt * n2
    seg[SPINDLE, 0, 0], seg[SPINDLE, 0, 1], seg[SPINDLE, 0, 2] = t0 + lt * n0, t1 + lt * n1, t2 + lt * n2
    seg[SPINDLE, 1, 0] = t0 + (lt + ls) * n0
    seg[SPINDLE, 1, 1] = t1 + (lt + ls) * n1
    seg[SPINDLE, 1, 2] = t2 + (lt + ls) * n2
    rad[TOOL], rad[SPINDLE], rad[WORKPIECE] = B[B_TOOL_R], B[B_SPIN_R], 0.0
    # the part: a box whose top face is the part frame's z = 0, centred on its origin, reaching down its -z
    for k in range(9):
        W[W_BOX_R + k] = B[B_WP_R + k]
    for k in range(3):
        W[W_BOX_C + k] = B[B_WP_P + k] - B[B_WP_R + 3 * k + 2] * B[B_WP_H + 2]
        W[W_BOX_H + k] = B[B_WP_H + k]
    return status


@kernel
def _to_box(W, x, out):
    """x (3, base frame) into the box's frame: out = Rb^T (x - c)."""
    for j in range(3):
        s = 0.0
        for k in range(3):
            s += W[W_BOX_R + 3 * k + j] * (x[k] - W[W_BOX_C + k])
        out[j] = s


@kernel
def pair_distance(B, W, i, j):
    """(signed distance, point on body i xyz, point on body j xyz) of bodies i, j placed in W (i's kind not after
    j's: capsules first, the box last): the cores' distance less the radii, the points on the two surfaces along
    the line of the cores' closest points."""
    kind_i, kind_j = _kind(i), _kind(j)
    ri, rj = W[W_RAD + i], W[W_RAD + j]
    if kind_i == CAPSULE and kind_j == CAPSULE:       # read in place: no array views on the 1 kHz path
        a, b = W_SEG + 6 * i, W_SEG + 6 * j
        d2, s, t = segment_segment_xyz(W[a], W[a + 1], W[a + 2], W[a + 3], W[a + 4], W[a + 5],
                                       W[b], W[b + 1], W[b + 2], W[b + 3], W[b + 4], W[b + 5])
        x1, y1 = W[a] + s * (W[a + 3] - W[a]), W[a + 1] + s * (W[a + 4] - W[a + 1])
        z1, x2 = W[a + 2] + s * (W[a + 5] - W[a + 2]), W[b] + t * (W[b + 3] - W[b])
        y2, z2 = W[b + 1] + t * (W[b + 4] - W[b + 1]), W[b + 2] + t * (W[b + 5] - W[b + 2])
        return _surface_points(math.sqrt(d2), ri, rj, x1, y1, z1, x2, y2, z2)
    seg = W[W_SEG:W_SEG + 66].reshape((11, 2, 3))
    tri = W[W_TRI:W_TRI + 18].reshape((2, 3, 3))
    if kind_j == BOX:                                 # capsule i against the part
        sc = W[W_SCRATCH:W_SCRATCH + 32]
        p, d, x, ts = sc[0:3], sc[3:6], sc[6:9], sc[9:29]
        _to_box(W, seg[i, 0], p)
        _to_box(W, seg[i, 1], d)
        for k in range(3):
            d[k] -= p[k]
        hb = W[W_BOX_H:W_BOX_H + 3]
        dist, t = segment_box(p, d, hb, ts, x)
        # the points: on the segment, and the box's point nearest it (its surface point above the deepest one)
        for k in range(3):
            x[k] = p[k] + t * d[k]
        bx0, bx1, bx2 = x[0], x[1], x[2]
        if dist > 0.0:
            bx0, bx1, bx2 = min(max(bx0, -hb[0]), hb[0]), min(max(bx1, -hb[1]), hb[1]), min(max(bx2, -hb[2]), hb[2])
        else:
            best, kk = -math.inf, 0
            for k in range(3):
                if abs(x[k]) - hb[k] > best:
                    best, kk = abs(x[k]) - hb[k], k
            v = hb[kk] if x[kk] >= 0.0 else -hb[kk]
            if kk == 0:
                bx0 = v
            elif kk == 1:
                bx1 = v
            else:
                bx2 = v
        Rb = W[W_BOX_R:W_BOX_R + 9]
        x1 = W[W_BOX_C] + Rb[0] * x[0] + Rb[1] * x[1] + Rb[2] * x[2]
        y1 = W[W_BOX_C + 1] + Rb[3] * x[0] + Rb[4] * x[1] + Rb[5] * x[2]
        z1 = W[W_BOX_C + 2] + Rb[6] * x[0] + Rb[7] * x[1] + Rb[8] * x[2]
        x2 = W[W_BOX_C] + Rb[0] * bx0 + Rb[1] * bx1 + Rb[2] * bx2
        y2 = W[W_BOX_C + 1] + Rb[3] * bx0 + Rb[4] * bx1 + Rb[5] * bx2
        z2 = W[W_BOX_C + 2] + Rb[6] * bx0 + Rb[7] * bx1 + Rb[8] * bx2
        return _surface_points(dist, ri, 0.0, x1, y1, z1, x2, y2, z2)
    if kind_i == PLATE and kind_j == PLATE:
        d2, x1, y1, z1, x2, y2, z2 = triangle_triangle(tri[i - PLATFORM], tri[j - PLATFORM])
    elif kind_j == PLATE:                               # capsule i against plate j
        d2, x1, y1, z1, x2, y2, z2 = segment_triangle(seg[i, 0], seg[i, 1], tri[j - PLATFORM, 0],
                                                      tri[j - PLATFORM, 1], tri[j - PLATFORM, 2])
    else:                                               # plate i against capsule j
        d2, x2, y2, z2, x1, y1, z1 = segment_triangle(seg[j, 0], seg[j, 1], tri[i - PLATFORM, 0],
                                                      tri[i - PLATFORM, 1], tri[i - PLATFORM, 2])
    return _surface_points(math.sqrt(d2), ri, rj, x1, y1, z1, x2, y2, z2)


@kernel
def _kind(i):
    if i == PLATFORM or i == BASE:
        return PLATE
    if i == WORKPIECE:
        return BOX
    return CAPSULE


@kernel
def _surface_points(core, ri, rj, x1, y1, z1, x2, y2, z2):
    """(core - ri - rj, the two core points moved out by their radii along the line between them)."""
    if core > 0.0:
        nx, ny, nz = (x2 - x1) / core, (y2 - y1) / core, (z2 - z1) / core
        x1, y1, z1 = x1 + ri * nx, y1 + ri * ny, z1 + ri * nz
        x2, y2, z2 = x2 - rj * nx, y2 - rj * ny, z2 - rj * nz
    return core - ri - rj, x1, y1, z1, x2, y2, z2


@kernel
def _side(W, k, x, y, z):
    """The signed distance of point (x, y, z) to plate k's mid-plane (0: platform, 1: base)."""
    at = W_PLANE + 4 * k
    return W[at] * x + W[at + 1] * y + W[at + 2] * z - W[at + 3]


@kernel
def _lower_bound(W, i, j):
    """A cheap lower bound of pair (i, j)'s distance, to skip pairs that cannot be the closest: capsules against a
    plate, by the plate's plane; plates by each other's plane; against the part, by its bounding sphere; -inf where
    there is none (capsule pairs are always computed: cheaper than any bound)."""
    kj = _kind(j)
    if kj == CAPSULE:
        return -math.inf
    if kj == PLATE and _kind(i) == CAPSULE:
        a = W_SEG + 6 * i
        k = j - PLATFORM
        sp, sq = _side(W, k, W[a], W[a + 1], W[a + 2]), _side(W, k, W[a + 3], W[a + 4], W[a + 5])
        if not sp * sq > 0.0:
            return -math.inf
        return min(abs(sp), abs(sq)) - W[W_RAD + i] - W[W_RAD + j]
    if kj == PLATE:                                     # plate against plate: either's vertices by the other's plane
        best = -math.inf
        for k in range(2):
            lo, hi = math.inf, -math.inf
            for v in range(3):
                at = W_TRI + 9 * (1 - k) + 3 * v
                s = _side(W, k, W[at], W[at + 1], W[at + 2])
                lo, hi = min(lo, s), max(hi, s)
            if lo > 0.0:
                best = max(best, lo)
            elif hi < 0.0:
                best = max(best, -hi)
        return best - W[W_RAD + i] - W[W_RAD + j]
    # the box's bounding sphere against the segment
    a = W_SEG + 6 * i
    c0, c1, c2 = W[W_BOX_C], W[W_BOX_C + 1], W[W_BOX_C + 2]
    px, py, pz = W[a], W[a + 1], W[a + 2]
    dx, dy, dz = W[a + 3] - px, W[a + 4] - py, W[a + 5] - pz
    dd = dx * dx + dy * dy + dz * dz
    t = 0.0 if dd <= 0.0 else min(max(((c0 - px) * dx + (c1 - py) * dy + (c2 - pz) * dz) / dd, 0.0), 1.0)
    h0, h1, h2 = W[W_BOX_H], W[W_BOX_H + 1], W[W_BOX_H + 2]
    return (math.sqrt((px + t * dx - c0) ** 2 + (py + t * dy - c1) ** 2 + (pz + t * dz - c2) ** 2)
            - math.sqrt(h0 * h0 + h1 * h1 + h2 * h2) - W[W_RAD + i])


@kernel
def _capsules_distance(W, i, j):
    """The signed distance of capsules i and j placed in W, and nothing else (the pair loop's common case)."""
    a, b = W_SEG + 6 * i, W_SEG + 6 * j
    d2, s, t = segment_segment_xyz(W[a], W[a + 1], W[a + 2], W[a + 3], W[a + 4], W[a + 5],
                                   W[b], W[b + 1], W[b + 2], W[b + 3], W[b + 4], W[b + 5])
    return math.sqrt(d2) - W[W_RAD + i] - W[W_RAD + j]


@warm_with((RO1, A1, RO1, RI2, A1, A1, A1))
@kernel
def clearance_into(G, q, B, pairs, W, out, pair_out):
    """The smallest signed distance over the pair table (P, 2) at pose q into out (OUT_*); with pair_out of
    length P, every pair's distance as well (no pair skipped). Returns place_bodies' status.

    Pairs whose cheap lower bound cannot beat the best so far are skipped, and the closest points are computed for
    the closest pair alone: the result is the same as computing every pair in full."""
    status = place_bodies(G, q, B, W)
    every = len(pair_out) == len(pairs)
    best, nbest = math.inf, -1
    x1 = y1 = z1 = x2 = y2 = z2 = 0.0                  # the best non-capsule pair's points (computed with it)
    for n in range(len(pairs)):
        i, j = pairs[n, 0], pairs[n, 1]
        if _kind(j) == CAPSULE:
            d = _capsules_distance(W, i, j)
        elif not every and _lower_bound(W, i, j) >= best:
            continue
        else:
            d, a1, b1, c1, a2, b2, c2 = pair_distance(B, W, i, j)
            if d < best:
                x1, y1, z1, x2, y2, z2 = a1, b1, c1, a2, b2, c2
        if every:
            pair_out[n] = d
        if d < best:
            best, nbest = d, n
    out[OUT_DISTANCE], out[OUT_PAIR] = best, nbest
    if nbest >= 0 and _kind(pairs[nbest, 1]) == CAPSULE:   # a capsule pair: its points now, once
        d, x1, y1, z1, x2, y2, z2 = pair_distance(B, W, pairs[nbest, 0], pairs[nbest, 1])
    out[OUT_P1], out[OUT_P1 + 1], out[OUT_P1 + 2] = x1, y1, z1
    out[OUT_P2], out[OUT_P2 + 1], out[OUT_P2 + 2] = x2, y2, z2
    return status


@warm_with((RO1, A2, RO1, RI2, A2, I1))
@batch_kernel
def clearances(G, Q, B, pairs, out, status):
    """clearance_into for poses Q (N, 5), in parallel: out (N, OUT_SIZE), status (N)."""
    for n in prange(len(Q)):
        W = np.empty(WORK_SIZE)
        status[n] = clearance_into(G, Q[n], B, pairs, W, out[n], W[0:0])
