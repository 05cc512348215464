"""Pose conversions: q <-> (o, R) <-> quaternion, the Xo residual, and domain checks."""
import numpy as np
import pytest
from helpers import GEOM, Q_STAR, Rx, Ry, Rz, pose_elementary, random_poses

from upu5dof_ros.core.errors import InputShapeError, NonFiniteInputError, PoseDomainError
from upu5dof_ros.core.pose import (matrix_from_quaternion, pose_from_q, position_quaternion_to_q, q_from_pose,
                                   q_to_position_quaternion, quaternion_from_matrix, rotation_matrix)

pytestmark = pytest.mark.core


def quat_mul(a, b):
    """Hamilton product of xyzw quaternions."""
    av, aw, bv, bw = a[:3], a[3], b[:3], b[3]
    return np.concatenate([aw * bv + bw * av + np.cross(av, bv), [aw * bw - av @ bv]])


def axis_quat(axis, angle):
    return np.concatenate([np.sin(angle / 2) * np.asarray(axis, float), [np.cos(angle / 2)]])


def test_rotation_matches_elementary_product():
    rng = np.random.default_rng(1)
    q = random_poses(rng, 500)
    R = rotation_matrix(q[:, 0], q[:, 1], q[:, 2])
    for k in range(len(q)):
        np.testing.assert_allclose(R[k], Rz(q[k, 0]) @ Rx(q[k, 1]) @ Ry(q[k, 2]), atol=1e-15)


def test_position_satisfies_eq_4c_coplanarity():
    """(R1 R4 r2) = 0: Z, the platform y axis and a2 - A2 are coplanar at every pose (Eq. 4c)."""
    rng = np.random.default_rng(2)
    for q in random_poses(rng, 300):
        o, R = pose_from_q(GEOM, q)
        r2 = o + R @ [0, GEOM.e, 0] - np.array([0, GEOM.E, 0])
        assert abs(np.linalg.det(np.array([[0, 0, 1.0], R[:, 1], r2]))) < 1e-15


def test_q_pose_round_trip_and_xo_residual():
    rng = np.random.default_rng(3)
    q = random_poses(rng, 2000)
    o, R = pose_from_q(GEOM, q)
    back, res = q_from_pose(GEOM, o, R)
    np.testing.assert_allclose(back, q, atol=1e-13)
    assert np.max(np.abs(res)) < 1e-15
    shift = rng.uniform(-0.01, 0.01, len(q))
    _, res = q_from_pose(GEOM, o + shift[:, None] * [1.0, 0, 0], R)
    np.testing.assert_allclose(res, shift, atol=1e-15)


def test_quaternion_matches_composed_axis_angles():
    rng = np.random.default_rng(4)
    for q in random_poses(rng, 500):
        expect = quat_mul(quat_mul(axis_quat([0, 0, 1], q[0]), axis_quat([1, 0, 0], q[1])), axis_quat([0, 1, 0], q[2]))
        got = quaternion_from_matrix(pose_elementary(GEOM, q)[1])
        assert min(np.max(np.abs(got - expect)), np.max(np.abs(got + expect))) < 1e-14


def test_quaternion_round_trip_over_all_rotations():
    """Shepperd branches: random rotations including near-180 degree ones."""
    rng = np.random.default_rng(5)
    quats = rng.normal(size=(5000, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    R = matrix_from_quaternion(quats)
    back = quaternion_from_matrix(R)
    assert np.all(np.minimum(np.max(np.abs(back - quats), 1), np.max(np.abs(back + quats), 1)) < 1e-14)


def test_position_quaternion_round_trip():
    rng = np.random.default_rng(6)
    q = random_poses(rng, 1000)
    pos, quat = q_to_position_quaternion(GEOM, q)
    back, res = position_quaternion_to_q(GEOM, pos, quat)
    np.testing.assert_allclose(back, q, atol=1e-13)
    assert np.max(np.abs(res)) < 1e-14


@pytest.mark.parametrize("bad, err, match", [
    ([np.nan, 0, 0, 0, 1], NonFiniteInputError, "NaN or Inf"),
    ([0, 0, np.inf, 0, 1], NonFiniteInputError, "NaN or Inf"),
    ([0, np.pi / 2, 0, 0, 1], PoseDomainError, r"\|beta\| must be below 90 deg"),
    ([-np.pi / 2, 0, 0, 0, 1], PoseDomainError, r"\|alpha\| must be below 90 deg"),
    ([0, 0, 0, 1], InputShapeError, "5 values"),
])
def test_bad_pose_rejected(bad, err, match):
    with pytest.raises(err, match=match):
        pose_from_q(GEOM, bad)


def test_batch_error_names_first_bad_row():
    q = np.tile(Q_STAR, (4, 1))
    q[2, 1] = 2.0
    with pytest.raises(PoseDomainError, match="index 2"):
        pose_from_q(GEOM, q)
