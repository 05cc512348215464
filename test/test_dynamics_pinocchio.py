"""Inverse dynamics against an external engine: Pinocchio's recursive Newton-Euler on the URDF tree of
`upu5dof urdf`, closed at the two SPS ball joints by point constraints, solved for the five actuator efforts and the
two closure forces. Fc is the force along c that the UPU rod passes through R3 to the platform (Pinocchio's joint
force of upu_r3 once the closure forces are applied), the force of docs/dynamics.md's virtual slide."""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from test_dynamics import random_mass_model, random_motion, random_wrench

from upu5dof_ros.config import settings_from_values
from upu5dof_ros.core.dynamics import inverse_dynamics
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.description import joint_values, urdf

pytestmark = pytest.mark.core

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
UPU_JOINTS = ("alpha", "upu_tilt", "r2", "upu_r3", "lambda")
SPS_JOINTS = ("sps1_x", "sps1_y", "r1", "sps3_x", "sps3_y", "r3")
ACTUATED = ("r1", "r2", "r3", "alpha", "lambda")          # the order of [Fa1 Fa2 Fa3 T_alpha T_lambda]


class ClosedChain:
    """The mechanism in Pinocchio: the URDF tree with the mass model's inertias and the two loop closures."""

    def __init__(self, geom: Geometry, mass):
        self.settings = settings_from_values({"geometry.base_side": geom.base_side,
                                              "geometry.platform_side": geom.platform_side})
        model = pin.buildModelFromXML(urdf(self.settings))
        jid = model.getJointId
        Ilow = (mass.lower_inertia[0], mass.lower_inertia[0])
        Iup = (mass.upper_inertia[0], mass.upper_inertia[0])
        for leg, (spin_low, spin_up) in (("upu", (mass.lower_inertia[1], mass.upper_inertia[1])), ("sps1", (0, 0)),
                                         ("sps3", (0, 0))):
            # SPS legs: zero axial inertia (their spin is idle); the UPU leg's counts
            low, up = ("upu_tilt", "r2") if leg == "upu" else (f"{leg}_y", f"r{leg[-1]}")
            model.inertias[jid(low)] = pin.Inertia(mass.lower_mass, np.array([0, 0, mass.lower_com]),
                                                   np.diag([*Ilow, spin_low]))
            model.inertias[jid(up)] = pin.Inertia(mass.upper_mass, np.array([0, 0, -mass.upper_com]),
                                                  np.diag([*Iup, spin_up]))
        am = geom.platform_joints
        lam = jid("lambda")                                  # the platform hangs on R4, whose origin is a_2
        model.inertias[lam] = pin.Inertia(mass.platform_mass, -am[1] + np.asarray(mass.platform_com),
                                          mass.platform_tensor)
        model.gravity.linear = np.asarray(mass.gravity)
        self.tips = []
        for i, leg in ((0, 1), (2, 3)):
            f_plat = model.addFrame(pin.Frame(f"ball{leg}", lam, pin.SE3(np.eye(3), am[i] - am[1]),
                                              pin.FrameType.OP_FRAME))
            self.tips.append((f_plat, model.getFrameId(f"sps{leg}_rod"), jid(f"r{leg}")))
        self.platform = model.getFrameId(self.settings.platform_frame)
        self.model, self.data, self.lam = model, model.createData(), lam
        self.col = {n: model.joints[jid(n)].idx_v for n in UPU_JOINTS + SPS_JOINTS}

    def configuration(self, q5):
        q = np.zeros(self.model.nq)
        for name, value in joint_values(self.settings, q5).items():
            q[self.model.joints[self.model.getJointId(name)].idx_q] = value
        return q

    def closure(self, q, v, a):
        """(J_c (6, nv), classical relative acceleration of the ball points (6,)) at q, v, a."""
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, q, v, a)
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        rows, acc = [], []
        for f_plat, f_rod, _ in self.tips:
            rows.append(pin.getFrameJacobian(m, d, f_plat, LWA)[:3] - pin.getFrameJacobian(m, d, f_rod, LWA)[:3])
            acc.append(pin.getFrameClassicalAcceleration(m, d, f_plat, LWA).linear
                       - pin.getFrameClassicalAcceleration(m, d, f_rod, LWA).linear)
        return np.vstack(rows), np.concatenate(acc)

    def motion(self, q, rng):
        """Tree velocities and accelerations: random ones of the UPU joints, the SPS joints from the closures."""
        upu = [self.col[n] for n in UPU_JOINTS]
        sps = [self.col[n] for n in SPS_JOINTS]
        v, a = np.zeros(self.model.nv), np.zeros(self.model.nv)
        v[upu], a[upu] = rng.normal(scale=0.5, size=5), rng.normal(scale=1.0, size=5)
        Jc, _ = self.closure(q, v, a)
        v[sps] = np.linalg.solve(Jc[:, sps], -Jc[:, upu] @ v[upu])
        a0 = a.copy()
        _, drift = self.closure(q, v, a0)                    # relative acceleration with a_sps = 0
        a[sps] = np.linalg.solve(Jc[:, sps], -drift)
        return v, a

    def platform_motion(self, q, v, a):
        m, d = self.model, self.data
        pin.forwardKinematics(m, d, q, v, a)
        pin.updateFramePlacements(m, d)
        return (np.concatenate([pin.getFrameVelocity(m, d, self.platform, LWA).linear,
                                pin.getFrameVelocity(m, d, self.platform, LWA).angular]),
                np.concatenate([pin.getFrameClassicalAcceleration(m, d, self.platform, LWA).linear,
                                pin.getFrameClassicalAcceleration(m, d, self.platform, LWA).angular]))

    def inverse_dynamics(self, q, v, a, wrench):
        """(five actuator efforts, Fc): the closed-chain Newton-Euler solution."""
        m, d = self.model, self.data
        fext = pin.StdVec_Force()
        for _ in range(m.njoints):
            fext.append(pin.Force.Zero())
        pin.forwardKinematics(m, d, q, v, a)
        pin.updateFramePlacements(m, d)
        o = d.oMf[self.platform].translation

        def add(joint, force, point):                      # a force at a world point, into joint's local frame
            M = d.oMi[joint]
            fext[joint] = fext[joint] + pin.Force(M.rotation.T @ force,
                                                  M.rotation.T @ np.cross(point - M.translation, force))

        add(self.lam, wrench[:3], o)
        M = d.oMi[self.lam]
        fext[self.lam] = fext[self.lam] + pin.Force(np.zeros(3), M.rotation.T @ wrench[3:])
        tau = pin.rnea(m, d, q, v, a, fext)                  # = S tau_act + J_c^T lambda
        Jc, _ = self.closure(q, v, a)
        S = np.zeros((m.nv, 5))
        for k, name in enumerate(ACTUATED):
            S[self.col[name], k] = 1.0
        x = np.linalg.solve(np.hstack([S, Jc.T]), tau)
        pin.forwardKinematics(m, d, q, v, a)
        pin.updateFramePlacements(m, d)
        for k, (f_plat, f_rod, j_rod) in enumerate(self.tips):
            lam_k = x[5 + 3 * k:8 + 3 * k]                  # on the platform's ball point; the rod gets -lambda
            add(self.lam, lam_k, d.oMf[f_plat].translation)
            add(j_rod, -lam_k, d.oMf[f_rod].translation)
        residual = pin.rnea(m, d, q, v, a, fext) - S @ x[:5]
        assert np.abs(residual).max() <= 1e-9 * np.abs(tau).max()
        r3 = m.getJointId("upu_r3")
        force = d.oMi[r3].rotation @ d.f[r3].linear          # what the rod passes to R3, R4 and the platform
        alpha = q[m.joints[m.getJointId("alpha")].idx_q]
        return x[:5], force @ np.array([np.cos(alpha), np.sin(alpha), 0.0])


@pytest.mark.parametrize("geom", (Geometry(1.0, 0.6), Geometry(2.0, 0.5), Geometry(0.3, 0.25)),
                         ids=lambda g: f"E={g.E:.3f}")
def test_pinocchio_closed_chain_agrees_on_efforts_and_constraint_force(geom):
    rng = np.random.default_rng(int(geom.E * 977))
    for _ in range(8):                                      # 24 poses in all
        mass = random_mass_model(rng, geom)
        chain = ClosedChain(geom, mass)
        q5 = random_motion(rng, geom).q(0.0)
        q = chain.configuration(q5)
        v, a = chain.motion(q, rng)
        Jc, rel = chain.closure(q, v, a)
        assert np.abs(rel).max() < 1e-9 and np.abs(Jc @ v).max() < 1e-9     # the loops stay closed
        V, A = chain.platform_motion(q, v, a)
        wrench = random_wrench(rng, geom)
        expected, Fc = chain.inverse_dynamics(q, v, a, wrench)
        got = inverse_dynamics(geom, mass, q5, V, A, wrench, tolerance=1e-9).total
        scale = np.abs(expected).max()
        np.testing.assert_allclose(got[:5], expected, rtol=1e-6, atol=1e-6 * scale)
        assert abs(got[5] - Fc) <= 1e-6 * max(abs(Fc), scale), (got[5], Fc)


def kkt_accelerations(chain: ClosedChain, q, v, tau_act):
    """Pinocchio's closed-chain forward dynamics: M a + b = S tau + J_c^T lambda with J_c a = -drift."""
    m, d = chain.model, chain.data
    M = pin.crba(m, d, q)
    M = np.triu(M) + np.triu(M, 1).T
    b = pin.rnea(m, d, q, v, np.zeros(m.nv))
    Jc, drift = chain.closure(q, v, np.zeros(m.nv))
    S = np.zeros((m.nv, 5))
    for k, name in enumerate(ACTUATED):
        S[chain.col[name], k] = 1.0
    n = len(drift)
    K = np.block([[M, -Jc.T], [Jc, np.zeros((n, n))]])
    return np.linalg.solve(K, np.concatenate([S @ tau_act - b, -drift]))[:m.nv]


def actuated(chain: ClosedChain, x):
    """The tree vector's entries of [r1 r2 r3 alpha lambda]."""
    return np.array([x[chain.col[n]] for n in ACTUATED])


@pytest.mark.parametrize("geom", (Geometry(1.0, 0.6), Geometry(2.0, 0.5)), ids=lambda g: f"E={g.E:.3f}")
def test_pinocchio_forward_dynamics_agrees(geom):
    """Actuator accelerations under given efforts: core.dynamics.forward_dynamics vs Pinocchio's KKT system."""
    from upu5dof_ros.core.dynamics import forward_dynamics
    rng = np.random.default_rng(int(geom.E * 31))
    for _ in range(10):
        mass = random_mass_model(rng, geom)
        chain = ClosedChain(geom, mass)
        q5 = random_motion(rng, geom).q(0.0)
        q = chain.configuration(q5)
        v, _ = chain.motion(q, rng)
        V, _ = chain.platform_motion(q, v, np.zeros(chain.model.nv))
        tau = rng.normal(scale=100.0 * geom.E ** 3, size=5)
        expected = actuated(chain, kkt_accelerations(chain, q, v, tau))
        got, _ = forward_dynamics(geom, mass, q5, V, tau)
        np.testing.assert_allclose(got, expected, rtol=1e-7, atol=1e-7 * np.abs(expected).max())


def test_pinocchio_free_motion_horizon_agrees_with_the_simulator():
    """0.2 s of free motion under gravity (no efforts, stops out of reach) from a moving state: the simulator's RK4
    in actuator space and an RK4 of Pinocchio's closed-chain dynamics in tree coordinates end at the same actuator
    positions and rates."""
    from upu5dof_ros.config import load_settings
    from upu5dof_ros.core.simulation import CommandRows
    from upu5dof_ros.sim.machine import Simulator
    settings = load_settings(Path(__file__).resolve().parent.parent / "msg_config" / "upu5dof_dynamics_example.yaml")
    geom, mass = settings.geometry, settings.mass
    chain = ClosedChain(geom, mass)
    rng = np.random.default_rng(3)
    q = chain.configuration(np.array(settings.home))
    v, _ = chain.motion(q, rng)
    v *= 0.05 / np.abs(actuated(chain, v)).max()            # a gentle start
    Jc, _ = chain.closure(q, v, np.zeros(chain.model.nv))
    wide = replace(settings.limits, leg_min=0.5, leg_max=2.0, alpha=(-1.5, 1.5), lambda_=(-1.5, 1.5))  # no stops
    sim = Simulator(geom, mass, wide, replace(settings.sim, command_interface="effort"), settings.home)
    sim.set_state(actuated(chain, q), actuated(chain, v))
    h, n = sim.h, 200
    for _ in range(n):                                       # RK4 on (q, v) of the tree
        def f(x):
            return np.concatenate([x[chain.model.nv:], kkt_accelerations(chain, x[:chain.model.nv],
                                                                         x[chain.model.nv:], np.zeros(5))])
        x = np.concatenate([q, v])
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        q, v = x[:chain.model.nv], x[chain.model.nv:]
    report = sim.step(n, CommandRows.zeros(n), np.zeros(6))
    assert report.ok and report.steps == n
    moved = np.abs(actuated(chain, q) - actuated(chain, chain.configuration(np.array(settings.home)))).max()
    assert moved > 1e-3                                      # it really moved
    np.testing.assert_allclose(sim.positions, actuated(chain, q), rtol=0, atol=1e-8)
    np.testing.assert_allclose(sim.rates, actuated(chain, v), rtol=0, atol=1e-7)
