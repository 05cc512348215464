"""Statics (Eq. 12b) by virtual work and by wrench balance of physical leg models; Eq. 12c and rod loads."""
import numpy as np
import pytest
from helpers import GEOM, PAPER_WRENCH, QD_STAR, QDD_STAR, Q_STAR, Trajectory, power, random_poses, upu_joint_twists

from upu5dof_ros.core.errors import SingularPoseError
from upu5dof_ros.core.inverse import inverse_displacement
from upu5dof_ros.core.jacobian import constraint_line, jacobian
from upu5dof_ros.core.statics import actuator_efforts, paper_constraint_torque, rod_loads

pytestmark = pytest.mark.core


def solve(q, w=PAPER_WRENCH):
    ik = inverse_displacement(GEOM, q)
    J = jacobian(ik)
    f = actuator_efforts(J, w)
    return ik, J, f, constraint_line(ik)


def random_wrench(rng):
    return np.concatenate([rng.normal(scale=5e4, size=3), rng.normal(scale=2e3, size=3)])


def test_errata_efforts_at_reference_pose():
    _, _, f, _ = solve(Q_STAR)
    np.testing.assert_allclose(f, [-162796.43, -26991.13, 132204.08, -7114.36, -86095.56, -24183.43], rtol=0,
                               atol=0.005)   # the errata quotes two decimals


def test_virtual_work_with_finite_difference_rates():
    """sum(effort * actuator rate) + [F; T] . V = 0, rates and V from finite differences, not from J."""
    rng = np.random.default_rng(30)
    for q in random_poses(rng, 60):
        tr = Trajectory(GEOM, q, rng.uniform(-0.5, 0.5, 5), np.zeros(5))
        w = random_wrench(rng)
        f = solve(q, w)[2]
        work = f[:5] @ tr.actuator_rates() + w @ tr.twist()
        scale = np.abs(f[:5]) @ np.abs(tr.actuator_rates()) + np.abs(w) @ np.abs(tr.twist())
        assert abs(work) <= 1e-9 * scale


def test_wrench_balance_with_physical_leg_models():
    """SPS legs push along delta_i at a_i; the UPU leg's wrench does power T_alpha, 0, Fa2, 0, T_lambda on the
    twists of R1, R2, P, R3, R4 (joint efforts), and its remaining part is Fc along c through Q."""
    rng = np.random.default_rng(31)
    for q in random_poses(rng, 200):
        w = random_wrench(rng)
        ik, J, f, line = solve(q, w)
        sps = [np.concatenate([ik.delta[i], np.cross(ik.e[i], ik.delta[i])]) for i in (0, 2)]
        w2 = -w - f[0] * sps[0] - f[2] * sps[1]          # what the UPU leg must supply for equilibrium
        powers = [power(w2, t) for t in upu_joint_twists(GEOM, q)]
        scale = np.max(np.abs(f))
        np.testing.assert_allclose(powers, [f[3], 0.0, f[1], 0.0, f[4]], atol=1e-10 * scale)
        # The part of w2 reciprocal to all five joints is Fc times the unit force on the line (Q, c).
        Fc_line = np.concatenate([line.c, np.cross(line.Q - ik.o, line.c)])
        residual = w2 - f[1] * J[1] - f[3] * J[3] - f[4] * J[4]
        np.testing.assert_allclose(residual, f[5] * Fc_line, atol=1e-10 * scale)


def test_paper_tc_tb_and_rod_loads_at_reference():
    """Values of the errata's independent model at q* with the paper's load."""
    ik, J, f, line = solve(Q_STAR)
    Tc, Tb = paper_constraint_torque(ik, line, f)
    rod = rod_loads(J, f, ik, GEOM.base_joints[1])
    assert Tc == pytest.approx(2792.745866, abs=1e-5)
    assert Tb == pytest.approx(-25646.99349, abs=1e-4)
    assert rod.torsion == pytest.approx(12805.27, abs=0.01)
    assert rod.bending_platform_norm == pytest.approx(87929, abs=1)
    assert rod.bending_base_norm == pytest.approx(113576, abs=1)


def test_rod_torsion_closed_form():
    """T_rod = [(T_alpha + Fc r2 c_theta) sin(theta - beta) + T_lambda c_theta] / c_b (errata, second derivation)."""
    rng = np.random.default_rng(32)
    for q in random_poses(rng, 300):
        ik, J, f, line = solve(q, random_wrench(rng))
        d2 = ik.delta[1]
        theta = np.arctan2(d2[2], -np.sin(q[0]) * d2[0] + np.cos(q[0]) * d2[1])
        closed = (((f[3] + f[5] * ik.legs[1] * np.cos(theta)) * np.sin(theta - q[1]) + f[4] * np.cos(theta))
                  / np.cos(q[1]))
        rod = rod_loads(J, f, ik, GEOM.base_joints[1])
        assert rod.torsion == pytest.approx(closed, abs=1e-10 * np.max(np.abs(f)))


def test_tb_is_the_change_of_bending_moment_along_the_rod():
    rng = np.random.default_rng(33)
    for q in random_poses(rng, 200):
        ik, J, f, line = solve(q, random_wrench(rng))
        rod = rod_loads(J, f, ik, GEOM.base_joints[1])
        _, Tb = paper_constraint_torque(ik, line, f)
        assert np.linalg.norm(rod.bending_base - rod.bending_platform) == pytest.approx(abs(Tb), rel=1e-10)


def test_regression_eq_12c_tc_is_not_the_rod_torsion():
    """Tc (Eq. 12c) = -T_rod + T_lambda q_lambda.delta2 + T_alpha (q_alpha - R1).delta2: differs from +-T_rod."""
    ik, J, f, line = solve(Q_STAR)
    Tc, _ = paper_constraint_torque(ik, line, f)
    rod = rod_loads(J, f, ik, GEOM.base_joints[1])
    d2 = ik.delta[1]
    extra = f[4] * J[4, 3:] @ d2 + f[3] * (J[3, 3:] - [0, 0, 1]) @ d2
    assert Tc == pytest.approx(-rod.torsion + extra, rel=1e-12)
    assert min(abs(Tc - rod.torsion), abs(Tc + rod.torsion)) > 1e3


def test_regression_eq_11a_sign_breaks_virtual_work():
    tr = Trajectory(GEOM, Q_STAR, QD_STAR, QDD_STAR)
    ik, J, _, line = solve(Q_STAR)
    J11a = J.copy()
    J11a[5, 3:] = np.cross(line.c, line.d)
    f = np.linalg.solve(J11a.T, -PAPER_WRENCH)
    assert abs(f[:5] @ tr.actuator_rates() + PAPER_WRENCH @ tr.twist()) > 1e3


def test_statics_refused_at_singular_pose():
    ik = inverse_displacement(GEOM, [0, 0.1, 0, 0.0, 1.1])
    with pytest.raises(SingularPoseError, match="statics needs J\\^-1"):
        actuator_efforts(jacobian(ik), PAPER_WRENCH)


def test_batch_equals_loop():
    rng = np.random.default_rng(34)
    q = random_poses(rng, 100)
    ik = inverse_displacement(GEOM, q)
    J = jacobian(ik)
    fb = actuator_efforts(J, PAPER_WRENCH)
    rod = rod_loads(J, fb, ik, GEOM.base_joints[1])
    for k in range(len(q)):
        ik1, J1, f1, _ = solve(q[k])
        np.testing.assert_allclose(fb[k], f1, rtol=1e-12)
        assert rod.torsion[k] == pytest.approx(rod_loads(J1, f1, ik1, GEOM.base_joints[1]).torsion, rel=1e-12)
