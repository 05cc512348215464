"""The single-pose float fast path (core.scalar, used by solve_inverse, mode_motion and single-vector FK) against
the batch core, which the other tests check against finite differences, joint screws and the errata."""
import numpy as np
import pytest
from helpers import GEOM, random_poses

from upu5dof_ros.core.acceleration import forward_acceleration, inverse_acceleration, velocity_bias_direct
from upu5dof_ros.core.errors import NonFiniteInputError, PoseDomainError
from upu5dof_ros.core.inverse import inverse_displacement
from upu5dof_ros.core.jacobian import constraint_line, forward_velocity, inverse_velocity, jacobian
from upu5dof_ros.core.rates import accel_from_rates, twist_from_rates
from upu5dof_ros.core.singularity import condition_number, jacobian_determinant
from upu5dof_ros.core.solve import mode_motion, solve_inverse
from upu5dof_ros.core.statics import actuator_efforts, paper_constraint_torque, rod_loads

N = 2000


@pytest.fixture(scope="module")
def batch():
    rng = np.random.default_rng(80)
    q = random_poses(rng, N)
    qd = rng.uniform(-0.5, 0.5, (N, 5))
    V = twist_from_rates(GEOM, q, qd)
    A = accel_from_rates(GEOM, q, qd, rng.uniform(-0.5, 0.5, (N, 5)))
    W = np.concatenate([rng.normal(scale=5e4, size=(N, 3)), rng.normal(scale=2e3, size=(N, 3))], axis=1)
    ik = inverse_displacement(GEOM, q)
    line = constraint_line(GEOM, ik)
    J = jacobian(GEOM, ik)
    f = actuator_efforts(J, W)
    bias = velocity_bias_direct(GEOM, ik, line, V)
    Tc, Tb = paper_constraint_torque(ik, line, f)
    return dict(q=q, V=V, A=A, W=W, ik=ik, line=line, J=J, f=f, bias=bias, Tc=Tc, Tb=Tb,
                rod=rod_loads(J, f, ik, GEOM.base_joints[1]), rates=inverse_velocity(J, V),
                a_in=inverse_acceleration(J, bias, A), cond=condition_number(GEOM, J), det=jacobian_determinant(J))


def test_solve_inverse_equals_batch_chain(batch):
    b = batch
    for k in range(N):
        s = solve_inverse(GEOM, b["q"][k], b["V"][k], b["A"][k], b["W"][k], twist_tolerance=1e-10,
                          accel_tolerance=1e-9)
        np.testing.assert_allclose(s.ik.a, b["ik"].a[k], atol=1e-14)
        np.testing.assert_allclose(s.ik.legs, b["ik"].legs[k], rtol=1e-14)
        np.testing.assert_allclose(s.ik.R, b["ik"].R[k], atol=1e-15)
        np.testing.assert_allclose(s.J, b["J"][k], atol=1e-13)
        np.testing.assert_allclose(s.line.Q, b["line"].Q[k], atol=1e-13)
        np.testing.assert_allclose(s.velocity, b["rates"][k][:5], atol=1e-13)
        np.testing.assert_allclose(s.acceleration, b["a_in"][k][:5], atol=1e-12)
        scale = np.max(np.abs(b["f"][k]))
        np.testing.assert_allclose(s.efforts, b["f"][k], atol=1e-11 * scale)
        assert s.Tc == pytest.approx(b["Tc"][k], abs=1e-11 * scale)
        assert s.Tb == pytest.approx(b["Tb"][k], abs=1e-11 * scale)
        assert s.rod.torsion == pytest.approx(b["rod"].torsion[k], abs=1e-11 * scale)
        np.testing.assert_allclose(s.rod.bending_base, b["rod"].bending_base[k], atol=1e-11 * scale)
        assert s.condition == pytest.approx(b["cond"][k], rel=1e-9)
        assert s.det == pytest.approx(b["det"][k], rel=1e-9)


def test_mode_motion_equals_batch_forward_velocity_and_acceleration(batch):
    b = batch
    rates, acc = b["rates"][:, :5], b["a_in"][:, :5]
    V = forward_velocity(b["J"], rates)
    A = forward_acceleration(b["J"], velocity_bias_direct(GEOM, b["ik"], b["line"], V), acc)
    for k in range(0, N, 4):
        m = mode_motion(GEOM, b["q"][k], rates[k], acc[k])
        np.testing.assert_allclose(m.twist, V[k], atol=1e-11)
        np.testing.assert_allclose(m.accel, A[k], atol=1e-10)
        np.testing.assert_allclose(m.position, b["ik"].o[k], atol=1e-15)


def test_singular_pose_gives_no_efforts_in_both_paths():
    s = solve_inverse(GEOM, [0.0, 0.1, 0.0, 0.0, 1.1], wrench=np.ones(6))
    assert s.efforts is None and any("singular" in n for n in s.notes)
    m = mode_motion(GEOM, np.array([0.0, 0.1, 0.0, 0.0, 1.1]), np.ones(5), None)
    assert m.twist is None and any("singular" in n for n in m.notes)


@pytest.mark.parametrize("q, err, match", [
    ([0, 0, np.nan, 0, 1], NonFiniteInputError, "NaN or Inf"),
    ([0, 1.5708, 0, 0, 1], PoseDomainError, r"\|beta\| must be below 90 deg"),
])
def test_bad_input_same_errors(q, err, match):
    with pytest.raises(err, match=match):
        solve_inverse(GEOM, q)


def test_pose_decomposition_and_condition_equal_batch():
    from upu5dof_ros.core import scalar
    from upu5dof_ros.core.pose import position_quaternion_to_q, q_to_position_quaternion
    rng = np.random.default_rng(81)
    q = random_poses(rng, 500)
    pos, quat = q_to_position_quaternion(GEOM, q)
    pos = pos + rng.normal(scale=1e-3, size=pos.shape)
    qb, resb = position_quaternion_to_q(GEOM, pos, quat)
    cond = condition_number(GEOM, jacobian(GEOM, inverse_displacement(GEOM, q)))
    for k in range(len(q)):
        qs, res = scalar.q_from_position_quaternion(GEOM, pos[k], quat[k])
        np.testing.assert_allclose(qs, qb[k], atol=1e-14)
        assert res == pytest.approx(resb[k], abs=1e-15)
        J = scalar.jacobian_rows(scalar.pose_terms(GEOM, q[k]))
        assert scalar.condition_number(GEOM, J) == pytest.approx(cond[k], rel=1e-10)


def test_quaternion_from_q_equals_matrix_route():
    from upu5dof_ros.core import scalar
    from upu5dof_ros.core.pose import q_to_position_quaternion
    rng = np.random.default_rng(82)
    q = random_poses(rng, 500)
    _, quat = q_to_position_quaternion(GEOM, q)
    for k in range(len(q)):
        np.testing.assert_allclose(scalar.quaternion_from_q(q[k]), quat[k], atol=1e-15)


def test_pose_distance_equals_batch():
    from upu5dof_ros.core import scalar
    from upu5dof_ros.core.forward import pose_distance
    rng = np.random.default_rng(83)
    a, b = random_poses(rng, 200), random_poses(rng, 200)
    d = pose_distance(GEOM, a, b)
    for k in range(200):
        assert scalar.pose_distance(GEOM, a[k], b[k]) == pytest.approx(d[k], rel=1e-14)
