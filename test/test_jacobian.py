"""J against finite differences of the geometry and the reciprocal screw of the UPU joints; velocities."""
import numpy as np
import pytest
from helpers import GEOM, QD_STAR, QDD_STAR, Q_STAR, Trajectory, pose_elementary, random_poses, upu_joint_twists
from reference_model import inverse_velocity

from upu5dof_ros.core.errors import InadmissibleMotionError, SingularPoseError
from upu5dof_ros.core.inverse import inverse_displacement
from upu5dof_ros.core.jacobian import (constraint_line, euler_rate_rows, forward_velocity, jacobian, project_twist,
                                       require_admissible, twist_residual)

pytestmark = pytest.mark.core


def trajectories(seed, n):
    rng = np.random.default_rng(seed)
    for q in random_poses(rng, n):
        yield Trajectory(GEOM, q, rng.uniform(-0.5, 0.5, 5), rng.uniform(-0.5, 0.5, 5))


def J_at(q):
    return jacobian(inverse_displacement(GEOM, q))


def test_errata_twist_at_reference():
    tr = Trajectory(GEOM, Q_STAR, QD_STAR, QDD_STAR)
    np.testing.assert_allclose(tr.twist(), [0.180913994, 0.12, -0.07, -0.434553044, 0.373172360, 0.290885188],
                               atol=1e-9)


def test_inverse_velocity_matches_finite_differences():
    """J V = (r_dot, alpha_dot, lambda_dot, 0) with V and the rates both from finite differences."""
    for tr in trajectories(20, 60):
        JV = inverse_velocity(J_at(tr.q0), tr.twist())
        np.testing.assert_allclose(JV[:5], tr.actuator_rates(), atol=1e-9)
        assert abs(JV[5]) < 1e-9


def test_forward_velocity_recovers_twist():
    for tr in trajectories(21, 60):
        np.testing.assert_allclose(forward_velocity(J_at(tr.q0), tr.actuator_rates()), tr.twist(), atol=1e-8)


def test_euler_rate_rows_are_dual_to_joint_axes():
    """Rows of Eq. 10d are the inverse of [R1 R2 R4] (columns), computed numerically here."""
    rng = np.random.default_rng(22)
    for q in random_poses(rng, 200):
        o, R = pose_elementary(GEOM, q)
        axes = np.column_stack([[0, 0, 1.0], [np.cos(q[0]), np.sin(q[0]), 0], R[:, 1]])
        np.testing.assert_allclose(euler_rate_rows(q), np.linalg.inv(axes), atol=1e-13)


def test_constraint_row_is_reciprocal_to_upu_joint_screws():
    """Row 6 equals the unit-force wrench reciprocal to the twists of R1, R2, P, R3, R4 (null space by SVD)."""
    rng = np.random.default_rng(23)
    for q in random_poses(rng, 300):
        T = upu_joint_twists(GEOM, q)
        _, _, vt = np.linalg.svd(T)
        w = vt[-1]                                   # wrench [F; M about o] with T @ w = 0 (power-reciprocal)
        w = w / np.linalg.norm(w[:3])
        row = J_at(q)[5]
        w = w if w[:3] @ row[:3] > 0 else -w
        np.testing.assert_allclose(row, w, atol=1e-12)


def test_constraint_point_on_both_joint_axes():
    rng = np.random.default_rng(24)
    for q in random_poses(rng, 200):
        ik = inverse_displacement(GEOM, q)
        Q = constraint_line(ik).Q
        assert abs(Q[0]) < 1e-14 and abs(Q[1] - GEOM.E) < 1e-14           # on R1: x = 0, y = E
        np.testing.assert_allclose(np.cross(Q - ik.o, ik.R[:, 1]), 0, atol=1e-14)  # on R4: o + t y


def test_regression_eq_11d_printed_q_is_wrong():
    ik = inverse_displacement(GEOM, Q_STAR)
    Q = constraint_line(ik).Q
    K, tb, cb = GEOM.E - Q_STAR[3], np.tan(Q_STAR[1]), np.cos(Q_STAR[1])
    assert Q[2] == pytest.approx(1.003216, abs=1e-6)
    assert Q_STAR[4] + K * tb / cb == pytest.approx(1.006036, abs=1e-6)     # printed t_b / c_b


def test_regression_eq_11a_sign_is_wrong():
    """[c; c x d] V (Eq. 11a as printed) is not 0 for an admissible twist; [c; d x c] V (Eq. 12a) is."""
    tr = Trajectory(GEOM, Q_STAR, QD_STAR, QDD_STAR)
    ik = inverse_displacement(GEOM, Q_STAR)
    line = constraint_line(ik)
    V = tr.twist()
    printed = np.concatenate([line.c, np.cross(line.c, line.d)]) @ V
    assert printed == pytest.approx(0.4177950121, abs=1e-8)
    assert abs(twist_residual(J_at(Q_STAR), V)) < 1e-9


def test_twist_projection():
    rng = np.random.default_rng(25)
    for tr in trajectories(26, 50):
        J = J_at(tr.q0)
        V = tr.twist()
        np.testing.assert_allclose(project_twist(J, V), V, atol=1e-9)        # admissible: unchanged
        bad = V + rng.normal(size=6) * 0.1
        P = project_twist(J, bad)
        assert abs(twist_residual(J, P)) < 1e-14
        np.testing.assert_array_equal(P[1:], bad[1:])                        # only v_x changes


def test_projected_twist_is_the_rate_of_recomputed_xo():
    """v_x after projection equals d/dt [(E - Yo) tan alpha] along the trajectory."""
    for tr in trajectories(27, 30):
        V = tr.twist()
        bad = V.copy()
        bad[0] += 0.05
        assert project_twist(J_at(tr.q0), bad)[0] == pytest.approx(V[0], abs=1e-9)


def test_inadmissible_twist_rejected():
    with pytest.raises(InadmissibleMotionError, match="violates the 5-DoF constraint"):
        require_admissible(np.array(1e-3), 1e-6, "twist")


def test_forward_velocity_refused_at_singular_pose():
    with pytest.raises(SingularPoseError, match="forward velocity needs J\\^-1"):
        forward_velocity(J_at([0, 0.1, 0, 0, 1.1]), np.ones(5))


def test_batch_equals_loop():
    rng = np.random.default_rng(28)
    q = random_poses(rng, 200)
    Jb = jacobian(inverse_displacement(GEOM, q))
    for k in range(len(q)):
        np.testing.assert_array_equal(Jb[k], J_at(q[k]))
