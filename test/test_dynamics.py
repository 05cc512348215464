"""Inverse dynamics against independent physics: the power balance of a body-energy model (energy_oracle), the
potential-energy gradient at rest, the statics of the weight, and the kinetic energy 0.5 v^T M v."""
import numpy as np
import pytest
from energy_oracle import energies, energy, joints
from helpers import Trajectory, derivative, independent_actuators

from upu5dof_ros.core.dynamics import STATICS, MassModel, actuator_dynamics, inverse_dynamics
from upu5dof_ros.core.errors import MassModelError
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.kernels import layout
from upu5dof_ros.core.kernels import dynamics as kd
from upu5dof_ros.core.solve import solve_inverse

pytestmark = pytest.mark.core

#: (L, l): the prototype, a large base with a small platform, a small machine (metres).
GEOMETRIES = (Geometry(1.0, 0.6), Geometry(2.0, 0.5), Geometry(0.3, 0.25))


def random_inertia(rng, mass: float, size: float) -> np.ndarray:
    """A physical inertia tensor about the CoM: that of a random cloud of point masses."""
    r = rng.normal(scale=size, size=(6, 3))
    r -= r.mean(axis=0)
    w = np.full(6, mass / 6)
    return np.einsum("k,kij->ij", w, np.einsum("kl,kl->k", r, r)[:, None, None] * np.eye(3)
                     - np.einsum("ki,kj->kij", r, r))


def random_mass_model(rng, geom: Geometry) -> MassModel:
    """Masses of the order of a steel machine of this size, centres of mass off the joints, full inertias."""
    s = geom.E
    I = random_inertia(rng, 1.0, 0.4 * geom.e)
    m = rng.uniform(5.0, 50.0) * s ** 3
    I *= m
    leg = 1.7 * s
    return MassModel(gravity=tuple(rng.normal(scale=[1.0, 1.0, 3.0]) + [0.0, 0.0, -9.81]), platform_mass=m,
                     platform_com=tuple(rng.normal(scale=0.1 * geom.e, size=3)),
                     platform_inertia=(I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]),
                     lower_mass=rng.uniform(1.0, 10.0) * s ** 3, lower_com=rng.uniform(0.1, 0.6) * leg,
                     lower_inertia=tuple(rng.uniform([0.01, 0.001], [0.5, 0.05]) * s ** 5),
                     upper_mass=rng.uniform(1.0, 10.0) * s ** 3, upper_com=rng.uniform(0.1, 0.6) * leg,
                     upper_inertia=tuple(rng.uniform([0.01, 0.001], [0.5, 0.05]) * s ** 5))


def random_motion(rng, geom: Geometry) -> Trajectory:
    q0 = np.array([rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4),
                   rng.uniform(-0.3, 0.3) * geom.E, rng.uniform(1.6, 2.2) * geom.E])
    scale = np.array([1.0, 1.0, 1.0, geom.E, geom.E])
    return Trajectory(geom, q0, rng.normal(scale=0.5, size=5) * scale, rng.normal(scale=1.0, size=5) * scale)


def random_wrench(rng, geom: Geometry) -> np.ndarray:
    """Of the order of the bodies' weight (random_mass_model scales masses with E^3)."""
    f = 200.0 * geom.E ** 3
    return np.concatenate([rng.normal(scale=f, size=3), rng.normal(scale=f * geom.e, size=3)])


@pytest.mark.parametrize("geom", GEOMETRIES, ids=lambda g: f"E={g.E:.3f}")
def test_actuator_power_is_the_rate_of_body_energy_less_the_external_power(geom):
    """efforts . actuator rates = dE/dt - (F . v_o + T . omega), E from the bodies' positions and orientations."""
    rng = np.random.default_rng(int(geom.E * 1000))
    for _ in range(4):
        mass, motion, wrench = random_mass_model(rng, geom), random_motion(rng, geom), random_wrench(rng, geom)
        V, A = motion.twist(), motion.accel()
        efforts = inverse_dynamics(geom, mass, motion.q(0.0), V, A, wrench, policy="project", tolerance=1e-7).total
        p_act = efforts[:5] @ motion.actuator_rates()
        dEdt = derivative(lambda t: energy(geom, mass, motion.q, t), 0.0, h=1e-3)
        p_ext = wrench @ V
        scale = abs(p_act) + abs(dEdt) + abs(p_ext)
        assert abs(p_act - (dEdt - p_ext)) <= 1e-6 * scale, (p_act, dEdt, p_ext)
        assert abs(dEdt) > 1e-2 * scale                   # the bodies' energy really changes


@pytest.mark.parametrize("geom", GEOMETRIES, ids=lambda g: f"E={g.E:.3f}")
def test_zero_masses_give_the_statics(geom):
    rng = np.random.default_rng(5)
    motion, wrench = random_motion(rng, geom), random_wrench(rng, geom)
    q, V, A = motion.q(0.0), motion.twist(), motion.accel()
    static = solve_inverse(geom, q, V, A, wrench, policy="project", twist_tolerance=1e-7,
                           accel_tolerance=1e-7).efforts
    dyn = inverse_dynamics(geom, STATICS, q, V, A, wrench, policy="project", tolerance=1e-7)
    np.testing.assert_array_equal(dyn.total, static)
    np.testing.assert_array_equal(dyn.gravity, 0.0)
    # the dynamics kernel itself, switched on with all masses zero, adds nothing
    D = np.array(MassModel(platform_mass=1.0).packed)
    D[layout.D_P_MASS] = 0.0
    sol = solve_inverse(geom, q, V, A, wrench, policy="project", twist_tolerance=1e-7, accel_tolerance=1e-7)
    fi, fg = np.empty(6), np.empty(6)
    J = sol.J.copy()
    kd.dynamic_efforts(D, sol.ik.R.copy(), sol.ik.e.copy(), sol.ik.delta.copy(), sol.ik.legs.copy(), J,
                       sol.twist.copy(), sol.accel.copy(), sol.velocity[3], sol.acceleration[3], fi, fg)
    assert np.abs(fi).max() <= 1e-12 * np.abs(static).max() and np.abs(fg).max() == 0.0


@pytest.mark.parametrize("geom", GEOMETRIES, ids=lambda g: f"E={g.E:.3f}")
def test_gravity_at_rest_holds_the_platform_weight_at_its_com(geom):
    """Platform mass only, at rest: the statics (Eq. 12b) of the weight m g applied at the CoM."""
    rng = np.random.default_rng(11)
    for _ in range(5):
        full = random_mass_model(rng, geom)
        mass = MassModel(gravity=full.gravity, platform_mass=full.platform_mass, platform_com=full.platform_com,
                         platform_inertia=full.platform_inertia)
        q = random_motion(rng, geom).q(0.0)
        o, R, _, _ = joints(geom, q)
        weight = mass.platform_mass * np.asarray(mass.gravity)
        arm = R @ np.asarray(mass.platform_com)
        expected = solve_inverse(geom, q, wrench=np.concatenate([weight, np.cross(arm, weight)])).efforts
        dyn = inverse_dynamics(geom, mass, q, np.zeros(6), np.zeros(6))
        np.testing.assert_allclose(dyn.total, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
        np.testing.assert_array_equal(dyn.inertial, 0.0)


@pytest.mark.parametrize("geom", GEOMETRIES, ids=lambda g: f"E={g.E:.3f}")
def test_gravity_at_rest_is_the_gradient_of_the_potential_energy(geom):
    """All seven bodies at rest: efforts . d(actuators)/dq_j = dU/dq_j for each pose parameter (virtual work)."""
    rng = np.random.default_rng(13)
    for _ in range(4):
        mass = random_mass_model(rng, geom)
        q = random_motion(rng, geom).q(0.0)
        grad_U, grad_act = np.empty(5), np.empty((5, 5))
        for j in range(5):
            def along(t, j=j):
                return q + t * np.eye(5)[j]
            grad_U[j] = derivative(lambda t: energies(geom, mass, along, t)[1], 0.0, h=1e-3)
            grad_act[j] = derivative(lambda t: independent_actuators(geom, along(t)), 0.0, h=1e-3)
        expected = np.linalg.solve(grad_act, grad_U)
        got = inverse_dynamics(geom, mass, q, np.zeros(6), np.zeros(6)).gravity[:5]
        np.testing.assert_allclose(got, expected, rtol=1e-8, atol=1e-8 * np.abs(expected).max())


@pytest.mark.parametrize("geom", GEOMETRIES, ids=lambda g: f"E={g.E:.3f}")
def test_mass_matrix_is_symmetric_positive_definite_and_gives_the_kinetic_energy(geom):
    rng = np.random.default_rng(17)
    for _ in range(4):
        mass, motion = random_mass_model(rng, geom), random_motion(rng, geom)
        M = actuator_dynamics(geom, mass, motion.q(0.0)).M
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
        assert np.linalg.eigvalsh(M)[0] > 0.0
        rates = motion.actuator_rates()
        kinetic = energies(geom, mass, motion.q, 0.0)[0]
        assert abs(0.5 * rates @ M @ rates - kinetic) <= 1e-8 * kinetic


@pytest.mark.parametrize("geom", GEOMETRIES, ids=lambda g: f"E={g.E:.3f}")
def test_actuator_form_reassembles_the_efforts(geom):
    """efforts = M a_act + h + gravity + static, and the same for Fc with the M_c row."""
    rng = np.random.default_rng(19)
    for _ in range(4):
        mass, motion, wrench = random_mass_model(rng, geom), random_motion(rng, geom), random_wrench(rng, geom)
        q, V, A = motion.q(0.0), motion.twist(), motion.accel()
        dyn = inverse_dynamics(geom, mass, q, V, A, wrench, policy="project", tolerance=1e-7)
        terms = actuator_dynamics(geom, mass, q, V, policy="project", tolerance=1e-7)
        a_act = motion.actuator_accels()
        scale = np.abs(dyn.total).max()
        np.testing.assert_allclose(terms.M @ a_act + terms.h + terms.gravity + dyn.static[:5], dyn.total[:5],
                                   rtol=0, atol=1e-6 * scale)
        assert abs(terms.M_c @ a_act + terms.h_c + terms.gravity_c + dyn.static[5] - dyn.total[5]) <= 1e-6 * scale
        np.testing.assert_allclose(terms.gravity, dyn.gravity[:5], rtol=1e-12, atol=1e-12 * scale)


def test_batch_equals_single_poses():
    rng = np.random.default_rng(23)
    for geom in GEOMETRIES:
        mass = random_mass_model(rng, geom)
        motions = [random_motion(rng, geom) for _ in range(6)]
        q = np.array([m.q(0.0) for m in motions])
        V = np.array([m.twist() for m in motions])
        A = np.array([m.accel() for m in motions])
        wrench = random_wrench(rng, geom)
        batch = inverse_dynamics(geom, mass, q, V, A, wrench, policy="project", tolerance=1e-7)
        for i in range(len(q)):
            one = inverse_dynamics(geom, mass, q[i], V[i], A[i], wrench, policy="project", tolerance=1e-7)
            for part in ("total", "static", "gravity", "inertial"):
                np.testing.assert_allclose(getattr(batch, part)[i], getattr(one, part), rtol=1e-13, atol=1e-9)


@pytest.mark.parametrize("kwargs, match", [
    ({"platform_mass": -1.0}, r"dynamics\.platform\.mass must be >= 0"),
    ({"lower_mass": float("nan")}, r"dynamics\.legs\.lower_mass must be 1 finite number"),
    ({"upper_com": "abc"}, r"dynamics\.legs\.upper_com must be 1 number"),
    ({"platform_inertia": (1.0, 1.0, 3.0, 0.0, 0.0, 0.0)}, "triangle inequality"),
    ({"platform_inertia": (1.0, 1.0, 1.0, 2.0, 0.0, 0.0)}, "not a rigid body's inertia"),
    ({"upper_inertia": (-0.1, 0.0)}, r"dynamics\.legs\.upper_inertia must be >= 0"),
    ({"gravity": (0.0, 0.0)}, r"dynamics\.gravity must be 3 finite number"),
    ({"platform_com": (0.0, float("inf"), 0.0)}, r"dynamics\.platform\.com must be 3 finite number"),
])
def test_unphysical_mass_models_are_refused(kwargs, match):
    with pytest.raises(MassModelError, match=match):
        MassModel(**kwargs)
