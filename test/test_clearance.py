"""The clearance model (core.clearance over kernels.distance) against independent oracles (clearance_oracles): every
primitive distance against exact face enumeration and sampled scipy minimisation, the whole model against coal on random
poses and random bodies, the pair table against the pair rules (docs/clearance.md "The pairs") written out by hand, one
colliding pose per pair class with its depth derived on paper, the checks built on it (first_below, check, plan_path)
and bad bodies."""
import numpy as np
import pytest
from clearance_oracles import (CoalScene, box_depth_sampled, capsule_box, hull_distance, motions, moved,
                               random_bodies, random_poses, random_triangle, region_points, seg_point,
                               segment_box_brute, segment_segment_brute)
from scipy.spatial.transform import Rotation

from upu5dof_ros.config import default_params_file, load_settings
from upu5dof_ros.core.clearance import Bodies, ClearanceCheck, ClearanceModel, clearance_batch
from upu5dof_ros.core.errors import CollisionError, ConfigError, PathRefusedError
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.kernels import JIT
from upu5dof_ros.core.kernels import distance as kd
from upu5dof_ros.core.planning.path import spline_path
from upu5dof_ros.core.planning.plan import plan_path
from upu5dof_ros.core.tool import Tool, Workpiece

pytestmark = pytest.mark.core
#: Random cases per loop: the interpreted kernels (UPU5DOF_JIT=0) are ~1000x slower.
N = 300 if JIT else 60
G = Geometry()
#: Rounding of a squared distance of points O(1 m) apart, and the whole model against coal (the lead's 2e-11).
SQ_TOL, COAL_TOL, POINT_TOL = 1e-12, 1e-9, 1e-7
#: The pose of the hand-built cases: R = I, o = (0, 0, 1.1); leg i in the vertical plane through the z axis and A_i.
Q0 = np.array([0.0, 0.0, 0.0, 0.0, 1.1])
E, e = 1.0 / np.sqrt(3.0), 0.6 / np.sqrt(3.0)


# -- segment-segment -------------------------------------------------------------------------------------------

X, Y0 = np.array([1.0, 0, 0]), np.zeros(3)
SEGMENT_CASES = {    # (p1, q1, p2, q2, the distance by hand)
    "parallel same, overlapping": (Y0, X, [0.5, 0.3, 0], [1.5, 0.3, 0], 0.3),
    "parallel opposite, overlapping": (Y0, X, [1.5, 0.3, 0], [0.5, 0.3, 0], 0.3),
    "parallel same, apart": (Y0, X, [2, 0.3, 0], [3, 0.3, 0], np.hypot(1, 0.3)),
    "parallel opposite, apart": (Y0, X, [3, 0.3, 0], [2, 0.3, 0], np.hypot(1, 0.3)),
    "parallel, one inside the other's span": (Y0, X, [0.2, 0, 0.4], [0.7, 0, 0.4], 0.4),
    "collinear, overlapping": (Y0, X, [0.5, 0, 0], [2, 0, 0], 0.0),
    "collinear, apart": (Y0, X, [1.5, 0, 0], [3, 0, 0], 0.5),
    "collinear, opposite, apart": (Y0, X, [3, 0, 0], [1.25, 0, 0], 0.25),
    "intersecting": (Y0, X, [0.4, -1, 0], [0.4, 1, 0], 0.0),
    "skew, crossing over": (Y0, X, [0.4, -1, 0.2], [0.4, 1, 0.2], 0.2),
    "skew, end to interior": (Y0, X, [1.3, -1, 0.4], [1.3, 1, 0.4], 0.5),
    "touching at an end": (Y0, X, X, [1, 1, 1], 0.0),
    "point-point": (Y0, Y0, [0.3, 0.4, 0], [0.3, 0.4, 0], 0.5),
    "point-segment, over the interior": ([0.5, 0.3, 0], [0.5, 0.3, 0], Y0, X, 0.3),
    "segment-point, beyond an end": (Y0, X, [2, 0.3, 0], [2, 0.3, 0], np.hypot(1, 0.3)),
    "nearly parallel 1e-5": (Y0, X, [0, 0.3, 0], [1, 0.3 - 1e-5, 0], 0.3 - 1e-5),
    "nearly parallel 1e-7": (Y0, X, [0, 0.3, 0], [1, 0.3 - 1e-7, 0], 0.3 - 1e-7),
    "nearly parallel 9e-8": (Y0, X, [0, 0.3, 0], [1, 0.3 - 9e-8, 0], 0.3 - 9e-8),
    "nearly parallel 1e-9": (Y0, X, [0, 0.3, 0], [1, 0.3 - 1e-9, 0], 0.3 - 1e-9),
    "nearly parallel 1e-12": (Y0, X, [0, 0.3, 0], [1, 0.3 - 1e-12, 0], 0.3 - 1e-12),
    "nearly parallel, opening": (Y0, X, [0.5, 0.3, 0], [1.5, 0.3 + 1e-9, 0], 0.3),
}


def check_segments(p1, q1, p2, q2, expected_sq):
    d2, s, t = kd.segment_segment(*(np.asarray(v, float) for v in (p1, q1, p2, q2)))
    assert 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0
    gap = seg_point(p1, q1, s) - seg_point(p2, q2, t)
    assert abs(gap @ gap - d2) <= SQ_TOL                        # the parameters give the distance reported
    assert abs(d2 - expected_sq) <= SQ_TOL, (d2, expected_sq)


@pytest.mark.parametrize("case", list(SEGMENT_CASES))
def test_segment_segment_cases(case):
    *ends, d = SEGMENT_CASES[case]
    for motion in motions(np.random.default_rng(len(case)), 4):
        p1, q1, p2, q2 = moved(ends, motion)
        check_segments(p1, q1, p2, q2, d * d)
        check_segments(p2, q2, p1, q1, d * d)                      # symmetric
        check_segments(q1, p1, q2, p2, d * d)                      # either end first
        assert abs(hull_distance([p1, q1], [p2, q2])[0] - d * d) <= SQ_TOL     # the oracle agrees by hand


def test_segment_segment_random():
    rng = np.random.default_rng(7)
    for k in range(N):
        ends = rng.uniform(-1, 1, (4, 3)) * rng.choice([1e-3, 1.0, 3.0])
        check_segments(*ends, hull_distance(ends[:2], ends[2:])[0])
        if k < N // 5:                               # the sampled minimisation: a second, cruder oracle
            assert abs(segment_segment_brute(*ends) - hull_distance(ends[:2], ends[2:])[0]) <= 1e-10


# -- point-triangle, segment-triangle, triangle-triangle ---------------------------------------------------------

def test_point_triangle_every_region():
    rng = np.random.default_rng(11)
    for _ in range(max(N // 10, 3)):
        T, n = random_triangle(rng)
        for p, expected in region_points(T, n, rng):
            got = np.array(kd.point_triangle(p[0], p[1], p[2], T[0], T[1], T[2]))
            assert np.allclose(got, expected, rtol=0, atol=1e-12), (p, T, got, expected)
            assert np.allclose(got, hull_distance([p], T)[2], rtol=0, atol=1e-12)


def check_segment_triangle(p, q, T, expected_sq):
    d2, *pts = kd.segment_triangle(np.asarray(p, float), np.asarray(q, float), T[0], T[1], T[2])
    x, y = np.array(pts[:3]), np.array(pts[3:])
    assert abs(np.sum((x - y) ** 2) - d2) <= SQ_TOL
    assert hull_distance([p, q], [x])[0] <= SQ_TOL and hull_distance(T, [y])[0] <= SQ_TOL   # on the segment, T
    assert abs(d2 - expected_sq) <= SQ_TOL, (p, q, T, d2, expected_sq)


def test_segment_triangle_cases():
    rng = np.random.default_rng(13)
    for _ in range(max(N // 10, 3)):
        T, n = random_triangle(rng)
        inner = rng.dirichlet([2.0, 2.0, 2.0]) @ T
        m, c = 0.5 * (T[0] + T[1]), T[2]
        along = (T[1] - T[0]) / np.linalg.norm(T[1] - T[0])
        out_n = np.cross(T[1] - T[0], n)
        out_n *= np.sign(out_n @ (m - c)) / np.linalg.norm(out_n)
        cases = [(inner - 0.3 * n, inner + 0.5 * n, 0.0),                      # crossing the face
                 (m - 0.2 * n + 0.1 * out_n, m + 0.2 * n - 0.1 * out_n, 0.0),  # through an edge point
                 (m, m + 0.3 * out_n + 0.2 * n, 0.0),                          # an end touching an edge
                 (m + 0.2 * out_n - 0.3 * along, m + 0.2 * out_n + 0.3 * along, 0.04),   # in the plane, outside
                 (m - 0.3 * out_n, m + 0.3 * out_n, 0.0),                      # in the plane, across an edge
                 (inner + 0.25 * n, inner + 0.9 * n + 0.01 * along, 0.0625),   # an end point over the face
                 (m + 0.25 * n + 0.1 * out_n, m + 0.25 * n + 0.4 * out_n, 0.0725),   # over the edge's side
                 (m - 0.2 * along, m + 0.3 * along, 0.0)]                      # lying on the edge
        for p, q, d2 in cases:
            check_segment_triangle(p, q, T, d2)
            check_segment_triangle(q, p, T, d2)
        for _ in range(10):
            ends = rng.uniform(-1.5, 1.5, (2, 3))
            check_segment_triangle(ends[0], ends[1], T, hull_distance(ends, T)[0])


def test_triangle_triangle():
    rng = np.random.default_rng(17)
    for k in range(N // 2):
        T1, n1 = random_triangle(rng)
        if k % 3 == 0:       # T1 turned in its plane about its centroid and lifted 0.2: 0.04 by hand
            turn = Rotation.from_rotvec(n1 * rng.uniform(0, 6)).as_matrix()
            T2, d2_hand = (T1 - T1.mean(0)) @ turn.T + T1.mean(0) + 0.2 * n1, 0.04
        elif k % 3 == 1:     # a triangle through T1's face: 0
            p = rng.dirichlet([2, 2, 2]) @ T1
            T2, d2_hand = np.array([p - 0.3 * n1, p + 0.4 * n1, p + rng.uniform(-1, 1, 3)]), 0.0
        else:
            T2, d2_hand = rng.uniform(-1, 1, (3, 3)) + rng.uniform(-1, 1, 3), None
        d2, *pts = kd.triangle_triangle(T1, T2)
        x, y = np.array(pts[:3]), np.array(pts[3:])
        oracle = hull_distance(T1, T2)[0]
        assert abs(np.sum((x - y) ** 2) - d2) <= SQ_TOL
        assert hull_distance(T1, [x])[0] <= SQ_TOL and hull_distance(T2, [y])[0] <= SQ_TOL
        assert abs(d2 - oracle) <= SQ_TOL, (T1, T2, d2, oracle)
        if d2_hand is not None:
            assert abs(d2 - d2_hand) <= SQ_TOL


# -- segment-box ---------------------------------------------------------------------------------------------------

def kernel_box(p, d, h):
    return kd.segment_box(np.asarray(p, float), np.asarray(d, float), np.asarray(h, float), np.zeros(20),
                          np.zeros(3))


BOX_CASES = [   # (p, d, h, the signed distance by hand)
    ([-2, 0, 0], [4, 0, 0], [1, 2, 3], -1.0),           # through the centre: the centre's depth, max(-1, -2, -3)
    ([0, 0, -1], [0, 0, 2], [0.5, 0.5, 2], -0.5),       # inside, along z
    ([0.2, 0.1, 0.3], [0.1, 0.1, 0.1], [1, 1, 1], -0.7),  # inside: its start, 0.7 below the nearest face
    ([-1, 1.3, 0], [2, 0, 0], [1, 1, 1], 0.3),          # parallel to a face, 0.3 off
    ([2, 2, 0], [1, 1, 0], [1, 1, 1], np.sqrt(2)),      # pointing away from an edge
    ([1.5, 0, 0], [0.5, 0, 0], [1, 1, 1], 0.5),         # outside, along the x axis
    ([1, 0, 0], [1, 0, 0], [1, 1, 1], 0.0),             # touching a face with an end
    ([0.9, -3, 0], [0, 6, 0], [1, 1, 1], -0.1),         # through, 0.1 inside a face
]


@pytest.mark.parametrize("p, d, h, expected", BOX_CASES)
def test_segment_box_cases(p, d, h, expected):
    got, t = kernel_box(p, d, h)
    assert got == pytest.approx(expected, abs=1e-12)
    assert 0.0 <= t <= 1.0
    assert segment_box_brute(p, d, h) == pytest.approx(expected, abs=1e-9)


def test_segment_box_random():
    """Outside: the distance to 1e-9 m; entering the box: its negative depth, the least over the segment of
    max_k(|x_k| - h_k), against the LP minimum (1e-12) and below every sampled point's depth."""
    rng = np.random.default_rng(19)
    seen = {"outside": 0, "through": 0, "inside": 0}
    for k in range(N):
        h = rng.uniform(0.05, 1.0, 3)
        p = rng.uniform(-1.5, 1.5, 3) * (0.5 if k % 3 == 2 else 1.0)
        d = rng.uniform(-2, 2, 3) * (0.3 if k % 3 == 2 else 1.0)
        if k % 7 == 0:
            d[rng.integers(3)] = 0.0                      # parallel to a pair of faces
        got, t = kernel_box(p, d, h)
        oracle = segment_box_brute(p, d, h)
        ends_in = [np.all(np.abs(x) <= h) for x in (p, p + d)]
        seen["inside" if all(ends_in) else ("through" if got < 0 else "outside")] += 1
        if oracle > 1e-7:
            assert got == pytest.approx(oracle, abs=1e-9), (p, d, h)
        else:
            assert got == pytest.approx(oracle, abs=1e-12), (p, d, h)
            assert got <= box_depth_sampled(p, d, h) + 1e-15
        x = p + t * d                                     # the parameter gives the value reported
        value = np.linalg.norm(np.maximum(np.abs(x) - h, 0.0)) if got > 0 else np.max(np.abs(x) - h)
        assert value == pytest.approx(got, abs=1e-12)
    assert min(seen.values()) > 0, seen


# -- the whole model against coal ---------------------------------------------------------------------------------

def compare_with_coal(geom, bodies, Q, seen):
    """Every pair of every pose against coal; clearance() against pair_distances and coal's nearest points."""
    model, scene = ClearanceModel(geom, bodies), CoalScene(geom, bodies)
    for q in Q:
        every = model.pair_distances(q)
        placed = scene.update(q)
        theirs = []
        for k, (i, j) in enumerate(bodies.pair_names):
            d, p1, p2 = scene.distance(i, j)
            theirs.append((d, p1, p2))
            if j == "workpiece" and every[k] < 0.0:   # a depth in the part: against the LP oracle
                assert abs(every[k] - capsule_box(placed[i], placed[j])) <= COAL_TOL, (q.tolist(), i, every[k])
            if d > 0.0:
                seen["separated"] += 1
                assert abs(every[k] - d) <= COAL_TOL, (q.tolist(), i, j, every[k], d)
            else:
                seen["penetrating"] += 1
                assert every[k] < 0.0 and scene.collide(i, j), (q.tolist(), i, j, every[k], d)
        c, k = model.clearance(q), int(np.argmin(every))
        assert c.distance == every.min() and c.pair == bodies.pair_names[k]
        assert model.distance(q) == c.distance
        d, p1, p2 = theirs[k]
        if d > 1e-6 and np.partition(every, 1)[1] > every[k] + 1e-6:     # separated, one closest pair
            seen["points"] += 1
            assert np.allclose(c.points, [p1, p2], rtol=0, atol=POINT_TOL), (q.tolist(), c, p1, p2)


@pytest.mark.parametrize("box", [False, True])
def test_model_against_coal(box):
    rng = np.random.default_rng(23 + box)
    seen = dict(separated=0, penetrating=0, points=0)
    for geom in (G, Geometry(1.0, 0.6), Geometry(1.2, 0.5), Geometry(0.9, 0.7))[:4 if JIT else 2]:
        for _ in range(6 if JIT else 3):
            compare_with_coal(geom, random_bodies(rng, box), random_poses(rng, 12 if JIT else 6), seen)
    compare_with_coal(G, Bodies(), random_poses(rng, 25 if JIT else 3), seen)
    assert min(seen.values()) > 0, seen


def test_batch_equals_single_poses():
    rng = np.random.default_rng(29)
    bodies = random_bodies(rng, True)
    model = ClearanceModel(G, bodies)
    for n in (3, 25):                                   # the serial path (<= SERIAL_MAX poses) and the parallel one
        Q = random_poses(rng, n)
        batch = clearance_batch(G, bodies, Q)
        assert batch.pair_names == bodies.pair_names
        for k, q in enumerate(Q):
            c = model.clearance(q)
            assert batch.at(k).distance == c.distance and batch.at(k).pair == c.pair
            assert np.array_equal(batch.points[k], c.points)
    assert clearance_batch(G, bodies, np.zeros((0, 5))).distance.shape == (0,)


# -- the pair table, by hand from the pair rules (docs/clearance.md "The pairs") ----------------------------------

LEGS = [f"r{i}_{part}" for i in (1, 2, 3) for part in ("cylinder", "rod")]
#: Every pair of bodies not joined by a joint: the legs' parts with each other except a leg's own cylinder and rod;
#: the plates with the other legs' parts only (a leg's cylinder is jointed to the base, its rod to the platform),
#: with the tool and spindle (base only: they are on the platform) and with each other; tool-spindle are one body.
EXPECTED_PAIRS = {
    *{frozenset((a, b)) for a in LEGS for b in LEGS if a < b and a[:2] != b[:2]},
    *{frozenset((leg, s)) for leg in LEGS for s in ("tool", "spindle")},
    *{frozenset((leg, "platform")) for leg in ("r1_cylinder", "r2_cylinder", "r3_cylinder")},
    *{frozenset((leg, "base")) for leg in ("r1_rod", "r2_rod", "r3_rod")},
    frozenset(("tool", "base")), frozenset(("spindle", "base")), frozenset(("platform", "base")),
}
#: The part: against the spindle and the legs only.
PART_PAIRS = {frozenset((b, "workpiece")) for b in (*LEGS, "spindle")}


def test_pair_table():
    assert len(EXPECTED_PAIRS) == 33 and len(PART_PAIRS) == 7
    for bodies, expected in ((Bodies(), EXPECTED_PAIRS),
                             (Bodies(workpiece=Workpiece(size=(0.1, 0.2, 0.3))), EXPECTED_PAIRS | PART_PAIRS)):
        names = [frozenset(p) for p in bodies.pair_names]
        assert len(names) == len(set(names)) and set(names) == expected        # each once, no other
        assert all(len(p) == 2 for p in names)
        kinds = {**{n: 0 for n in (*LEGS, "tool", "spindle")}, "platform": 1, "base": 1, "workpiece": 2}
        assert all(kinds[a] <= kinds[b] for a, b in bodies.pair_names)     # capsule first, the part last
        assert len(ClearanceModel(G, bodies).pair_distances(Q0)) == len(names)


# -- one hand-built collision per pair class, at Q0 (R = I, o = (0, 0, 1.1)) ----------------------------------------
#: The part over the spindle: a box 1 x 1 x 0.37 m under a part frame at z = 1.5 turned upside down (identity
#: quaternion: its -z is the base's -z), so it spans z in [1.13, 1.5] above the spindle's top end at z = 1.15.
PART_OVER_SPINDLE = Workpiece(position=(0.0, 0.0, 1.5), orientation=(0.0, 0.0, 0.0, 1.0), size=(1.0, 1.0, 0.37))
HAND_CASES = {
    # l = L: the legs vertical and parallel, L = 1 m apart; the SPS cylinders 0.55 m in radius, the UPU's thin:
    # two parallel capsules, 1 - 2 * 0.55 = -0.1 m
    "leg-leg": (Geometry(1.0, 1.0), Bodies(cylinder_radius=0.55, cylinder_length=0.3, upu_cylinder_radius=0.02,
                                           rod_length=0.5), ("r1_cylinder", "r3_cylinder"), -0.1),
    # the UPU cylinder 1.3 m long, beyond its 1.124 m leg: its core crosses the platform's mid-plane inside the
    # triangle (just inward of a_2), so the cores meet: -(0.03 + 0.01 / 2)
    "leg-platform": (G, Bodies(upu_cylinder_length=1.3), ("r2_cylinder", "platform"), -0.035),
    # the spindle on the z axis from z = 1.15 down to 0.7, radius 0.35; every rod point is at least e from the
    # axis, a_i exactly: e - 0.35 - the UPU rod's 0.05 (the SPS rods' 0.02 leave them less deep)
    "leg-spindle": (G, Bodies(spindle_length=0.45, spindle_radius=0.35, upu_rod_radius=0.05), ("r2_rod", "spindle"),
                    e - 0.4),
    # the spindle's top end 0.02 m into the box's bottom face: its depth -0.02, less the spindle's 0.04
    "spindle-part": (G, Bodies(workpiece=PART_OVER_SPINDLE), ("spindle", "workpiece"), -0.06),
}
#: The closest points where they are unique: on the UPU rod's surface at a_2 and on the spindle's facing it; the
#: spindle's end on its axis and the box's bottom face above it (no radius moves the points inside).
HAND_POINTS = {"leg-spindle": [[0.0, e - 0.05, 1.1], [0.0, 0.35, 1.1]], "spindle-part": [[0, 0, 1.15], [0, 0, 1.13]]}


@pytest.mark.parametrize("case", list(HAND_CASES))
def test_hand_built_collisions(case):
    geom, bodies, pair, distance = HAND_CASES[case]
    model = ClearanceModel(geom, bodies)
    c = model.clearance(Q0)
    assert c.pair == pair and c.distance == pytest.approx(distance, abs=1e-12), c
    every = model.pair_distances(Q0)
    assert np.sum(every <= c.distance + 1e-9) == 1                    # the only pair that deep
    if case in HAND_POINTS:
        assert np.allclose(c.points, HAND_POINTS[case], rtol=0, atol=1e-12)
    assert c.describe() == f"{pair[0]} and {pair[1]} interpenetrate by {-distance * 1e3:.3f} mm"


def test_checks_name_the_pair():
    bodies = Bodies(workpiece=PART_OVER_SPINDLE)
    zs = np.array([1.0, 1.02, 1.1, 1.0, 1.1])         # the spindle's top at Zo + 0.05, the box from 1.13 up
    Q = np.column_stack([np.zeros((5, 4)), zs])
    check = ClearanceCheck(G, bodies, 0.0)
    k, c = check.first_below(Q)
    assert k == 2 and c.pair == ("spindle", "workpiece") and c.distance == pytest.approx(-0.06, abs=1e-12)
    assert ClearanceCheck(G, bodies, 1.0).first_below(Q)[0] == 0
    assert check.first_below(Q[[0, 1, 3]]) is None
    model = ClearanceModel(G, bodies)
    with pytest.raises(CollisionError, match=r"^clearance: spindle and workpiece interpenetrate by 60\.000 mm, "
                                             r"below limits\.min_clearance 5 mm$") as info:
        model.check(Q0, 0.005)
    assert info.value.clearance.pair == ("spindle", "workpiece")
    # at Zo = 1: 1.13 - 1.05 - 0.04 = 0.04 m apart
    with pytest.raises(CollisionError, match=r"^clearance: 40\.000 mm between spindle and workpiece, below limits\."
                                             r"min_clearance 50 mm$"):
        model.check(Q[0], 0.05)
    assert model.check(Q[0], 0.039).distance == pytest.approx(0.04, abs=1e-12)


def test_plan_refuses_where_the_clearance_first_drops():
    """A fat spindle (0.45 m long, 0.08 m in radius) meets leg 1's cylinder on the way from home to a tilted pose:
    the refusal's s is the first point of the planner's check grid (1/400) at or after the first s of a dense
    independent scan (1/4000) below min_clearance."""
    settings = load_settings(default_params_file())
    bodies = Bodies(spindle_length=0.45, spindle_radius=0.08)
    home, tilted = [0.15, 0.0, 0.2, 0.0, 1.1], [0.53, -0.37, -0.23, -0.08, 1.04]
    min_clearance = 0.02
    path = spline_path([home, tilted])
    s = np.linspace(0.0, 1.0, 4001)
    dense = clearance_batch(G, bodies, path.q(s)).distance
    assert dense[0] > 0.2 and dense[-1] < 0.0
    first = s[np.argmax(dense < min_clearance)]
    with pytest.raises(PathRefusedError, match=r"clearance: .* between r1_cylinder and spindle, below "
                                               r"limits\.min_clearance 20 mm") as info:
        plan_path(G, settings.limits, settings.actuator_limits, settings.mass, [home, tilted],
                  clearance=ClearanceCheck(G, bodies, min_clearance))
    assert 0.5 < info.value.s < 1.0
    assert first <= info.value.s < first + 1.0 / 400 and abs(info.value.s * 400 - round(info.value.s * 400)) < 1e-9
    model = ClearanceModel(G, bodies)
    assert model.distance(path.q(info.value.s)) < min_clearance <= model.distance(path.q(info.value.s - 1 / 400))


# -- bad bodies ----------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("make, match", [
    (lambda: Bodies(cylinder_radius=-0.01), r"bodies\.cylinder_radius must be a finite length >= 0 m, got -0\.01"),
    (lambda: Bodies(spindle_length=float("nan")), r"bodies\.spindle_length must be a finite length >= 0 m, got nan"),
    (lambda: Bodies(upu_rod_length=float("inf")), r"bodies\.upu_rod_length must be a finite length"),
    (lambda: Bodies(platform_thickness=-1e-3), r"bodies\.platform_thickness must be a finite length >= 0 m"),
    (lambda: Tool(axis=(0.0, 0.0, -1.01)), r"tool\.axis must be a unit vector \(within 1e-06\), got norm 1\.01"),
    (lambda: Tool(axis=(0.0, 0.0, 0.0)), r"tool\.axis must be a unit vector"),
    (lambda: Tool(radius=-0.001), r"tool\.radius must be a finite length >= 0 m"),
    (lambda: Workpiece(orientation=(1.0, 0.0, 0.0, 0.01)), r"workpiece\.orientation must be a unit quaternion "
                                                            r"\(x, y, z, w\) \(within 1e-06\), got norm 1\.00005"),
    (lambda: Workpiece(size=(0.1, 0.0, 0.2)), r"workpiece\.size must be three lengths > 0 m \(a box\), or all "
                                              r"zero \(no part\), got \[0\.1, 0\.0, 0\.2\]"),
    (lambda: Workpiece(size=(0.1, -0.1, 0.2)), r"workpiece\.size must be three lengths > 0 m"),
    (lambda: Workpiece(position=(0.0, float("nan"), 1.0)), r"workpiece\.position must be 3 finite numbers"),
])
def test_bad_bodies(make, match):
    with pytest.raises(ConfigError, match=match):
        make()
