"""Seeded inputs for the path-equivalence tests, and every public path evaluated on them (no assertions here).

`evaluate(geom)` runs the single-pose calls (solve_inverse, mode_motion, forward_modes, track_motion) and the batch
calls (inverse_displacement, jacobian, velocity_bias_direct, actuator_efforts, condition_number,
forward_displacement) on the same inputs and returns plain arrays, so the tests can compare single against batch in
one process and the compiled kernels against the interpreted ones across two processes (UPU5DOF_JIT=0).
Run as a script it writes those arrays to an .npz file: `python path_cases.py OUT.npz`.
"""
from __future__ import annotations

import sys

import numpy as np

from upu5dof_ros.core.acceleration import velocity_bias_direct
from upu5dof_ros.core.dynamics import MassModel, actuator_dynamics, inverse_dynamics
from upu5dof_ros.core.forward import forward_displacement
from upu5dof_ros.core.motion import track_motion
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.inverse import inverse_displacement
from upu5dof_ros.core.jacobian import constraint_line, jacobian, project_twist
from upu5dof_ros.core.singularity import condition_number
from upu5dof_ros.core.solve import solve_inverse, solve_inverse_batch
from upu5dof_ros.core.motion import forward_modes, mode_motion
from upu5dof_ros.core.statics import actuator_efforts
from reference_model import inverse_acceleration, project_acceleration

#: (L, l): the prototype, a large base with a small platform, and a small machine (metres).
GEOMETRIES = ((1.0, 0.6), (2.0, 0.5), (0.3, 0.25))
N = 60


def poses(geom: Geometry, rng: np.random.Generator, n: int) -> np.ndarray:
    """Generic poses scaled to the machine: |angles| <= 0.5 rad, |Yo| <= E / 2, Zo in [1.5, 2.3] E; the last
    quarter near the singular slice alpha = lambda = 0 (within 1e-6 .. 1e-3 rad)."""
    E = geom.E
    q = np.column_stack([rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n), rng.uniform(-0.5, 0.5, n),
                         rng.uniform(-0.5, 0.5, n) * E, rng.uniform(1.5, 2.3, n) * E])
    near = slice(3 * n // 4, n)
    q[near, 0] = rng.choice([-1, 1], n - 3 * n // 4) * 10 ** rng.uniform(-6, -3, n - 3 * n // 4)
    q[near, 2] = rng.choice([-1, 1], n - 3 * n // 4) * 10 ** rng.uniform(-6, -3, n - 3 * n // 4)
    return q


def inputs(geom: Geometry, seed: int = 7):
    rng = np.random.default_rng(seed)
    q = poses(geom, rng, N)
    V = rng.normal(size=(N, 6))                       # generic: off the constraint, projected below
    A = rng.normal(size=(N, 6))
    W = np.concatenate([rng.normal(scale=5e4, size=(N, 3)), rng.normal(scale=2e3, size=(N, 3))], axis=1)
    return q, V, A, W


def evaluate(geom: Geometry, seed: int = 7) -> dict:
    q, V, A, W = inputs(geom, seed)
    out: dict = {"q": q}
    # batch path, projection as the policy 'project' does it
    ik = inverse_displacement(geom, q)
    line = constraint_line(ik)
    J = jacobian(ik)
    Vp = project_twist(J, V)
    bias = velocity_bias_direct(geom, ik, line, Vp)
    Ap = project_acceleration(J, bias, A)
    out.update(b_legs=ik.legs, b_a=ik.a, b_R=ik.R, b_Q=line.Q, b_J=J, b_V=Vp, b_bias=bias, b_A=Ap,
               b_ain=inverse_acceleration(J, bias, Ap), b_f=actuator_efforts(J, W), b_cond=condition_number(geom, J))
    fused = solve_inverse_batch(geom, q, Vp, Ap, W)
    out.update(z_act=fused.actuators, z_J=fused.J, z_rates=fused.velocity, z_ain=fused.acceleration,
               z_f=np.where(fused.regular[:, None], fused.efforts, np.nan))
    # single path
    sols = [solve_inverse(geom, q[k], V[k], A[k], W[k], policy="project") for k in range(N)]
    for key, get in (("legs", lambda s: s.ik.legs), ("a", lambda s: s.ik.a), ("R", lambda s: s.ik.R),
                     ("Q", lambda s: s.line.Q), ("J", lambda s: s.J), ("V", lambda s: s.twist),
                     ("A", lambda s: s.accel), ("ain", lambda s: np.r_[s.acceleration, 0.0]),
                     ("f", lambda s: s.efforts if s.efforts is not None else np.full(6, np.nan)),
                     ("cond", lambda s: s.condition)):
        out["s_" + key] = np.array([get(s) for s in sols])
    out["s_notes"] = np.array([len(s.notes) for s in sols])
    # forward: batch and one call, statuses and solution sets, tracking, motion of each mode
    act = ik.actuators
    act = np.vstack([act, [[1.1, 1.15, 1.2, 0.0, 0.0], [0.1, 0.1, 3.0, 0.2, 0.1]]]) if geom.base_side == 1.0 else act
    fb = forward_displacement(geom, act)
    out.update(fb_q=fb.q, fb_real=fb.real, fb_upright=fb.upright, fb_status=fb.status.astype("U12"))
    one = [forward_displacement(geom, a) for a in act]
    out.update(f1_q=np.array([s.q for s in one]), f1_real=np.array([s.real for s in one]),
               f1_upright=np.array([s.upright for s in one]), f1_status=np.array([str(s.status) for s in one]))
    tracked = [track_motion(geom, a, q[k]) if k < N else None for k, a in enumerate(act[:N])]
    out["t_q"] = np.array([t.q if t.q is not None else np.full(5, np.nan) for t in tracked])
    rates = np.einsum("nij,nj->ni", J, Vp)[:, :5]
    accs = out["b_ain"][:, :5]
    motions = [mode_motion(geom, q[k], rates[k], accs[k]) for k in range(N)]
    out["m_V"] = np.array([m.twist if m.twist is not None else np.full(6, np.nan) for m in motions])
    out["m_A"] = np.array([m.accel if m.accel is not None else np.full(6, np.nan) for m in motions])
    out["m_pos"] = np.array([m.position for m in motions])
    out["fm_count"] = np.array([len(forward_modes(geom, a)[1]) for a in act])
    # inverse dynamics (generic poses): batch, one pose, and the actuator-space terms
    mass, n = mass_model(geom), 3 * N // 4
    d = inverse_dynamics(geom, mass, q[:n], Vp[:n], Ap[:n], W[0], tolerance=1e-9)
    out.update(d_total=d.total, d_gravity=d.gravity, d_inertial=d.inertial)
    out["d_single"] = np.array([inverse_dynamics(geom, mass, q[k], Vp[k], Ap[k], W[0], tolerance=1e-9).total
                                for k in range(0, n, 5)])
    terms = [actuator_dynamics(geom, mass, q[k], Vp[k], tolerance=1e-9) for k in range(0, n, 9)]
    out.update(d_M=np.array([t.M for t in terms]), d_h=np.array([t.h for t in terms]))
    out.update(simulated(geom, mass))
    return out


def simulated(geom: Geometry, mass: MassModel) -> dict:
    """60 simulator steps (effort mode) from a moving state, the longest leg run into its stop (compiled or
    interpreted: the simulate kernel, through sim.machine and core.simulation)."""
    from dataclasses import replace

    from upu5dof_ros.config import load_settings
    from upu5dof_ros.core.simulation import CommandRows
    from upu5dof_ros.sim.machine import Simulator
    s = load_settings(None)
    home = [0.15, 0.05, 0.2, 0.1 * geom.E, 1.9 * geom.E]
    longest = solve_inverse(geom, home).actuators[:3].max()
    limits = replace(s.limits, leg_min=1.2 * geom.E, leg_max=longest + 0.0005 * geom.E)
    sim = Simulator(geom, mass, limits, replace(s.sim, command_interface="effort"), home)
    sim.set_state(sim.positions, np.where(np.arange(5) == np.argmax(sim.positions[:3]), 0.03 * geom.E, 0.0)
                  + [-0.01 * geom.E, 0.01 * geom.E, -0.01 * geom.E, 0.05, -0.04])
    C = CommandRows.zeros(60)
    C.efforts[:] = inverse_dynamics(geom, mass, np.array(home), np.zeros(6), np.zeros(6)).gravity[:5]
    report = sim.step(60, C, np.array([5.0, -3.0, 2.0, 0.5, 0.2, -0.1]) * geom.E ** 3)
    return {"sim_y": sim.y.copy(), "sim_q": sim.q.copy(), "sim_effort": report.effort,
            "sim_contact": report.contact, "sim_steps": np.array([report.steps, report.status])}


def mass_model(geom: Geometry) -> MassModel:
    """A mass model scaled to the machine (steel-like; full platform inertia, off-centre CoM)."""
    s = geom.E
    return MassModel(gravity=(0.3, -0.2, -9.81), platform_mass=40 * s ** 3,
                     platform_com=(0.01 * s, -0.02 * s, 0.03 * s),
                     platform_inertia=(2.0 * s ** 5, 2.5 * s ** 5, 4.0 * s ** 5, 0.1 * s ** 5, -0.2 * s ** 5,
                                       0.05 * s ** 5),
                     lower_mass=20 * s ** 3, lower_com=0.6 * s, lower_inertia=(3.0 * s ** 5, 0.1 * s ** 5),
                     upper_mass=10 * s ** 3, upper_com=0.5 * s, upper_inertia=(1.0 * s ** 5, 0.02 * s ** 5))


def evaluate_all() -> dict:
    return {f"{L}_{l}_{k}": v for L, l in GEOMETRIES for k, v in evaluate(Geometry(L, l)).items()}


if __name__ == "__main__":
    np.savez(sys.argv[1], **evaluate_all())
