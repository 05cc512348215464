"""Singularity measures: the alpha = lambda = 0 slice, unit-free conditioning, det J sign change."""
import numpy as np
import pytest
from helpers import GEOM, random_poses

from upu5dof_ros.core.forward import forward_displacement
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.inverse import actuator_positions, inverse_displacement
from upu5dof_ros.core.jacobian import jacobian
from upu5dof_ros.core.singularity import condition_number, jacobian_determinant, on_symmetric_slice

pytestmark = pytest.mark.core


def J_of(geom, q):
    return jacobian(inverse_displacement(geom, q))


def test_slice_is_singular_with_a_real_self_motion():
    """On alpha = lambda = 0, J has a null twist, and moving along it keeps all five actuators fixed."""
    rng = np.random.default_rng(60)
    for q in random_poses(rng, 50):
        q[[0, 2]] = 0.0
        J = J_of(GEOM, q)
        assert on_symmetric_slice(q)
        assert abs(jacobian_determinant(J)) < 1e-13
        assert condition_number(GEOM, J) > 1e12
        # Self-motion: change beta, re-solve Yo, Zo for the same r2 and r1 = r3 -> same actuators.
        act = actuator_positions(GEOM, q)
        assert forward_displacement(GEOM, act).status == "continuum"


def test_condition_number_is_unit_free():
    """Scaling every length by 1000 (m -> mm) leaves the condition number unchanged (det J does change)."""
    rng = np.random.default_rng(61)
    big = Geometry(1000.0, 600.0)
    for q in random_poses(rng, 100):
        q_mm = q * [1, 1, 1, 1000, 1000]
        c_m, c_mm = condition_number(GEOM, J_of(GEOM, q)), condition_number(big, J_of(big, q_mm))
        assert abs(c_m - c_mm) <= 1e-9 * c_m
        assert abs(jacobian_determinant(J_of(big, q_mm))) > 10 * abs(jacobian_determinant(J_of(GEOM, q)))


def test_det_is_antisymmetric_under_the_mirror():
    """The mirror x -> -x maps (alpha, lambda) to (-alpha, -lambda) and swaps legs 1 and 3: det J changes sign,
    so the sign of det J changes across a hypersurface through alpha = lambda = 0 (errata, observation 4)."""
    rng = np.random.default_rng(63)
    for q in random_poses(rng, 300):
        d, d_mirror = (jacobian_determinant(J_of(GEOM, x)) for x in (q, q * [-1, 1, -1, 1, 1]))
        assert d_mirror == -d or abs(d_mirror + d) <= 1e-12 * abs(d)
        c, c_mirror = (condition_number(GEOM, J_of(GEOM, x)) for x in (q, q * [-1, 1, -1, 1, 1]))
        assert abs(c - c_mirror) <= 1e-9 * c


def test_generic_poses_are_regular():
    rng = np.random.default_rng(62)
    q = random_poses(rng, 1000)
    cond = condition_number(GEOM, jacobian(inverse_displacement(GEOM, q)))
    assert np.all(np.isfinite(cond)) and np.all(cond >= 1.0)
    assert np.median(cond) < 100
