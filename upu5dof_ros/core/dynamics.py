"""Inverse dynamics of the 2SPS+UPU (beyond the paper, which stops at statics, Eq. 12b): the efforts that hold,
carry and accelerate the platform and the six leg bodies, their static/gravity/inertial split, and the
actuator-space form efforts = M(q) a_act + h(q, v_act) + gravity(q) + static. The equations are in
core.kernels.dynamics (virtual work, written once); these are the typed wrappers.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .constants import POLICY_PROJECT, POLICY_REJECT, SINGULAR_RATIO
from .errors import InputShapeError, SingularPoseError
from .geometry import Geometry
from .kernels import layout
from .kernels import dynamics as kd
from .mass import STATICS, DynamicEfforts, MassModel
from .pose import validate_q
from .solve import PoseSolver, solve_inverse, with_mass
from .policy import check_policy
from .validation import as_array

__all__ = ["MassModel", "STATICS", "DynamicEfforts", "ActuatorDynamics", "inverse_dynamics", "actuator_dynamics",
           "forward_dynamics"]


def inverse_dynamics(geom: Geometry, mass: MassModel, q: ArrayLike, twist: ArrayLike | None = None,
                     accel: ArrayLike | None = None, wrench: ArrayLike | None = None, policy: str = POLICY_REJECT,
                     tolerance: float = 1e-9) -> DynamicEfforts:
    """Dynamic efforts [Fa1 Fa2 Fa3 T_alpha T_lambda Fc] and their parts at poses q (5,) or (N, 5), with twists and
    accelerations (6,) or (N, 6) (missing: zero twist, the admissible acceleration of solve_inverse) and one external
    wrench at o (6,). The batch runs the per-pose chain in parallel (kernels.batch.inverse_chains)."""
    q = validate_q(q)
    if q.ndim == 1:
        sol = solve_inverse(geom, q, twist, accel, wrench, policy, tolerance, tolerance, mass)
        if sol.dynamics is None:
            raise SingularPoseError("J is singular at this pose: the efforts are undefined")
        return sol.dynamics.copy()
    check_policy(policy)
    n = len(q)
    inp = np.zeros((n, layout.CI_SIZE))
    inp[:, layout.CI_Q:layout.CI_Q + 5] = q
    for x, at, name in ((twist, layout.CI_V, "twist"), (accel, layout.CI_A, "acceleration"),
                        (wrench, layout.CI_W, "wrench")):
        if x is not None:
            inp[:, at:at + 6] = np.broadcast_to(as_array(x, 6, name), (n, 6))
    inp[:, layout.CI_ACCEL_GIVEN] = accel is not None
    inp[:, layout.CI_PROJECT] = policy == POLICY_PROJECT
    inp[:, layout.CI_TWIST_TOL] = inp[:, layout.CI_ACCEL_TOL] = tolerance
    batch = PoseSolver(geom, policy, tolerance, mass=mass).solve_rows(with_mass(inp, mass))
    if not batch.regular.all():
        raise SingularPoseError(f"point {int(np.flatnonzero(~batch.regular)[0])}: J is singular at this pose: "
                                f"the efforts are undefined")
    return batch.dynamics.copy()


@dataclass(frozen=True)
class ActuatorDynamics:
    """The actuator-space terms at one pose and twist: efforts[:5] = M a_act + h + gravity + static[:5], and
    Fc = M_c . a_act + h_c + gravity_c + static[5]. M is symmetric, and positive definite wherever the bodies'
    inertia reaches every actuator (kinetic energy = 0.5 v_act^T M v_act)."""

    M: NDArray[np.float64]          # (5, 5) kg, kg m, kg m^2 (r1 r2 r3 alpha lambda)
    h: NDArray[np.float64]          # (5,) velocity products (Coriolis, centripetal)
    gravity: NDArray[np.float64]    # (5,)
    M_c: NDArray[np.float64]        # (5,) the Fc row of the same map
    h_c: float
    gravity_c: float


def actuator_dynamics(geom: Geometry, mass: MassModel, q: ArrayLike, twist: ArrayLike | None = None,
                      policy: str = POLICY_REJECT, tolerance: float = 1e-9) -> ActuatorDynamics:
    """M(q), h(q, v) and gravity(q) of the form above at one pose q (5,) and twist (6,) (zero if missing); the
    twist is checked (and under 'project' projected) as in solve_inverse."""
    q = validate_q(q)
    if q.shape != (5,):
        raise InputShapeError(f"actuator_dynamics takes one pose (5,), got shape {q.shape}")
    sol = solve_inverse(geom, q, twist, None, None, policy, tolerance, tolerance)
    if not sol.regular:
        raise SingularPoseError("J is singular at this pose: the actuator-space mass matrix is undefined")
    out = np.empty(layout.DS_SIZE)
    kd.actuator_chain(geom.packed, mass.packed, np.ascontiguousarray(sol.q), np.ascontiguousarray(sol.twist), out)
    return ActuatorDynamics(M=out[layout.DS_M:layout.DS_M + 25].reshape(5, 5), h=out[layout.DS_H:layout.DS_H + 5],
                            gravity=out[layout.DS_G:layout.DS_G + 5], M_c=out[layout.DS_MC:layout.DS_MC + 5],
                            h_c=float(out[layout.DS_H + 5]),
                            gravity_c=float(out[layout.DS_G + 5]))


def forward_dynamics(geom: Geometry, mass: MassModel, q: ArrayLike, twist: ArrayLike, efforts: ArrayLike,
                     wrench: ArrayLike | None = None, policy: str = POLICY_REJECT,
                     tolerance: float = 1e-9) -> tuple[NDArray[np.float64], float]:
    """(actuator accelerations (5,), Fc) under efforts [Fa1 Fa2 Fa3 T_alpha T_lambda] and an external wrench at o,
    at pose q with twist V (checked as in solve_inverse): the inverse dynamics solved for the accelerations
    (kernels.dynamics.forward_dynamics; the simulator's right-hand side)."""
    q = validate_q(q)
    if q.shape != (5,):
        raise InputShapeError(f"forward_dynamics takes one pose (5,), got shape {q.shape}")
    sol = solve_inverse(geom, q, twist, None, None, policy, tolerance, tolerance)
    tau = np.ascontiguousarray(as_array(efforts, 5, "efforts"))
    W = np.zeros(6) if wrench is None else np.ascontiguousarray(as_array(wrench, 6, "wrench"))
    out = np.empty(layout.FD_SIZE)
    kd.forward_dynamics_chain(geom.packed, mass.packed, np.ascontiguousarray(sol.q), np.ascontiguousarray(sol.twist),
                              tau, W, out)
    if not out[layout.FD_RATIO] >= SINGULAR_RATIO:
        raise SingularPoseError("the dynamics are singular at this pose (J, or a mass matrix without inertia)")
    return out[layout.FD_ACC:layout.FD_ACC + 5].copy(), float(out[layout.FD_FC])
