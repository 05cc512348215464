"""core.rotations and its kernel twin (core.kernels.rotations), in the style of pytransform3d's rotation tests:
seeded random rotations (uniform on SO(3), plus angles near 0 and near pi), each function against
scipy.spatial.transform.Rotation (an independent implementation) or a textbook formula, each kernel twin against
its numpy face, and THE unit rule the same at every site that applies it."""
import math

import numpy as np
import pytest
from helpers import random_poses
from scipy.spatial.transform import Rotation

from upu5dof_ros.core import rotations as rot
from upu5dof_ros.core.errors import ConfigError, InputShapeError, NonFiniteInputError
from upu5dof_ros.core.kernels import rotations as krot
from upu5dof_ros.core.kernels.calibrated_ik import unit_target
from upu5dof_ros.core.kernels.equations import quaternion_from_q, rotation_into
from upu5dof_ros.core.tool import Tool, Workpiece
from upu5dof_ros.core.tool_kinematics import unit_axis
from upu5dof_ros.core.validation import unit_quaternion

pytestmark = pytest.mark.core

N = 500
EPS = np.finfo(float).eps


def random_rotvecs(rng, n=N):
    """n rotation vectors: uniform rotations, then angles near 0 (down to 1e-12 rad) and near pi (down to 1e-12 rad
    short of it, and exactly pi), with random axes."""
    axes = rng.normal(size=(n, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    k = n // 5
    angle = 2.0 * np.arctan2(np.linalg.norm(rng.normal(size=(n, 3)), axis=1), np.abs(rng.normal(size=n)))
    angle[:k] = 10.0 ** rng.uniform(-12, -2, k)
    angle[k:2 * k] = np.pi - 10.0 ** rng.uniform(-12, -2, k)
    angle[2 * k] = np.pi
    return axes * angle[:, None]


def sign_free(a, b):
    """max |a - b| over q and -q (one rotation)."""
    return min(np.max(np.abs(a - b)), np.max(np.abs(a + b)))


def test_matrix_and_quaternion_against_scipy_and_round_trip():
    rng = np.random.default_rng(260301)
    quat = rng.normal(size=(N, 4))
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    quat = np.vstack([quat, Rotation.from_rotvec(random_rotvecs(rng)).as_quat(), np.eye(4)])
    R = rot.matrix_from_quaternion(quat)
    np.testing.assert_allclose(R, Rotation.from_quat(quat).as_matrix(), rtol=0, atol=8 * EPS)
    back = rot.quaternion_from_matrix(R)
    assert np.all(back[:, 3] >= 0.0)                                  # the one representative, w >= 0
    assert max(sign_free(b, q) for b, q in zip(back, quat)) < 4 * EPS
    np.testing.assert_allclose(back, Rotation.from_matrix(R).as_quat(canonical=True), rtol=0, atol=4 * EPS)
    np.testing.assert_allclose(rot.matrix_from_quaternion(back), R, rtol=0, atol=4 * EPS)


def test_quaternion_product_is_the_matrix_product():
    rng = np.random.default_rng(260302)
    a, b = Rotation.random(N, rng).as_quat(), Rotation.random(N, rng).as_quat()
    ab = rot.quaternion_product(a, b)
    np.testing.assert_allclose(rot.matrix_from_quaternion(ab),
                               rot.matrix_from_quaternion(a) @ rot.matrix_from_quaternion(b), rtol=0, atol=8 * EPS)
    np.testing.assert_allclose(ab, (Rotation.from_quat(a) * Rotation.from_quat(b)).as_quat(canonical=False),
                               rtol=0, atol=4 * EPS)
    for i in range(20):                                             # one quaternion at a time as well
        np.testing.assert_array_equal(rot.quaternion_product(a[i], b[i]), ab[i])
    np.testing.assert_array_equal(rot.quaternion_product([0, 0, 0, 1.0], a), a)       # the identity


def test_exp_and_log_against_scipy_including_near_zero_and_near_pi():
    rng = np.random.default_rng(260303)
    v = random_rotvecs(rng)
    angle = np.linalg.norm(v, axis=1)
    R = np.array([rot.matrix_from_rotvec(x) for x in v])
    np.testing.assert_allclose(R, Rotation.from_rotvec(v).as_matrix(), rtol=0, atol=8 * EPS)
    np.testing.assert_allclose(rot.quaternion_from_rotvec(v), Rotation.from_rotvec(v).as_quat(), rtol=0,
                               atol=4 * EPS)
    log = rot.rotvec_from_matrix(R)
    np.testing.assert_allclose(np.linalg.norm(log, axis=1), angle, rtol=0, atol=16 * EPS)     # angles in [0, pi]
    # below a half turn the vector itself, to what the matrix's entries carry: eps / sin(angle) near pi
    sin = np.maximum(np.sin(angle), 1e-300)
    err = np.linalg.norm(log - v, axis=1)
    regular = sin > 1e-9
    assert np.all(err[regular] <= 8 * EPS * np.maximum(angle[regular], 1.0 / sin[regular]))
    small = angle < 1e-2
    assert np.all(err[small] <= 4 * EPS * angle[small])                 # relative accuracy near the identity
    back = np.array([rot.matrix_from_rotvec(x) for x in log])           # within 1e-9 of pi: any sign of the axis
    assert np.all(np.abs(back - R).max(axis=(1, 2)) <= np.where(regular, 8 * EPS / sin, 3 * (np.pi - angle))
                  + 16 * EPS)
    one = rot.rotvec_from_matrix(R[5])                                  # one matrix at a time as well
    np.testing.assert_array_equal(one, log[5])


@pytest.mark.parametrize("axis", [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.6, 0.0, -0.8], [-0.48, 0.6, 0.64]])
def test_log_of_an_exact_half_turn(axis):
    R = 2.0 * np.outer(axis, axis) - np.eye(3)
    v = rot.rotvec_from_matrix(R)
    assert sign_free(v, np.pi * np.array(axis)) < 8 * EPS
    assert v[np.argmax(np.abs(v))] > 0.0                                # the largest component taken positive
    out = np.empty(3)
    krot.rotvec_from_matrix(R, out)
    np.testing.assert_allclose(out, v, rtol=0, atol=4 * EPS)


def test_exp_takes_complex_steps():
    """matrix_from_rotvec's derivative by the complex step (what the identification uses) is the derivative."""
    rng = np.random.default_rng(260304)
    for v in list(rng.normal(size=(20, 3))) + [np.array([1e-13, -2e-13, 0.0])]:
        for k in range(3):
            h = np.zeros(3, complex)
            h[k] = 1e-30j
            d = rot.matrix_from_rotvec(v + h).imag / 1e-30
            e = np.zeros(3)
            e[k] = 1e-6
            fd = (Rotation.from_rotvec(v + e).as_matrix() - Rotation.from_rotvec(v - e).as_matrix()) / 2e-6
            np.testing.assert_allclose(d, fd, rtol=0, atol=1e-8)


def test_inverse_left_jacobian_is_the_log_maps_derivative():
    rng = np.random.default_rng(260305)
    phi = rng.normal(size=(20, 3))
    phi *= rng.uniform(1e-8, 2.5, (20, 1)) / np.linalg.norm(phi, axis=1, keepdims=True)
    J = rot.inverse_left_jacobian(phi)
    for p, Jp in zip(phi, J):
        R = Rotation.from_rotvec(p)
        fd = np.column_stack([(Rotation.from_rotvec(e) * R).as_rotvec() - (Rotation.from_rotvec(-e) * R).as_rotvec()
                              for e in 1e-6 * np.eye(3)]) / 2e-6
        np.testing.assert_allclose(Jp, fd, rtol=0, atol=1e-8)


def test_kernel_twins_equal_the_numpy_face():
    rng = np.random.default_rng(260306)
    v = random_rotvecs(rng)
    R = Rotation.from_rotvec(v).as_matrix()
    q_np, log_np = rot.quaternion_from_matrix(R), rot.rotvec_from_matrix(R)
    out4, out3, M = np.empty(4), np.empty(3), np.empty((3, 3))
    for i in range(N):
        krot.quaternion_from_matrix(R[i], out4)
        np.testing.assert_allclose(out4, q_np[i], rtol=0, atol=2 * EPS)
        krot.rotvec_from_matrix(R[i], out3)
        np.testing.assert_allclose(out3, log_np[i], rtol=0, atol=8 * EPS)
        angle = float(np.linalg.norm(v[i]))
        w = v[i] / angle
        krot.matrix_from_axis_angle(w[0], w[1], w[2], angle, M)
        np.testing.assert_allclose(M, rot.matrix_from_rotvec(v[i]), rtol=0, atol=8 * EPS)


def test_the_pose_quaternion_keeps_these_conventions():
    """equations.quaternion_from_q (the pose's own quaternion) is the w >= 0 quaternion of its matrix."""
    R = np.empty((3, 3))
    for q in random_poses(np.random.default_rng(260307), 100):
        rotation_into(q, R)
        np.testing.assert_allclose(quaternion_from_q(q), rot.quaternion_from_matrix(R), rtol=0, atol=4 * EPS)


def textbook_slerp(a, b, t):
    theta = math.acos(np.clip(a @ b, -1.0, 1.0))
    return (math.sin((1 - t) * theta) * a + math.sin(t * theta) * b) / math.sin(theta)


def test_great_circle_interpolation_of_unit_vectors():
    rng = np.random.default_rng(260308)
    a, b = rng.normal(size=(N, 3)), rng.normal(size=(N, 3))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    b /= np.linalg.norm(b, axis=1, keepdims=True)
    w, angle = rot.great_circle(a, b)
    np.testing.assert_allclose(angle, np.arccos(np.clip(np.sum(a * b, 1), -1, 1)), rtol=0, atol=1e-7)
    np.testing.assert_allclose(rot.angle_between(a, b), angle, rtol=0, atol=4 * EPS)
    np.testing.assert_allclose(rot.rotate_about(a, w, angle), b, rtol=0, atol=8 * EPS)
    t = rng.uniform(0, 1, N)
    mid = rot.rotate_about(a, w, t * angle)
    far = angle > 1e-3
    expect = np.array([textbook_slerp(x, y, s) for x, y, s in zip(a[far], b[far], t[far])])
    np.testing.assert_allclose(mid[far], expect, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(mid, axis=1), 1.0, rtol=0, atol=4 * EPS)
    # equal and opposite vectors: no axis needed, or any axis perpendicular to a
    same, opposite = rot.great_circle(a[:5], a[:5]), rot.great_circle(a[:5], -a[:5])
    np.testing.assert_array_equal(same[1], 0.0)
    np.testing.assert_allclose(opposite[1], np.pi, rtol=0, atol=0)
    np.testing.assert_allclose(np.sum(opposite[0] * a[:5], 1), 0.0, rtol=0, atol=4 * EPS)
    np.testing.assert_allclose(rot.rotate_about(a[:5], opposite[0], opposite[1]), -a[:5], rtol=0, atol=8 * EPS)


def test_quaternion_angle_and_urdf_rpy_against_scipy():
    rng = np.random.default_rng(260309)
    a, b = Rotation.random(N, rng), Rotation.random(N, rng)
    np.testing.assert_allclose(rot.quaternion_angle(a.as_quat(), -b.as_quat()), (a.inv() * b).magnitude(), rtol=0,
                               atol=1e-13)
    tiny = Rotation.from_rotvec(1e-10 * rng.normal(size=(20, 3)))
    np.testing.assert_allclose(rot.quaternion_angle(a[:20].as_quat(), (tiny * a[:20]).as_quat()), tiny.magnitude(),
                               rtol=1e-5, atol=0)
    for r in a:
        np.testing.assert_allclose(rot.rpy_from_matrix(r.as_matrix()), r.as_euler("xyz"), rtol=0, atol=1e-12)


# -- THE unit rule: one decision, one tolerance, one refusal form ---------------------------------------------------

BOUNDARY = [(1.0, True), (1.0 - 0.999e-6, True), (1.0 + 0.999e-6, True), (1.0 - 1.001e-6, False),
            (1.0 + 1.001e-6, False), (0.0, False), (1.1, False), (0.5, False), (math.nan, False), (math.inf, False)]


@pytest.mark.parametrize("norm, unit", BOUNDARY)
def test_every_site_takes_the_same_decision(norm, unit):
    """rotations.is_unit, its kernel twin, the core's quaternion and axis checks, the kernels' target check and the
    tool and part parameters all accept or refuse the same norms (q = (0, 0, 0, norm): its norm is exact)."""
    assert bool(rot.is_unit(norm)) is unit and bool(krot.is_unit(norm)) is unit
    q = np.array([0.0, 0.0, 0.0, norm])
    target = np.array([0.0, 0.0, 1.0, *q])
    assert bool(unit_target(target)) is unit
    k = np.array(q)
    assert bool(krot.unit_quaternion_into(k)) is unit
    np.testing.assert_array_equal(k, [0, 0, 0, 1.0] if unit else q)            # normalised, or left as it was
    sites = [(lambda: unit_quaternion(q), InputShapeError), (lambda: rot.unit_quaternion(q), rot.NotUnitError),
             (lambda: rot.unit_vector(q[1:]), rot.NotUnitError), (lambda: unit_axis(q[1:]), InputShapeError),
             (lambda: Tool(axis=tuple(q[1:])), ConfigError), (lambda: Workpiece(orientation=tuple(q)), ConfigError)]
    for make, error in sites:
        if unit:
            make()
        elif math.isnan(norm) or math.isinf(norm):
            with pytest.raises((error, NonFiniteInputError, ConfigError), match="NaN|Inf|nan|inf|finite"):
                make()
        else:
            with pytest.raises(error, match=rf"must be a unit (vector|quaternion)( \(x, y, z, w\))? \(within 1e-06\), "
                                            rf"got norm {norm:.9g}$"):
                make()


@pytest.mark.parametrize("bad, norm", [([0.0, 0.0, 0.0, 0.0], "0"), ([np.nan, 0.0, 0.0, 1.0], "nan"),
                                       ([0.0, 0.0, 1.1, 0.0], "1.1"), ([0.6, 0.0, 0.0, 0.8 * 1.01], r"1\.00[0-9]+")])
def test_unit_quaternion_refusals(bad, norm):
    with pytest.raises(rot.NotUnitError, match=rf"^quaternion \(x, y, z, w\) must be a unit quaternion "
                                               rf"\(within 1e-06\), got norm {norm}$"):
        rot.unit_quaternion(bad)
    with pytest.raises(ConfigError, match=rf"^part must be a unit quaternion \(within 1e-06\), got norm {norm}$"):
        rot.unit_quaternion(bad, "part", error=ConfigError)
    batch = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 1.0, 0.0, 0.0], bad])
    with pytest.raises(rot.NotUnitError, match=rf"got norm {norm} \(first at index 2\)$"):
        rot.unit_quaternion(batch)
    with pytest.raises(InputShapeError, match=r"4 values \(x, y, z, w\) in its last axis, got shape \(3,\)"):
        rot.unit_quaternion(bad[:3])


def test_unit_checks_normalise_within_the_tolerance():
    rng = np.random.default_rng(260310)
    q = Rotation.random(N, rng).as_quat() * rng.uniform(1 - 0.9e-6, 1 + 0.9e-6, (N, 1))
    u = rot.unit_quaternion(q)
    np.testing.assert_allclose(np.linalg.norm(u, axis=1), 1.0, rtol=0, atol=2 * EPS)
    np.testing.assert_allclose(u, q / np.linalg.norm(q, axis=1, keepdims=True), rtol=0, atol=0)
    for i in range(20):
        np.testing.assert_array_equal(unit_quaternion(q[i]), q[i] / np.linalg.norm(q[i]))
        k = q[i].copy()
        assert krot.unit_quaternion_into(k)
        np.testing.assert_allclose(k, u[i], rtol=0, atol=2 * EPS)
    v = rng.normal(size=(N, 3))
    v *= rng.uniform(1 - 0.9e-6, 1 + 0.9e-6, (N, 1)) / np.linalg.norm(v, axis=1, keepdims=True)
    np.testing.assert_allclose(np.linalg.norm(rot.unit_vector(v), axis=1), 1.0, rtol=0, atol=2 * EPS)
