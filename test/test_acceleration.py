"""Hessian and accelerations against second finite differences along smooth trajectories; Eq. 15c/16d errata."""
import numpy as np
import pytest
from helpers import GEOM, QD_STAR, QDD_STAR, Q_STAR, Trajectory, random_poses
from reference_model import (acceleration_residual, constraint_hessian, hessian, inverse_acceleration,
                             project_acceleration, velocity_bias)

from upu5dof_ros.core.acceleration import forward_acceleration, velocity_bias_direct
from upu5dof_ros.core.inverse import inverse_displacement
from upu5dof_ros.core.jacobian import constraint_line, jacobian
from upu5dof_ros.core.linalg import hat

pytestmark = pytest.mark.core


def parts(q):
    ik = inverse_displacement(GEOM, q)
    line = constraint_line(ik)
    return ik, line, jacobian(ik), hessian(GEOM, ik, line)


def trajectories(seed, n):
    rng = np.random.default_rng(seed)
    for q in random_poses(rng, n):
        yield Trajectory(GEOM, q, rng.uniform(-0.5, 0.5, 5), rng.uniform(-0.5, 0.5, 5))


def test_errata_bias_values_at_reference():
    tr = Trajectory(GEOM, Q_STAR, QD_STAR, QDD_STAR)
    _, _, J, H = parts(Q_STAR)
    np.testing.assert_allclose(velocity_bias(H, tr.twist()),
                               [0.0355566080, 0.0889485349, 0.0516936067, 0.1805390053, 0.156506653, -0.04701284821],
                               atol=1e-9)
    np.testing.assert_allclose(tr.accel(), [-0.314603058, -0.2, 0.15, 0.533272053, 0.317865553, -0.811853504],
                               atol=1e-8)


def test_inverse_acceleration_matches_second_differences():
    for tr in trajectories(40, 40):
        _, _, J, H = parts(tr.q0)
        a_in = inverse_acceleration(J, velocity_bias(H, tr.twist()), tr.accel())
        np.testing.assert_allclose(a_in[:5], tr.actuator_accels(), atol=1e-8)
        assert abs(a_in[5]) < 1e-8


def test_forward_acceleration_recovers_platform_acceleration():
    for tr in trajectories(41, 40):
        _, _, J, H = parts(tr.q0)
        V = tr.twist()
        np.testing.assert_allclose(forward_acceleration(J, velocity_bias(H, V), tr.actuator_accels()), tr.accel(),
                                   atol=1e-7)


def test_acceleration_projection_keeps_angular_part():
    rng = np.random.default_rng(42)
    for tr in trajectories(43, 30):
        _, _, J, H = parts(tr.q0)
        V, A = tr.twist(), tr.accel()
        bad = A + rng.normal(size=6) * 0.1
        b = velocity_bias(H, V)
        P = project_acceleration(J, b, bad)
        assert abs(acceleration_residual(J, b, P)) < 1e-13
        np.testing.assert_array_equal(P[1:], bad[1:])
        only_x = A + np.array([0.07, 0, 0, 0, 0, 0])
        assert project_acceleration(J, b, only_x)[0] == pytest.approx(A[0], abs=1e-8)


def printed_h6(q, ik, line):
    """h6 of Eq. 16g fed with J_d as printed in Eq. 16d (entry (2,2) -1/(E - Yo))."""
    a, b_, _, Yo, _ = q
    ca, sa, ta, tb, cb = np.cos(a), np.sin(a), np.tan(a), np.tan(b_), np.cos(b_)
    K = GEOM.E - Yo
    Jd = (K / ca) * np.array([[0, sa / K, 0, -ta * tb, tb, -1 / ca],
                              [0, -1 / K, 0, 0, 0, 0],
                              [0, -tb / K, 0, sa**2 * tb**2 / ca + ca / cb**2, sa, ta * tb]])
    Jc = np.outer([-sa, ca, 0], [sa * tb, -ca * tb, 1])
    base = np.zeros((6, 6))
    base[3:, :3] = Jc.T
    base[3:, 3:] = (hat(line.d) @ Jc).T
    base[:, 3:] -= (hat(line.c) @ Jd).T
    return base, constraint_hessian(GEOM, ik, line)


def test_regression_eq_16d_printed_jd_breaks_row_6():
    tr = Trajectory(GEOM, Q_STAR, QD_STAR, QDD_STAR)
    ik, line, J, H = parts(Q_STAR)
    V = tr.twist()
    printed, ours = printed_h6(Q_STAR, ik, line)
    assert V @ ours @ V == pytest.approx(-0.04701284821, abs=1e-10)
    assert V @ printed @ V == pytest.approx(-0.04534899319, abs=1e-10)
    assert V @ printed @ V - V @ ours @ V == pytest.approx(V[1] * V[5] * (1 - np.cos(Q_STAR[0])), abs=1e-14)


def test_regression_eq_15c_printed_matrix_is_wrong():
    """lambda_ddot with the printed inline matrix (entry (1,2) -s_a t_b) gives 0.3571, not 0.3."""
    tr = Trajectory(GEOM, Q_STAR, QD_STAR, QDD_STAR)
    a, b_ = Q_STAR[0], Q_STAR[1]
    ca, sa, cb, tb = np.cos(a), np.sin(a), np.cos(b_), np.tan(b_)
    V, A = tr.twist(), tr.accel()
    M = np.array([[-ca, -sa * tb, 0], [-sa * tb, ca * tb, 0], [0, 0, 0]])
    printed = np.array([-sa, ca, 0]) @ A[3:] / cb + QD_STAR[:3] @ M @ V[3:] / cb
    _, _, J, H = parts(Q_STAR)
    assert printed == pytest.approx(0.3570945907, abs=1e-8)
    assert inverse_acceleration(J, velocity_bias(H, V), A)[4] == pytest.approx(QDD_STAR[2], abs=1e-9)


def test_batch_equals_loop():
    rng = np.random.default_rng(44)
    q = random_poses(rng, 100)
    V = rng.normal(size=(100, 6))
    ik = inverse_displacement(GEOM, q)
    line = constraint_line(ik)
    Hb = hessian(GEOM, ik, line)
    biases = velocity_bias(Hb, V)
    for k in range(len(q)):
        np.testing.assert_allclose(biases[k], velocity_bias(parts(q[k])[3], V[k]), rtol=1e-12, atol=1e-14)


def test_direct_bias_equals_hessian_quadratic_form():
    """Two derivations of V^T H V: the Hessian layers (Eqs. 14b-16g) and the vector forms."""
    rng = np.random.default_rng(45)
    q = random_poses(rng, 500)
    V = rng.normal(size=(500, 6))
    ik = inverse_displacement(GEOM, q)
    line = constraint_line(ik)
    np.testing.assert_allclose(velocity_bias_direct(GEOM, ik, line, V), velocity_bias(hessian(GEOM, ik, line), V),
                               rtol=1e-12, atol=1e-12)
