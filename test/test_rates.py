"""Twist and acceleration from pose-parameter rates against finite differences of the pose itself."""
import numpy as np
import pytest
from helpers import GEOM, Trajectory, random_poses

from upu5dof_ros.core.inverse import inverse_displacement
from upu5dof_ros.core.jacobian import jacobian, twist_residual
from upu5dof_ros.core.rates import accel_from_rates, twist_from_rates

pytestmark = pytest.mark.core


def test_rates_match_finite_differences_and_are_admissible():
    rng = np.random.default_rng(70)
    q = random_poses(rng, 80)
    qd, qdd = rng.uniform(-0.5, 0.5, (80, 5)), rng.uniform(-0.5, 0.5, (80, 5))
    V, A = twist_from_rates(GEOM, q, qd), accel_from_rates(GEOM, q, qd, qdd)
    J = jacobian(inverse_displacement(GEOM, q))
    assert np.max(np.abs(twist_residual(J, V))) < 1e-14
    for k in range(len(q)):
        tr = Trajectory(GEOM, q[k], qd[k], qdd[k])
        np.testing.assert_allclose(V[k], tr.twist(), atol=1e-9)
        np.testing.assert_allclose(A[k], tr.accel(), atol=1e-8)
