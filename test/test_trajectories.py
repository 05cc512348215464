"""The demo trajectory: exact rates (finite differences) and inside the default limits, off the singular slice."""
import numpy as np
from helpers import GEOM, derivative

from upu5dof_ros.config import load_settings
from upu5dof_ros.core.inverse import inverse_displacement
from upu5dof_ros.core.jacobian import jacobian
from upu5dof_ros.core.singularity import condition_number
from upu5dof_ros.core.trajectories import demo_trajectory


def test_rates_are_exact():
    for t0 in np.linspace(0, 20, 13):
        q, qd, qdd = demo_trajectory(t0)
        np.testing.assert_allclose(qd, derivative(lambda t: demo_trajectory(t)[0], t0), atol=1e-10)
        np.testing.assert_allclose(qdd, derivative(lambda t: demo_trajectory(t)[0], t0, order=2), atol=1e-8)


def test_inside_default_limits_over_a_full_period():
    s = load_settings()
    q = demo_trajectory(np.linspace(0, 100, 20001))[0]
    ik = inverse_displacement(GEOM, q)
    assert np.all(s.limits.inside(q, ik.legs))
    assert np.max(condition_number(GEOM, jacobian(ik))) < s.limits.max_condition / 10
    assert np.min(np.abs(q[:, 0]) + np.abs(q[:, 2])) > 0.1
