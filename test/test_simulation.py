"""The simulated machine without ROS: energy of the bodies (energy_oracle), inverse dynamics replayed as forward
dynamics, hard stops, the drive servo, stopping before singularities; joint-trajectory interpolation."""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from energy_oracle import energies
from helpers import derivative, independent_actuators

from upu5dof_ros.config import load_settings
from upu5dof_ros.core.dynamics import inverse_dynamics
from upu5dof_ros.core.errors import NonFiniteInputError, SimulationError
from upu5dof_ros.core.mass import MassModel
from upu5dof_ros.core.rates import accel_from_rates, twist_from_rates
from upu5dof_ros.core.simulation import SIM_ILL_CONDITIONED, SIM_NO_POSE, CommandRows
from upu5dof_ros.sim.interpolation import TrajectorySpline
from upu5dof_ros.sim.machine import Simulator

# Long runs (thousands of steps) are compiled-only; test_paths compares a short run compiled vs interpreted.
core = pytest.mark.core

EXAMPLE = load_settings(Path(__file__).resolve().parent.parent / "msg_config" / "upu5dof_dynamics_example.yaml")
GEOM, MASS, LIMITS, HOME = EXAMPLE.geometry, EXAMPLE.mass, EXAMPLE.limits, np.array(EXAMPLE.home)


def simulator(mass=MASS, limits=LIMITS, **sim):
    return Simulator(GEOM, mass, limits, replace(EXAMPLE.sim, **sim), HOME)


def pose_rates(q, act_rates):
    """Pose-parameter rates of actuator rates, through d(actuators)/dq of the elementary geometry (FD)."""
    P = np.column_stack([derivative(lambda t, j=j: independent_actuators(GEOM, q + t * np.eye(5)[j]), 0.0, h=1e-4)
                         for j in range(5)])
    return np.linalg.solve(P, act_rates)


def body_energy(mass, sim):
    """(kinetic, potential) of the simulator's state, from the bodies (energy_oracle) along q + t q_dot."""
    qd = pose_rates(sim.q, sim.rates)
    return energies(GEOM, mass, lambda t: sim.q + t * qd, 0.0)


def test_free_motion_without_gravity_keeps_the_bodies_energy():
    """Zero gravity, zero efforts, no servo (effort mode): the body-sum energy drifts < 1e-6 over 5 s at 1 kHz."""
    mass = replace(MASS, gravity=(0.0, 0.0, 0.0))
    sim = simulator(mass, command_interface="effort")
    sim.set_state(sim.positions, [0.004, -0.003, 0.005, 0.01, -0.012])
    e0 = sum(body_energy(mass, sim))
    n = 5000
    report = sim.step(n, CommandRows.zeros(n), np.zeros(6))
    assert report.ok and report.steps == n and not report.contact.any()
    assert np.abs(sim.positions - simulator().positions).max() > 5e-3      # it moved
    assert abs(sum(body_energy(mass, sim)) - e0) <= 1e-6 * e0


def test_falling_under_gravity_trades_potential_for_kinetic_energy():
    sim = simulator(command_interface="effort")
    k0, u0 = body_energy(MASS, sim)
    n = 80
    assert sim.step(n, CommandRows.zeros(n), np.zeros(6)).ok
    k1, u1 = body_energy(MASS, sim)
    assert k0 == pytest.approx(0.0, abs=1e-12) and u0 - u1 > 1.0
    assert abs((k1 - k0) + (u1 - u0)) <= 1e-6 * (u0 - u1)


def test_inverse_dynamics_efforts_replayed_reproduce_the_trajectory():
    """Efforts of the inverse dynamics along q(t), applied in effort mode (sampled at the RK4 half steps),
    reproduce the actuator trajectory to 1e-6 m over 1 s."""
    sim = simulator(command_interface="effort")
    amp, w = np.array([0.05, 0.04, -0.05, 0.02, 0.03]), np.array([2.0, 3.0, 2.5, 1.5, 3.5])

    def q_of(t):
        return HOME + amp * np.sin(np.multiply.outer(t, w))

    n = 1000
    t = np.arange(2 * n + 1) * 0.5 * sim.h
    q = q_of(t)
    qd, qdd = amp * w * np.cos(np.multiply.outer(t, w)), -amp * w * w * np.sin(np.multiply.outer(t, w))
    wrench = np.array([20.0, -10.0, 30.0, 2.0, -1.0, 1.5])
    tau = inverse_dynamics(GEOM, MASS, q, twist_from_rates(GEOM, q, qd), accel_from_rates(GEOM, q, qd, qdd),
                           wrench, policy="project", tolerance=1e-7).total[:, :5]
    sim.set_state(independent_actuators(GEOM, q[0]), derivative(lambda s: independent_actuators(GEOM, q_of(s)), 0.0))
    C = CommandRows.zeros(n)
    C.efforts[:] = tau
    worst = 0.0
    for k in range(10):                                     # 10 calls of 100 steps, as the node does
        report = sim.step(100, C.window(100 * k, 100), wrench)
        assert report.ok
        worst = max(worst, np.abs(sim.positions - independent_actuators(GEOM, q[200 * (k + 1)])).max())
    assert worst <= 1e-6


def test_position_servo_equilibrium_carries_the_weight():
    """Holding x_ref, the servo's static equilibrium is x = x_ref - g(x) / kp (g the gravity efforts of the
    inverse dynamics there): started there at rest, the machine stays, and the drives report g."""
    sim = simulator()
    x_ref, kp = sim.positions.copy(), np.array(EXAMPLE.sim.kp)
    x = x_ref.copy()
    for _ in range(30):                                   # fixed point of x = x_ref - g(x) / kp
        sim.set_state(x, np.zeros(5))
        x = x_ref - inverse_dynamics(GEOM, MASS, sim.q, np.zeros(6), np.zeros(6)).gravity[:5] / kp
    sim.set_state(x, np.zeros(5))
    gravity = inverse_dynamics(GEOM, MASS, sim.q, np.zeros(6), np.zeros(6)).gravity[:5]
    n = 500
    C = sim.hold(n)
    C.positions[:] = x_ref
    report = sim.step(n, C, np.zeros(6))
    assert report.ok
    np.testing.assert_allclose(report.effort, gravity, rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(sim.positions, x, rtol=0, atol=1e-9)
    assert np.abs(sim.rates).max() < 1e-8 and np.abs(x - x_ref).max() > 1e-6


def test_a_small_step_command_is_tracked_by_the_servo():
    sim = simulator()
    n = 4000
    C = sim.hold(n)
    C.positions[:, 1] += 0.01                               # r2 one centimetre longer
    ff = inverse_dynamics(GEOM, MASS, sim.q, np.zeros(6), np.zeros(6)).gravity[:5]
    C.efforts[:] = ff                                       # gravity feed-forward, as the inverse node gives it
    target = C.positions[0]
    assert sim.step(n, C, np.zeros(6)).ok
    assert np.abs(sim.positions - target).max() < 2e-4     # within the weight's change over the move, / kp


def test_stroke_end_is_a_hard_stop():
    """A command beyond leg_max: the leg rests on the stop (inelastic: no bounce, no penetration), the contact is
    reported, and the other actuators keep their commands."""
    sim = simulator()
    sim.set_state(sim.positions + [0.2, 0.0, 0.0, 0.0, 0.0], np.zeros(5))    # r1 near the end of its stroke
    n = 2000
    C = sim.hold(n)
    C.positions[:, 0] = LIMITS.leg_max + 0.005               # beyond it
    C.efforts[:] = inverse_dynamics(GEOM, MASS, sim.q, np.zeros(6), np.zeros(6)).gravity[:5]
    report = sim.step(n, C, np.zeros(6))
    assert report.ok
    assert report.contact[0] == 1.0 and not report.contact[1:].any()
    assert sim.positions[0] == LIMITS.leg_max and abs(sim.rates[0]) < 1e-12
    np.testing.assert_allclose(sim.positions[1:], C.positions[0, 1:], atol=5e-3)   # the servos hold the rest (reaction)


def test_the_simulation_stops_before_leaving_the_regular_workspace():
    """Led slowly towards the singular slice alpha = lambda = 0 (the condition number grows without bound near
    it), the simulator stops once the condition number passes limits.max_condition, at the last good state, and
    says so; it then refuses to move until reset."""
    sim = simulator()
    n = 4000
    C = sim.hold(n)
    ramp = np.clip(np.linspace(0.0, 1.6, 2 * n + 1), 0.0, 1.0)[:, None]       # 2.5 s to the slice, then held
    C.positions[:, 3:5] = C.positions[0, 3:5] * (1.0 - ramp)
    C.efforts[:] = inverse_dynamics(GEOM, MASS, sim.q, np.zeros(6), np.zeros(6)).gravity[:5]
    report = sim.step(n, C, np.zeros(6))
    assert report.status == SIM_ILL_CONDITIONED and report.steps < n and sim.stopped
    assert report.condition > LIMITS.max_condition and np.isfinite(sim.y).all()
    assert report.steps > 100                                                   # it got under way first
    assert sim.step(1, sim.hold(1), np.zeros(6)).steps == 0
    sim.reset()
    assert sim.step(1, sim.hold(1), np.zeros(6)).ok


def test_a_violent_command_stops_the_simulation_cleanly():
    """A step of the motor angles onto the singular slice at full effort: whatever stops the simulation (the
    condition number, or the pose tracking in the fast motion), the state stays finite and the stop is reported."""
    sim = simulator()
    n = 3000
    C = sim.hold(n)
    C.positions[:, 3] = C.positions[:, 4] = 0.0
    report = sim.step(n, C, np.zeros(6))
    assert report.status in (SIM_ILL_CONDITIONED, SIM_NO_POSE) and report.steps < n and sim.stopped
    assert np.isfinite(sim.y).all() and np.isfinite(sim.q).all()


@core
def test_bad_state_and_commands_are_refused():
    sim = simulator()
    with pytest.raises(NonFiniteInputError, match="5 finite positions"):
        sim.set_state([np.nan, 1, 1, 0, 0], np.zeros(5))
    with pytest.raises(SimulationError, match="outside the limits"):
        sim.set_state(sim.positions + [0.0, 0, 0, 0.5, 0], np.zeros(5))        # alpha = 0.65 > 0.6
    with pytest.raises(NonFiniteInputError, match="finite rows"):
        C = sim.hold(2)
        C.positions[1, 0] = np.inf
        sim.step(2, C, np.zeros(6))
    with pytest.raises(SimulationError, match="needs a mass model"):
        Simulator(GEOM, MassModel(), LIMITS, EXAMPLE.sim, HOME)


# -- interpolation (JTC's splines) ------------------------------------------------------------------------------
@core
@pytest.mark.parametrize("degree", [1, 3, 5])
def test_trajectory_splines_reproduce_polynomials_of_their_degree(degree):
    """Points sampled from a polynomial of the spline's degree (with the derivatives the degree uses) are
    interpolated exactly between the points; the state at arrival starts the first segment."""
    rng = np.random.default_rng(degree)
    coef = rng.normal(size=(degree + 1, 2))

    def p(t, order=0):
        c = np.polynomial.polynomial.polyder(coef, order) if order else coef
        return np.polynomial.polynomial.polyval(t, c).T if np.ndim(t) else np.polynomial.polynomial.polyval(t, c)

    times = np.array([0.3, 0.7, 1.2, 2.0])
    plan = TrajectorySpline.build(0.0, p(0.0), p(0.0, 1), times, p(times),
                                p(times, 1) if degree >= 3 else None, p(times, 2) if degree == 5 else None,
                                a0=p(0.0, 2))
    t = np.linspace(0.0 if degree > 1 else 0.3, 2.0, 57, endpoint=False)
    pos, vel, eff = plan.sample(t)
    np.testing.assert_allclose(pos, p(t), atol=1e-12)
    if degree > 1:
        np.testing.assert_allclose(vel, p(t, 1), atol=1e-10)
    pos, vel, _ = plan.sample(np.array([2.5, -1.0]))
    np.testing.assert_allclose(pos, [p(2.0), p(0.0)], atol=1e-12)       # held after the end, and before the start
    np.testing.assert_array_equal(vel, 0.0)
    assert not eff.any()


@core
def test_trajectory_efforts_are_interpolated_linearly():
    plan = TrajectorySpline.build(0.0, np.zeros(2), np.zeros(2), [1.0, 2.0], [[1, 1], [2, 2]],
                                efforts=[[10.0, 0.0], [20.0, -4.0]])
    _, _, eff = plan.sample(np.array([0.5, 1.5, 3.0]))
    np.testing.assert_allclose(eff, [[10.0, 0.0], [15.0, -2.0], [20.0, -4.0]])
