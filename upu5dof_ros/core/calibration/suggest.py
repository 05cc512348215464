"""Which poses to measure (`upu5dof calibrate --suggest N`): N poses within the limits and away from
singularities that together make the identifiable parameters as observable as possible.

Candidates are random poses in q inside the limits with a condition number at most SUGGEST_CONDITION_FRACTION of
limits.max_condition. The selection starts D-optimal: greedily, the candidate whose measurement most increases
log det of the information matrix F = sum J_i^T J_i on the identifiable subspace (its 6 x 6 or 3 x 3 update by
the matrix determinant lemma), from a small ridge; then exchange passes (Fedorov) swap poses while that lowers the
average variance of the predicted positions over all candidates (I-optimality: the held-out accuracy a
calibration is judged by, which D-optimality alone favours less: it pays for near-singular poses).
"""
from __future__ import annotations

from typing import Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ..geometry import Limits
from ..forward import forward_displacement
from ..pose import q_to_position_quaternion
from ..solve import solve_inverse
from .identify import DEFAULT_NOISE, Measurements, identifiable_subspace, predict, residual_jacobian
from .model import CalibratedModel

#: Candidates are kept below this fraction of limits.max_condition ("away from singularities").
SUGGEST_CONDITION_FRACTION = 0.1
#: ... and the pose's assembly mode must survive a change of any one reading by this much (m, rad: several times
#: the errors of a built machine): near a fold of the closures a pose is very sensitive to the errors (an optimal
#: design would like it), but the built machine may not assemble there at all.
SUGGEST_READING_MARGIN = 5e-3
#: ... "the pose's mode" there: a mode whose beta is within this of the candidate's (rad).
SUGGEST_BETA_MATCH = 0.05
#: Ridge of the information matrix the greedy selection starts from (relative to its largest diagonal entry).
RIDGE = 1e-9


def candidate_poses(model: CalibratedModel, limits: Limits, count: int, rng: np.random.Generator
                    ) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(q (count, 5), readings (count, 5)): random poses inside the limits, well conditioned, with readings inside
    the limits; the readings are the nominal IK's (where the calibrated machine is, near them, FK tells)."""
    geom = model.geometry
    qs, acts = [], []
    lo = np.array([limits.alpha[0], limits.beta[0], limits.lambda_[0], -0.5 * limits.leg_max, 0.5 * limits.leg_min])
    hi = np.array([limits.alpha[1], limits.beta[1], limits.lambda_[1], 0.5 * limits.leg_max, limits.leg_max])
    for _ in range(200 * count):
        if len(qs) == count:
            break
        q = rng.uniform(lo, hi)
        s = solve_inverse(geom, q)
        if limits.verdict(q, s.ik.legs, s.condition * (1.0 / SUGGEST_CONDITION_FRACTION)):
            continue
        if not _robust(geom, s.actuators, q):
            continue                  # near a fold of the closures: a built machine may not assemble there
        qs.append(q)
        acts.append(s.actuators)
    return np.array(qs).reshape(-1, 5), np.array(acts).reshape(-1, 5)


def _robust(geom, readings: NDArray[np.float64], q: NDArray[np.float64]) -> bool:
    """The nominal machine still has this pose's assembly mode (beta within SUGGEST_BETA_MATCH) when any one reading
    moves by +-SUGGEST_READING_MARGIN (m or rad): a machine with errors of that size assembles there too."""
    for k in range(5):
        for sign in (-1.0, 1.0):
            act = readings.copy()
            act[k] += sign * SUGGEST_READING_MARGIN
            modes = forward_displacement(geom, act).solutions(upright_only=False)
            if len(modes) == 0 or np.min(np.abs(modes[:, 1] - q[1])) > SUGGEST_BETA_MATCH:
                return False
    return True


def _information_blocks(model: CalibratedModel, q: NDArray[np.float64], readings: NDArray[np.float64],
                        position_only: bool) -> Tuple[NDArray[np.float64], int]:
    """(A (M, rows, rank), rank): each candidate's residual Jacobian on the identifiable subspace of all of them."""
    pos, quat = q_to_position_quaternion(model.geometry, q)
    data = Measurements(readings, pos, None if position_only else quat, *DEFAULT_NOISE)
    pred = predict(model, data)
    J = residual_jacobian(model, data, pred)
    basis, _, rank = identifiable_subspace(J)
    rows = data.rows_per_pose
    return (J @ basis).reshape(len(q), rows, rank), rank


def _logdet_gains(A: NDArray[np.float64], F: NDArray[np.float64]) -> NDArray[np.float64]:
    """log det(F + A_i^T A_i) - log det F for every candidate i (the matrix determinant lemma)."""
    B = A @ np.linalg.inv(F)
    return np.linalg.slogdet(np.eye(A.shape[1]) + B @ np.swapaxes(A, 1, 2))[1]


def _average_variance_after(A: NDArray[np.float64], F: NDArray[np.float64], M: NDArray[np.float64]
                            ) -> NDArray[np.float64]:
    """trace((F + A_i^T A_i)^-1 M) for every candidate i (Woodbury): the mean prediction variance over the
    candidates (M their mean position information) after adding candidate i."""
    Finv = np.linalg.inv(F)
    B = A @ Finv                                                  # A F^-1
    S = np.eye(A.shape[1]) + B @ np.swapaxes(A, 1, 2)             # I + A F^-1 A^T
    BM = (B @ M) @ np.swapaxes(B, 1, 2)                           # A F^-1 M F^-1 A^T
    return np.trace(Finv @ M) - np.trace(np.linalg.solve(S, BM), axis1=1, axis2=2)


def optimal_design(A: NDArray[np.float64], P: NDArray[np.float64], n: int, exchanges: int = 3
                   ) -> NDArray[np.int64]:
    """Indices of n of the M candidates (A: (M, rows, p), each one's Jacobian on the identifiable subspace): a
    D-optimal greedy start (log det of F = sum A_i^T A_i, from a ridge), then Fedorov exchange passes that lower
    the average prediction variance of the candidates' positions (I-optimality: trace(F^-1 mean P_c^T P_c), P the
    position rows), what the calibration is judged by."""
    M_, rows, p = A.shape
    F = RIDGE * np.max(np.einsum("mri,mri->i", A, A)) * np.eye(p)
    chosen: list = []
    for _ in range(n):
        gain = _logdet_gains(A, F)
        gain[chosen] = -np.inf
        best = int(np.argmax(gain))
        chosen.append(best)
        F = F + A[best].T @ A[best]
    Mbar = np.einsum("mri,mrj->ij", P, P, optimize=True) / M_
    if n * rows <= p:
        return np.array(chosen, dtype=np.int64)
    for _ in range(exchanges):
        improved = False
        for slot in range(n):
            out = chosen[slot]
            F_minus = F - A[out].T @ A[out]
            if np.linalg.cond(F_minus) > 1e14:
                continue
            after = _average_variance_after(A, F_minus, Mbar)
            after[chosen] = np.inf
            best = int(np.argmin(after))
            current = _average_variance_after(A[out:out + 1], F_minus, Mbar)[0]
            if after[best] < current * (1.0 - 1e-6):
                chosen[slot], improved = best, True
                F = F_minus + A[best].T @ A[best]
        if not improved:
            break
    return np.array(chosen, dtype=np.int64)


def suggest_poses(model: CalibratedModel, limits: Limits, n: int, position_only: bool = False,
                  candidates: Optional[int] = None, seed: int = 0, progress=None) -> dict:
    """{"q", "readings" (n, 5), "rank", "log_det"}: the n poses to measure (D-optimal among random candidates)."""
    if n < 1:
        raise ValueError(f"--suggest needs at least one pose, got {n}")
    rng = np.random.default_rng(seed)
    count = candidates if candidates is not None else max(1500, 20 * n)
    say = progress or (lambda _msg: None)
    say(f"drawing {count} candidate poses inside the limits")
    q, readings = candidate_poses(model, limits, count, rng)
    if len(q) < n:
        raise ValueError(f"only {len(q)} well-conditioned poses found inside the limits: fewer than the {n} asked")
    say(f"{len(q)} candidates: their information ({'positions' if position_only else 'full poses'})")
    A, rank = _information_blocks(model, q, readings, position_only)
    say(f"choosing {n} of them (D-optimal start, I-optimal exchanges)")
    pick = optimal_design(A, A[:, :3], n)
    F = np.einsum("mri,mrj->ij", A[pick], A[pick])
    return {"q": q[pick], "readings": readings[pick], "rank": rank,
            "log_det": float(np.linalg.slogdet(F)[1]), "candidates": len(q)}
