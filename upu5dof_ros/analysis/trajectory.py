"""The example-trajectory study in the style of Fig. 5 (a)-(h): everything along the demo trajectory, batch core."""
from __future__ import annotations

import numpy as np

from ..core.acceleration import forward_acceleration, velocity_bias_direct
from ..core.constants import POLICY_PROJECT
from ..core.dynamics import inverse_dynamics
from ..core.geometry import Geometry
from ..core.inverse import inverse_displacement
from ..core.mass import MassModel
from ..core.jacobian import constraint_line, forward_velocity
from ..core.rates import accel_from_rates, twist_from_rates
from ..core.solve import solve_inverse_batch
from ..core.statics import actuator_efforts, paper_constraint_torque, rod_loads
from ..core.trajectories import PAPER_WRENCH, demo_trajectory


def trajectory_study(geom: Geometry, duration: float = 10.0, n: int = 401, wrench=PAPER_WRENCH) -> dict:
    """Arrays over time t (n,): q, legs, leg velocities/accelerations, forward twist/acceleration, efforts, loads."""
    t = np.linspace(0.0, duration, n)
    q, qd, qdd = demo_trajectory(t)
    V, A = twist_from_rates(geom, q, qd), accel_from_rates(geom, q, qd, qdd)
    ik = inverse_displacement(geom, q)
    line = constraint_line(ik)
    chain = solve_inverse_batch(geom, q, V, A)          # J, J V and J A + V^T H V (Eqs. 12a, 17): the kernels
    J, rates, a_in = chain.J, chain.velocity, chain.acceleration
    V_fwd = forward_velocity(J, rates[:, :5])
    A_fwd = forward_acceleration(J, velocity_bias_direct(geom, ik, line, V_fwd), a_in[:, :5])
    f = actuator_efforts(J, wrench)
    Tc, Tb = paper_constraint_torque(ik, line, f)
    rod = rod_loads(J, f, ik, geom.base_joints[1])
    return {"t": t, "q": q, "o": ik.o, "legs": ik.legs, "leg_velocity": rates[:, :3], "leg_acceleration": a_in[:, :3],
            "twist": V_fwd, "accel": A_fwd, "twist_target": V, "accel_target": A, "efforts": f, "Tc": Tc, "Tb": Tb,
            "rod_torsion": rod.torsion, "bending_base": rod.bending_base_norm,
            "bending_platform": rod.bending_platform_norm}


def dynamics_study(geom: Geometry, mass: MassModel, study: dict, wrench=PAPER_WRENCH) -> dict:
    """The trajectory study's efforts with the mass model: total and its static, gravity and inertial parts (n, 6)."""
    d = inverse_dynamics(geom, mass, study["q"], study["twist_target"], study["accel_target"], wrench,
                         policy=POLICY_PROJECT, tolerance=1e-9)      # targets are admissible to rounding
    return {"t": study["t"], "total": d.total, "static": d.static, "gravity": d.gravity, "inertial": d.inertial}


def dynamics_extremes(dyn: dict) -> dict:
    """Largest |effort| without (static) and with the mass model, and of the mass model's share, per effort."""
    share = dyn["total"] - dyn["static"]
    return {name: [float(np.abs(x).max(0)[k]) for k in range(6)] for name, x in
            (("static", dyn["static"]), ("dynamic", dyn["total"]), ("mass_share", share),
             ("gravity", dyn["gravity"]), ("inertial", dyn["inertial"]))}


def extremes(study: dict) -> dict:
    """Largest magnitudes over the trajectory (SI)."""
    f = study["efforts"]
    return {"leg_length_m": [float(study["legs"].min()), float(study["legs"].max())],
            "max_abs_leg_velocity_m_s": float(np.abs(study["leg_velocity"]).max()),
            "max_abs_leg_acceleration_m_s2": float(np.abs(study["leg_acceleration"]).max()),
            "max_abs_Fa_N": [float(x) for x in np.abs(f[:, :3]).max(0)],
            "max_abs_T_alpha_Nm": float(np.abs(f[:, 3]).max()), "max_abs_T_lambda_Nm": float(np.abs(f[:, 4]).max()),
            "max_abs_Fc_N": float(np.abs(f[:, 5]).max()), "max_abs_Tc_Nm": float(np.abs(study["Tc"]).max()),
            "max_abs_Tb_Nm": float(np.abs(study["Tb"]).max()),
            "max_abs_rod_torsion_Nm": float(np.abs(study["rod_torsion"]).max()),
            "max_bending_moment_Nm": float(max(study["bending_base"].max(), study["bending_platform"].max())),
            "forward_velocity_round_trip_error": float(np.abs(study["twist"] - study["twist_target"]).max()),
            "forward_acceleration_round_trip_error": float(np.abs(study["accel"] - study["accel_target"]).max())}
