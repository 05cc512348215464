"""Inverse displacement against Eq. 3 (printed correctly), the corrected Eq. 5c, and the errata's numbers."""
import numpy as np
import pytest
from helpers import GEOM, Q_STAR, pose_elementary, random_poses

from upu5dof_ros.core.errors import LegLengthError
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.inverse import inverse_displacement

pytestmark = pytest.mark.core

b = np.sqrt(3.0)


def eq3_platform_joints(q):
    """a_1, a_2, a_3 as printed in Eq. 3 (correct per errata), with R from elementary rotations."""
    o, R = pose_elementary(GEOM, q)
    e = GEOM.e
    x, y = R[:, 0], R[:, 1]
    return np.array([0.5 * (b * e * x - e * y + 2 * o), e * y + o, 0.5 * (-b * e * x - e * y + 2 * o)])


def corrected_5c(q):
    """r_i^2 from the errata's corrected Eq. 5c (a second, scalar derivation)."""
    a, be, l, Yo, Zo = q
    E, e = GEOM.E, GEOM.e
    ca, sa, ta, cb, sb, cl, sl = np.cos(a), np.sin(a), np.tan(a), np.cos(be), np.sin(be), np.cos(l), np.sin(l)
    K = E - Yo
    G = -K * sa * ta * cb + Yo * ca * cb + Zo * sb
    D = Yo * (sa * cl + ca * sb * sl) - Zo * cb * sl
    common = K**2 * ta**2 + Yo**2 + Zo**2 + E**2 + e**2 + E * Yo
    t1 = b * K * ta * (e * ca * cl - e * sa * sb * sl - E)
    r1 = common + t1 + b * e * D - e * G + (e * E / 2) * (b * sa * (cl - cb) + (b * ca + 3 * sa) * sb * sl
                                                          - ca * (3 * cl + cb))
    r2 = K**2 / ca**2 + Zo**2 + e**2 - 2 * e * K * cb / ca + 2 * e * Zo * sb
    r3 = common - t1 - b * e * D - e * G - (e * E / 2) * (b * sa * (cl - cb) + (b * ca - 3 * sa) * sb * sl
                                                          + ca * (3 * cl + cb))
    return np.array([r1, r2, r3])


def test_joints_and_legs_match_eq3_and_definitions():
    rng = np.random.default_rng(10)
    q = random_poses(rng, 1000)
    ik = inverse_displacement(GEOM, q)
    for k in range(len(q)):
        a = eq3_platform_joints(q[k])
        np.testing.assert_allclose(ik.a[k], a, atol=1e-15)
        leg = a - GEOM.base_joints
        np.testing.assert_allclose(ik.legs[k], np.linalg.norm(leg, axis=1), rtol=1e-15)
        np.testing.assert_allclose(ik.delta[k], leg / np.linalg.norm(leg, axis=1)[:, None], atol=1e-15)
        np.testing.assert_allclose(ik.e[k], a - ik.o[k], atol=1e-15)


def test_legs_match_corrected_eq_5c():
    rng = np.random.default_rng(11)
    q = random_poses(rng, 1000)
    r2 = inverse_displacement(GEOM, q).legs ** 2
    np.testing.assert_allclose(r2, np.array([corrected_5c(x) for x in q]), rtol=1e-13)


def test_errata_values_at_reference_pose():
    np.testing.assert_allclose(inverse_displacement(GEOM, Q_STAR).legs ** 2,
                               [1.243833798, 1.124701079, 1.731027894], rtol=1e-9)
    np.testing.assert_allclose(inverse_displacement(GEOM, Q_STAR).o, [0.159314971, 0.08, 1.12], atol=1e-9)


def test_regression_printed_eq_5c_r2_is_wrong():
    """Erratum 5c: the printed r2^2 = Zo^2 - e^2 - 2 e E c_a c_b + K^2/c_a^2 gives 1.0354, not 1.1247."""
    a, be, _, Yo, Zo = Q_STAR
    printed = Zo**2 - GEOM.e**2 - 2 * GEOM.e * GEOM.E * np.cos(a) * np.cos(be) + (GEOM.E - Yo)**2 / np.cos(a)**2
    ours = inverse_displacement(GEOM, Q_STAR).legs[1] ** 2
    assert printed == pytest.approx(1.035386590, abs=1e-9)
    assert abs(printed - ours) > 0.08


def test_regression_printed_eq_4b_xn_is_wrong():
    """Erratum 4b: x_n = -c_b c_l as printed differs from R[2, 0] = -c_b s_l."""
    R = inverse_displacement(GEOM, Q_STAR).R
    assert R[2, 0] == pytest.approx(-0.2603025287, abs=1e-10)
    assert abs(-np.cos(Q_STAR[1]) * np.cos(Q_STAR[2]) - R[2, 0]) > 0.6


def test_regression_printed_eq6_e1x_sign():
    """Erratum 6: e1_x printed (e/2)(b x_l - s_a c_b) = 0.2291; the true e_1 x component is 0.3322."""
    e1 = inverse_displacement(GEOM, Q_STAR).e[0]
    assert e1[0] == pytest.approx(0.332240716, abs=1e-9)


def test_zero_leg_rejected():
    geom = Geometry(1.0, 1.0)          # equal triangles: at q = 0 with Zo = 0 every a_i sits on A_i
    with pytest.raises(LegLengthError, match="coincides with its base joint"):
        inverse_displacement(geom, [0, 0, 0, 0, 0])
