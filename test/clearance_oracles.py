"""Independent oracles of the clearance model (core.clearance, kernels.distance): nothing here calls the code under
test or shares its formulas (random_bodies only builds its inputs: Bodies, Tool, Workpiece).

- `hull_distance`: the distance of two convex hulls of a few points (segments, triangles), exact by enumeration:
  the squared distance is a convex quadratic in the barycentric coordinates, so its minimum lies in the relative
  interior of some pair of faces (a vertex subset of each hull), where it is the affine least-squares minimum
  (np.linalg.lstsq); every face pair is tried and the feasible ones (barycentric coordinates >= 0) compared. Where
  a face's minimiser is not unique and lstsq picks one outside the face, the set of minimisers crosses the face's
  boundary, so a smaller face holds the same minimum: the enumeration is exact anyway (Ericson's Voronoi-region
  logic, which the kernels use, is nowhere here).
- `segment_segment_brute`: dense sampling of (s, t) then scipy L-BFGS-B from the best samples.
- `segment_box_brute`: outside, L-BFGS-B over (t, the box point) from sampled starts; inside, the least over the
  segment of max_k(|x_k| - h_k) as a linear programme (scipy linprog): the kernel's signed distance.
- `placed` and `CoalScene`: the whole model at a pose built from its definitions (core/clearance.py, core/tool.py
  docstrings): R = Rz Rx Ry from elementary rotations, o from Eq. 4c, the joints from the Eq. 3 angles, the part's
  rotation from scipy's quaternion, and coal (hpp-fcl's successor) computing every pair's distance.
- random inputs: bodies, poses, rigid motions, triangles and a point in each Voronoi region of a triangle.
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass

import coal
import numpy as np
from scipy.optimize import linprog, minimize
from scipy.spatial.transform import Rotation

from helpers import pose_elementary

from upu5dof_ros.core.clearance import Bodies
from upu5dof_ros.core.tool import Tool, Workpiece

#: Barycentric coordinates down to -FEASIBLE count as inside a face (rounding of lstsq).
FEASIBLE = 1e-12
#: The joints' angles of Eq. 3 (vertices 1, 2, 3): A_i at radius E, a_i^m at radius e.
JOINT_ANGLES = np.radians([-30.0, 90.0, 210.0])
UNIT = np.stack([np.cos(JOINT_ANGLES), np.sin(JOINT_ANGLES), np.zeros(3)], -1)


def _faces(n: int):
    return [list(s) for k in range(1, n + 1) for s in itertools.combinations(range(n), k)]


def hull_distance(V1, V2):
    """(squared distance, point of conv(V1), point of conv(V2)) of two point sets (k, 3), k <= 3, exactly."""
    V1, V2 = np.atleast_2d(np.asarray(V1, float)), np.atleast_2d(np.asarray(V2, float))
    best = (np.inf, None, None)
    for F1 in _faces(len(V1)):
        for F2 in _faces(len(V2)):
            P, Q = V1[F1], V2[F2]
            D = np.hstack([(P[1:] - P[0]).T, -(Q[1:] - Q[0]).T]).reshape(3, -1)
            x = np.linalg.lstsq(D, Q[0] - P[0], rcond=None)[0] if D.shape[1] else np.zeros(0)
            lam, mu = x[:len(F1) - 1], x[len(F1) - 1:]
            b1, b2 = np.concatenate([[1.0 - lam.sum()], lam]), np.concatenate([[1.0 - mu.sum()], mu])
            if b1.min() < -FEASIBLE or b2.min() < -FEASIBLE:
                continue
            X, Y = b1 @ P, b2 @ Q
            d2 = float(np.sum((X - Y) ** 2))
            if d2 < best[0]:
                best = (d2, X, Y)
    return best


def segment_segment_brute(p1, q1, p2, q2, n: int = 41, starts: int = 3) -> float:
    """The squared distance of segments p1-q1 and p2-q2: the least of n x n samples of (s, t), refined by L-BFGS-B
    (bounds [0, 1]^2, analytic gradient) from the `starts` best samples."""
    p1, q1, p2, q2 = (np.asarray(v, float) for v in (p1, q1, p2, q2))
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    g = np.linspace(0.0, 1.0, n)
    X = p1 + g[:, None] * d1
    Y = p2 + g[:, None] * d2
    F = np.sum((X[:, None, :] - Y[None, :, :]) ** 2, axis=-1)
    order = np.argsort(F, axis=None)[:starts]

    def f(st):
        v = r + st[0] * d1 - st[1] * d2
        return float(v @ v), np.array([2.0 * v @ d1, -2.0 * v @ d2])
    best = float(F.min())
    for k in order:
        i, j = np.unravel_index(k, F.shape)
        res = minimize(f, [g[i], g[j]], jac=True, method="L-BFGS-B", bounds=[(0.0, 1.0)] * 2,
                       options=dict(ftol=1e-16, gtol=1e-15, maxiter=500))
        best = min(best, float(res.fun))
    return best


def segment_box_brute(p, d, h, n: int = 201) -> float:
    """The kernel's signed distance of segment p + t d (t in [0, 1], box frame) to the box [-h, h]: the Euclidean
    distance where they are apart; where the segment enters the box the least over t of max_k(|x_k(t)| - h_k)
    (the deepest point's depth, negative)."""
    p, d, h = (np.asarray(v, float) for v in (p, d, h))
    t = np.linspace(0.0, 1.0, n)
    X = p + t[:, None] * d
    out = np.sum(np.maximum(np.abs(X) - h, 0.0) ** 2, axis=1)

    def f(z):
        v = p + z[0] * d - z[1:]
        return float(v @ v), np.concatenate([[2.0 * v @ d], -2.0 * v])
    best = float(out.min())
    bounds = [(0.0, 1.0)] + [(-hk, hk) for hk in h]
    for k in np.argsort(out)[:3]:
        res = minimize(f, np.concatenate([[t[k]], np.clip(X[k], -h, h)]), jac=True, method="L-BFGS-B",
                       bounds=bounds, options=dict(ftol=1e-16, gtol=1e-15, maxiter=1000))
        best = min(best, float(res.fun))
    if best > 1e-14:
        return float(np.sqrt(best))
    # min z over (t, z) with s (p_k + t d_k) - h_k <= z for the six planes, 0 <= t <= 1
    A = [[s * d[k], -1.0] for k in range(3) for s in (-1.0, 1.0)]
    b = [h[k] - s * p[k] for k in range(3) for s in (-1.0, 1.0)]
    lp = linprog([0.0, 1.0], A_ub=A, b_ub=b, bounds=[(0.0, 1.0), (None, None)], method="highs")
    assert lp.success, lp.message
    return float(min(lp.fun, 0.0))


def capsule_box(capsule: "Placed", box: "Placed") -> float:
    """The kernel's signed distance of a placed capsule and the placed part: segment_box_brute in the box's frame,
    less the capsule's radius."""
    c, R, h = box.core
    p, q = (R.T @ (x - c) for x in capsule.core)
    return segment_box_brute(p, q - p, h) - capsule.radius


def box_depth_sampled(p, d, h, n: int = 20001) -> float:
    """min over n samples of t of max_k(|p_k + t d_k| - h_k): the sampled upper bound of the depth."""
    t = np.linspace(0.0, 1.0, n)[:, None]
    return float(np.min(np.max(np.abs(p + t * d) - h, axis=1)))


@dataclass
class Placed:
    """One body at a pose: kind 'capsule' (core = segment (2, 3)), 'plate' (core = triangle (3, 3)) or 'box'
    (core = (centre (3), rotation (3, 3), half sizes (3))), with its radius (the sphere that sweeps the core)."""

    kind: str
    core: object
    radius: float


def leg_value(bodies, name: str, leg: int) -> float:
    """bodies.<name> of leg 1, 2, 3: the UPU leg (2) takes bodies.upu_<name> where that is > 0 (the docstring)."""
    upu = getattr(bodies, f"upu_{name}")
    return upu if leg == 2 and upu > 0.0 else getattr(bodies, name)


def joints(geom):
    """(A (3, 3), a^m (3, 3)) rows: the base joints at radius E and the platform's at radius e (Eq. 3)."""
    E, e = geom.base_side / np.sqrt(3.0), geom.platform_side / np.sqrt(3.0)
    return E * UNIT, e * UNIT


def placed(geom, bodies, q) -> dict:
    """{body name: Placed} of every body at pose q, from the definitions alone."""
    o, R = pose_elementary(geom, np.asarray(q, float))
    A, am = joints(geom)
    out = {}
    for i in range(3):
        a = R @ am[i] + o
        u = (a - A[i]) / np.linalg.norm(a - A[i])
        lc, lr = leg_value(bodies, "cylinder_length", i + 1), leg_value(bodies, "rod_length", i + 1)
        out[f"r{i + 1}_cylinder"] = Placed("capsule", np.array([A[i], A[i] + lc * u]),
                                           leg_value(bodies, "cylinder_radius", i + 1))
        out[f"r{i + 1}_rod"] = Placed("capsule", np.array([a, a - lr * u]), leg_value(bodies, "rod_radius", i + 1))
    tp, tb = bodies.platform_thickness, bodies.base_thickness
    out["platform"] = Placed("plate", (R @ am.T).T + o + 0.5 * tp * R[:, 2], 0.5 * tp)
    out["base"] = Placed("plate", A - np.array([0.0, 0.0, 0.5 * tb]), 0.5 * tb)
    tool = bodies.tool
    tip, n = o + R @ np.asarray(tool.offset), R @ np.asarray(tool.axis)
    end = tip + tool.length * n
    out["tool"] = Placed("capsule", np.array([tip, end]), tool.radius)
    out["spindle"] = Placed("capsule", np.array([end, end + bodies.spindle_length * n]), bodies.spindle_radius)
    wp = bodies.workpiece
    if any(s > 0.0 for s in wp.size):
        Rw = Rotation.from_quat(np.asarray(wp.orientation)).as_matrix()     # scipy: (x, y, z, w)
        size = np.asarray(wp.size, float)
        out["workpiece"] = Placed("box", (np.asarray(wp.position) + Rw @ [0.0, 0.0, -0.5 * size[2]], Rw,
                                          0.5 * size), 0.0)
    return out


def frame_along(direction) -> np.ndarray:
    """A rotation whose z column is the unit vector along `direction` (the identity for a zero vector)."""
    norm = np.linalg.norm(direction)
    if not norm > 0.0:
        return np.eye(3)
    z = direction / norm
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def capsule_transform(seg) -> coal.Transform3s:
    """coal's capsule frame: centred at the segment's midpoint, z along it."""
    return coal.Transform3s(frame_along(seg[1] - seg[0]), 0.5 * (seg[0] + seg[1]))


def plate_shape(triangle, radius: float) -> coal.Convex:
    """The triangle (3, 3) as a coal.Convex swept by a sphere of `radius` (coal has no capsule-TriangleP distance)."""
    pts = coal.StdVec_Vec3s()
    for v in triangle:
        pts.append(np.asarray(v, float))
    tris = coal.StdVec_Triangle()
    tris.append(coal.Triangle(0, 1, 2))
    shape = coal.Convex(pts, tris)
    shape.setSweptSphereRadius(float(radius))
    return shape


def distance_request() -> coal.DistanceRequest:
    req = coal.DistanceRequest()
    req.gjk_tolerance, req.abs_err, req.rel_err = 1e-13, 0.0, 0.0
    return req


class CoalScene:
    """The model's bodies as coal shapes, built once; `update(q)` places them at a pose (transforms only; the
    platform's triangle is built in its own frame {m} and moved by (R, o): R (a_i^m + t/2 z) + o = a_i + t/2 R[:, 2]).
    """

    def __init__(self, geom, bodies) -> None:
        self.geom, self.bodies = geom, bodies
        ref = placed(geom, bodies, [0.0, 0.0, 0.0, 0.0, 1.0])
        A, am = joints(geom)
        self.shapes, self.tf = {}, {}
        for name, body in ref.items():
            if body.kind == "capsule":
                seg = body.core
                self.shapes[name] = coal.Capsule(body.radius, float(np.linalg.norm(seg[1] - seg[0])))
            elif body.kind == "box":
                self.shapes[name] = coal.Box(*(2.0 * body.core[2]))
                self.tf[name] = coal.Transform3s(body.core[1], body.core[0])
        self.shapes["platform"] = plate_shape(am + [0.0, 0.0, 0.5 * bodies.platform_thickness],
                                              0.5 * bodies.platform_thickness)
        self.shapes["base"] = plate_shape(ref["base"].core, ref["base"].radius)
        self.tf["base"] = coal.Transform3s()
        self.req, self.res = distance_request(), coal.DistanceResult()
        self.creq, self.cres = coal.CollisionRequest(), coal.CollisionResult()

    def update(self, q) -> dict:
        """Place every body at pose q; returns placed(geom, bodies, q)."""
        bodies = placed(self.geom, self.bodies, q)
        o, R = pose_elementary(self.geom, np.asarray(q, float))
        for name, body in bodies.items():
            if body.kind == "capsule":
                self.tf[name] = capsule_transform(body.core)
        self.tf["platform"] = coal.Transform3s(R, o)
        return bodies

    def distance(self, i: str, j: str):
        """(coal's distance, nearest point on i, nearest point on j) at the last update."""
        self.res.clear()
        d = coal.distance(self.shapes[i], self.tf[i], self.shapes[j], self.tf[j], self.req, self.res)
        return float(d), np.array(self.res.getNearestPoint1()), np.array(self.res.getNearestPoint2())

    def collide(self, i: str, j: str) -> bool:
        self.cres.clear()
        return coal.collide(self.shapes[i], self.tf[i], self.shapes[j], self.tf[j], self.creq, self.cres) > 0


def random_bodies(rng, box: bool):
    """Bodies of random sizes (the UPU leg's own about half the time), a random tool, and a random part (a box when
    `box`): sized so that random poses give both separated and interpenetrating pairs."""
    def u(lo, hi):
        return float(rng.uniform(lo, hi))

    def upu(lo, hi):
        return u(lo, hi) if rng.random() < 0.5 else 0.0
    axis = rng.normal(size=3) + [0.0, 0.0, -2.0]
    tool = Tool(offset=(u(-0.1, 0.1), u(-0.1, 0.1), u(0.0, 0.2)), axis=tuple(axis / np.linalg.norm(axis)),
                length=u(0.01, 0.15), radius=u(0.001, 0.02))
    part = Workpiece(position=(u(-0.2, 0.2), u(-0.2, 0.2), u(1.1, 1.5)),
                     orientation=tuple(Rotation.random(random_state=rng).as_quat()),
                     size=tuple(rng.uniform(0.05, 0.5, 3)) if box else (0.0, 0.0, 0.0))
    return Bodies(cylinder_radius=u(0.01, 0.08), cylinder_length=u(0.3, 1.2), rod_radius=u(0.005, 0.05),
                  rod_length=u(0.3, 1.0), upu_cylinder_radius=upu(0.01, 0.08), upu_cylinder_length=upu(0.3, 1.2),
                  upu_rod_radius=upu(0.005, 0.05), upu_rod_length=upu(0.3, 1.0), platform_thickness=u(0.002, 0.05),
                  base_thickness=u(0.002, 0.05), spindle_radius=u(0.01, 0.15), spindle_length=u(0.05, 0.5),
                  tool=tool, workpiece=part)


def random_poses(rng, n: int) -> np.ndarray:
    """Poses inside the default limits and somewhat outside them (angles to 0.8 rad, Zo 0.85-1.45 m)."""
    return np.column_stack([rng.uniform(-0.8, 0.8, (n, 3)), rng.uniform(-0.3, 0.3, n), rng.uniform(0.85, 1.45, n)])


def motions(rng, n):
    """n random rigid motions (R, t): the special cases are checked in general position too."""
    return [(np.eye(3), np.zeros(3))] + [(Rotation.random(random_state=rng).as_matrix(), rng.uniform(-1, 1, 3))
                                         for _ in range(n - 1)]


def moved(points, motion):
    return [motion[0] @ np.asarray(p, float) + motion[1] for p in points]


def seg_point(p, q, s):
    return np.asarray(p) + s * (np.asarray(q) - np.asarray(p))


def random_triangle(rng):
    T = rng.uniform(-1, 1, (3, 3))
    n = np.cross(T[1] - T[0], T[2] - T[0])
    return (T, n / np.linalg.norm(n)) if np.linalg.norm(n) > 0.1 else random_triangle(rng)


def region_points(T, n, rng):
    """(point, its closest point on T by construction) in each of the seven Voronoi regions, above, below and in
    the plane: vertices (outward along the bisector), edges (outward from the midpoint), the face."""
    out = []
    for h in (0.0, 0.37, -0.21):
        for k in range(3):
            a, b, c = T[k], T[(k + 1) % 3], T[(k + 2) % 3]
            ab, ac = (b - a) / np.linalg.norm(b - a), (c - a) / np.linalg.norm(c - a)
            out.append((a - rng.uniform(0.01, 1) * (ab + ac) + h * n, a))
            m = 0.5 * (a + b)
            out_n = np.cross(b - a, n)
            out_n *= np.sign(out_n @ (m - c)) / np.linalg.norm(out_n)
            out.append((m + rng.uniform(0.01, 1) * out_n + h * n, m))
        w = rng.dirichlet([2.0, 2.0, 2.0])
        out.append((w @ T + h * n, w @ T))
    return out
