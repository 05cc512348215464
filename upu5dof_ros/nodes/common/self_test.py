"""Consistency checks that ~/self_test runs with the node's live geometry: IK/FK round trips and a
finite-difference check of J. Pure Python + core; returns (name, passed, message) triples."""
from __future__ import annotations

from typing import List, Tuple

import numpy as np

from ...config import Settings
from ...core.forward import forward_displacement
from ...core.inverse import actuator_positions, inverse_displacement
from ...core.jacobian import jacobian
from ...core.pose import pose_from_q

Check = Tuple[str, bool, str]


def _poses(settings: Settings, n: int, seed: int) -> np.ndarray:
    """The home pose plus random poses inside the angle limits near home."""
    rng = np.random.default_rng(seed)
    lim = settings.limits
    home = np.asarray(settings.home)
    q = np.column_stack([rng.uniform(*lim.alpha, n), rng.uniform(*lim.beta, n), rng.uniform(*lim.lambda_, n),
                         home[3] + rng.uniform(-0.05, 0.05, n), home[4] + rng.uniform(-0.05, 0.05, n)])
    return np.vstack([home, q])


def round_trip(settings: Settings, n: int = 50) -> Check:
    q = _poses(settings, n, 1)
    q = q[np.abs(q[:, 0]) + np.abs(q[:, 2]) > 1e-3]            # off the self-motion slice
    sols = forward_displacement(settings.geometry, actuator_positions(settings.geometry, q))
    err = np.where(sols.valid, np.max(np.abs(sols.q - q[:, None, :]), axis=-1), np.inf).min(axis=-1)
    worst = float(np.max(err))
    return "IK/FK round trip", worst < 1e-9, f"{len(q)} poses, worst pose error {worst:.3g} (tolerance 1e-9)"


def jacobian_fd(settings: Settings, h: float = 1e-6) -> Check:
    """J V against central differences of the actuators along q(t) = home + qd t, with V from the pose itself."""
    geom = settings.geometry
    q0 = np.asarray(settings.home, dtype=float)
    worst = 0.0
    for qd in np.random.default_rng(2).uniform(-0.5, 0.5, (5, 5)):
        (op, Rp), (om, Rm) = pose_from_q(geom, q0 + h * qd), pose_from_q(geom, q0 - h * qd)
        W = (Rp - Rm) / (2 * h) @ pose_from_q(geom, q0)[1].T
        V = np.concatenate([(op - om) / (2 * h), [W[2, 1], W[0, 2], W[1, 0]]])
        rates = (actuator_positions(geom, q0 + h * qd) - actuator_positions(geom, q0 - h * qd)) / (2 * h)
        JV = jacobian(inverse_displacement(geom, q0)) @ V
        worst = max(worst, float(np.max(np.abs(JV[:5] - rates))), abs(float(JV[5])))
    return "Jacobian vs finite differences", worst < 1e-6, f"worst difference {worst:.3g} (tolerance 1e-6)"


def home_pose(settings: Settings) -> Check:
    ik = inverse_displacement(settings.geometry, settings.home)
    problems = settings.limits.violations(ik.q, ik.legs)
    return "home pose inside limits", not problems, "; ".join(problems) or "ok"


def run_all(settings: Settings) -> List[Check]:
    checks: List[Check] = []
    for fn in (home_pose, round_trip, jacobian_fd):
        try:
            checks.append(fn(settings))
        except Exception as exc:  # noqa: BLE001 - a failing check is reported, never raised into the service
            checks.append((fn.__name__, False, f"raised {type(exc).__name__}: {exc}"))
    return checks
