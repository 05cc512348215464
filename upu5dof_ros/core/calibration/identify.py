"""Identification of a built machine's calibration parameters from measured poses (docs/calibration.md).

Weighted nonlinear least squares (scipy.optimize.least_squares, behind `fit`): the residual of a measurement is the
calibrated FK's measured-frame pose, in the assembly mode nearest the measurement, minus the measurement, in units
of its noise (position per coordinate; orientation as the rotation vector of R_pred R_meas^T). The Jacobian is
exact (core.calibration.jacobian). The parameters are first reduced to the identifiable subspace of the weighted,
column-scaled Jacobian at the nominal machine (SVD): directions with a singular value below IDENTIFIABLE_RATIO of
the largest are reported and held at zero. The fit runs in stages: plain least squares on the poses the nominal
model predicts within CALM_FACTOR times the median error (a continuation: poses near a fold of the closures can
be centimetres off at the nominal model), then on every pose, then robust (Cauchy loss, so that a few gross
outliers do not pull the result), then plain again on the inliers (measurements within OUTLIER_SIGMA noise
sigmas; the others are reported as outliers), whose information gives the covariance.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Callable, Dict, List, Optional

import numpy as np
from numpy.typing import NDArray

from ..errors import Upu5dofError
from ..geometry import Geometry
from ..rotations import inverse_left_jacobian, matrix_from_quaternion, rotvec_from_matrix
from . import parameters as table
from .jacobian import joint_values, pose_jacobian
from .model import CalibratedModel, CalibrationError

#: A singular value of the scaled identification Jacobian below this fraction of the largest: unidentifiable.
IDENTIFIABLE_RATIO = 1e-7
#: Robust loss scale (noise sigmas): residual components beyond it weigh less and less (Cauchy).
ROBUST_SCALE = 3.0
#: A measurement whose 3-D position residual after the fit is above this many sigma_p is reported as an outlier.
OUTLIER_SIGMA = 8.0
#: How many parameters a pose set spread over the workspace identifies (structural: test_calibration checks it):
#: from full poses, and from positions only (the measured frame's rotation is then unseen).
STRUCTURAL_RANK = {"full": 35, "position": 32}
#: Evaluations per least-squares stage before it stops (then the result says it did not converge).
MAX_EVALUATIONS = 100
#: The first fit uses the poses the nominal model predicts within this many times the median error.
CALM_FACTOR = 3.0
#: Default noise when the file gives none: position (m per coordinate) and orientation (rad per component).
DEFAULT_NOISE = (1.0e-5, 2.0e-5)


class IdentificationError(Upu5dofError):
    """The measurements cannot identify the model (too few, all alike)."""


@dataclass(frozen=True)
class Measurements:
    """Measured poses: readings (N, 5), positions (N, 3), orientations (N, 4) xyzw or None (a position-only
    tracker), and the noise standard deviations."""

    readings: NDArray[np.float64]
    position: NDArray[np.float64]
    orientation: Optional[NDArray[np.float64]]
    sigma_position: float = DEFAULT_NOISE[0]
    sigma_orientation: float = DEFAULT_NOISE[1]

    @property
    def count(self) -> int:
        return len(self.readings)

    @property
    def rows_per_pose(self) -> int:
        return 3 if self.orientation is None else 6

    @cached_property
    def rotation(self) -> NDArray[np.float64]:
        """(N, 3, 3) the measured orientations as matrices (orientation given)."""
        return _rotation(self.orientation)

    def subset(self, keep: NDArray[np.bool_]) -> "Measurements":
        return Measurements(self.readings[keep], self.position[keep],
                            None if self.orientation is None else self.orientation[keep],
                            self.sigma_position, self.sigma_orientation)


@dataclass(frozen=True)
class Prediction:
    """The calibrated FK at every measurement: the mode nearest it."""

    position: NDArray[np.float64]       # (N, 3)
    rotation: NDArray[np.float64]       # (N, 3, 3)
    passive: NDArray[np.float64]        # (N, 2)


@dataclass(frozen=True)
class Identification:
    """The result of `identify`."""

    model: CalibratedModel
    std: NDArray[np.float64]                 # (SIZE,) standard deviations (Cramer-Rao, stated noise); 0 if held
    covariance: NDArray[np.float64]          # (SIZE, SIZE)
    rank: int
    unidentifiable: List[str]                # the held combinations, as readable sums
    null_space: NDArray[np.float64]          # (SIZE, SIZE - rank) their directions (unit vectors, parameter units)
    rms_before: Dict[str, float]
    rms_after: Dict[str, float]
    outliers: List[int]
    evaluations: int
    warnings: List[str]

    def report(self) -> dict:
        """The JSON form of `upu5dof calibrate --json`."""
        return {"rms_before": self.rms_before, "rms_after": self.rms_after, "rank": self.rank,
                "unidentifiable": self.unidentifiable, "parameters": self.model.values(),
                "std": table.values_from_vector(self.std), "outliers": self.outliers,
                "evaluations": self.evaluations, "parameter_count": table.SIZE, "warnings": self.warnings}


def _rotation(quat: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrices of quaternions xyzw (..., 4), normalised first."""
    return matrix_from_quaternion(quat / np.linalg.norm(quat, axis=-1, keepdims=True))


def _turns(data: Measurements, pred: Prediction) -> NDArray[np.float64]:
    """(N, 3): the rotation vectors of R_pred R_meas^T (the measured orientations must be given)."""
    return rotvec_from_matrix(pred.rotation @ np.swapaxes(data.rotation, -1, -2))


def _subset_prediction(pred: Prediction, keep: NDArray[np.bool_]) -> Prediction:
    return Prediction(pred.position[keep], pred.rotation[keep], pred.passive[keep])


def predict(model: CalibratedModel, data: Measurements, passive: Optional[NDArray[np.float64]] = None
            ) -> Prediction:
    """The calibrated FK at each measurement: Newton from `passive` (N, 2) where given (the same mode as before),
    else every mode, keeping the one nearest the measured position (and orientation, when measured)."""
    n = data.count
    pos, rot, th = np.empty((n, 3)), np.empty((n, 3, 3)), np.empty((n, 2))
    Rm = None if data.orientation is None else data.rotation
    for i in range(n):
        modes = model.track(data.readings[i], passive[i]) if passive is not None else None
        if modes is None:
            modes = model.forward(data.readings[i])
            if modes.count == 0:
                raise CalibrationError(f"measurements[{i}]: the {'nominal' if model.is_nominal else 'calibrated'} "
                                       "machine has no assembly mode for these readings")
            cost = np.linalg.norm(modes.position - data.position[i], axis=1) / data.sigma_position
            if Rm is not None:
                turn = rotvec_from_matrix(_rotation(modes.quaternion) @ Rm[i].T)
                cost = cost + np.linalg.norm(turn, axis=1) / data.sigma_orientation
            k = int(np.argmin(cost))
        else:
            k = 0
        pos[i], rot[i], th[i] = modes.position[k], _rotation(modes.quaternion[k]), modes.passive[k]
    return Prediction(pos, rot, th)


def residuals(data: Measurements, pred: Prediction) -> NDArray[np.float64]:
    """(N, 3 or 6): (predicted - measured position) / sigma_p and the turn R_pred R_meas^T / sigma_o."""
    r = (pred.position - data.position) / data.sigma_position
    if data.orientation is None:
        return r
    return np.concatenate([r, _turns(data, pred) / data.sigma_orientation], axis=1)


def residual_jacobian(model: CalibratedModel, data: Measurements, pred: Prediction) -> NDArray[np.float64]:
    """(N * rows, SIZE): d residuals / d parameters, exact."""
    J = pose_jacobian(model.geometry, model.errors, model.packed,
                      joint_values(model.packed, data.readings, pred.passive))
    J[:, :3] /= data.sigma_position
    if data.orientation is None:
        return J[:, :3].reshape(-1, table.SIZE)
    J[:, 3:] = np.einsum("nij,njc->nic", inverse_left_jacobian(_turns(data, pred)), J[:, 3:]) / data.sigma_orientation
    return J.reshape(-1, table.SIZE)


def rms(data: Measurements, pred: Prediction, keep: Optional[NDArray[np.bool_]] = None) -> Dict[str, float]:
    """RMS over poses of the 3-D position error (m) and of the orientation error angle (rad, if measured)."""
    keep = np.ones(data.count, bool) if keep is None else keep
    if not keep.any():                                 # every pose an outlier: nothing to average (JSON null)
        return {"position": float("nan"), **({} if data.orientation is None else {"orientation": float("nan")})}
    out = {"position": float(np.sqrt(np.mean(np.sum((pred.position - data.position)[keep] ** 2, axis=1))))}
    if data.orientation is not None:
        out["orientation"] = float(np.sqrt(np.mean(np.sum(_turns(data, pred)[keep] ** 2, axis=1))))
    return out


def combinations(null: NDArray[np.float64], threshold: float = 1e-3) -> List[str]:
    """The unidentifiable directions (columns of null) as readable sums, one per direction: the reduced row echelon
    form of their span, pivoting on the parameters in reverse table order (the measured frame, the offsets and the
    balls first), so that the text depends on the span only, not on the basis an SVD happened to return (nor on
    the rounding of compiled or interpreted kernels). Each sum has a pivot parameter of coefficient 1 that no other
    contains, e.g. 'frame.rotation.y - 1 offsets.lambda + 0.3 platform_ball_3.z ...'."""
    A = null.T.copy()
    rows, pivots, r = A.shape[0], [], 0
    tol = 1e-6 * max(float(np.abs(A).max(initial=0.0)), 1e-300)
    for c in reversed(range(table.SIZE)):
        if r == rows:
            break
        i = r + int(np.argmax(np.abs(A[r:, c])))
        if abs(A[i, c]) <= tol:
            continue
        A[[r, i]] = A[[i, r]]
        A[r] /= A[r, c]
        for k in range(rows):
            if k != r:
                A[k] -= A[k, c] * A[r]
        pivots.append(c)
        r += 1
    out = []
    for r, c in enumerate(pivots):
        terms = [(A[r, k], table.NAMES[k]) for k in range(table.SIZE) if k != c and abs(A[r, k]) >= threshold]
        terms.sort(key=lambda t: (-round(abs(t[0]), 6), t[1]))
        out.append(table.NAMES[c] + "".join(f" {'-' if v < 0 else '+'} {abs(v):.3g} {name}" for v, name in terms))
    return out


def identifiable_subspace(J: NDArray[np.float64]):
    """(basis (SIZE, rank), null directions (SIZE, SIZE - rank), rank) of a residual Jacobian, both in parameter
    units: the SVD of its column-scaled form (a parameter that moves nothing is a null direction of its own)."""
    scale = np.linalg.norm(J, axis=0)
    live = scale > 1e-12 * max(scale.max(), 1e-300)
    D = np.where(live, 1.0 / np.where(live, scale, 1.0), 0.0)
    # thin when there are more rows than parameters (Vt is then whole; U, never used, would be rows x rows)
    _, s, Vt = np.linalg.svd(J * D, full_matrices=J.shape[0] < J.shape[1])
    rank = int(np.sum(s > IDENTIFIABLE_RATIO * s[0]))
    basis = D[:, None] * Vt[:rank].T
    null = np.where(live, D, 1.0)[:, None] * Vt[rank:].T
    if null.shape[1]:
        null, _ = np.linalg.qr(null)
    return basis, null, rank


def fit(residual: Callable, jacobian: Callable, z0: NDArray[np.float64], robust: bool):
    """Our wrapper over the solver (scipy's trust-region least squares): the minimiser z of sum rho(residual(z)^2),
    rho the Cauchy loss at ROBUST_SCALE when robust, else plain squares."""
    from scipy.optimize import least_squares
    sol = least_squares(residual, z0, jac=jacobian, method="trf", x_scale="jac", loss="cauchy" if robust else "linear",
                        f_scale=ROBUST_SCALE, xtol=1e-12, ftol=1e-12, gtol=1e-10, max_nfev=MAX_EVALUATIONS)
    return sol.x, sol.status > 0


class _Problem:
    """The least-squares problem in the identifiable coordinates z (p = basis z) for one measurement set and one
    fit stage: residuals and their Jacobian, each a function of z alone. Each measurement's mode is the one that
    Newton reaches from a fixed start, the passive angles of the mode nearest it at the stage's first z (the
    nearest mode anew where Newton fails). So the residual is continuous in z (the nearest mode at every
    evaluation jumps where two modes are about as near), and it does not depend on the trial steps before it
    (tracking from the previous evaluation did: a rejected step that reached another mode left the next
    evaluations there)."""

    def __init__(self, geom: Geometry, basis: NDArray[np.float64], data: Measurements, z0: NDArray[np.float64],
                 say: Callable[[str], None], counter: list) -> None:
        self.geom, self.basis, self.data, self.say, self.counter = geom, basis, data, say, counter
        try:
            self.starts = predict(CalibratedModel(geom, basis @ z0), data).passive
        except CalibrationError as exc:
            raise IdentificationError(f"{exc} (at the parameters of the previous fit stage: the measurements do not "
                                      "fit one machine; check them for gross errors)") from None
        self._cache: Optional[tuple] = None

    def evaluate(self, z: NDArray[np.float64]):
        key = z.tobytes()
        if self._cache is not None and self._cache[0] == key:
            return self._cache[1:]
        m = CalibratedModel(self.geom, self.basis @ z)
        pred = predict(m, self.data, self.starts)
        self.counter[0] += 1
        self._cache = (key, m, pred)
        return m, pred

    def residual(self, z):
        try:
            _, pred = self.evaluate(z)
        except CalibrationError:
            # a trial step where some measured pose has no assembly mode (the step crossed a fold of the
            # closures): an enormous cost, so that the trust region rejects it and shrinks
            self._cache = None
            return np.full(self.data.count * self.data.rows_per_pose, 1e12)
        r = residuals(self.data, pred).ravel()
        if self.counter[0] % 5 == 1:
            self.say(f"  evaluation {self.counter[0]}: RMS residual {np.sqrt(np.mean(r * r)):.3g} sigma")
        return r

    def jacobian(self, z):
        m, pred = self.evaluate(z)
        return residual_jacobian(m, self.data, pred) @ self.basis

    def fit(self, z: NDArray[np.float64], robust: bool, warnings: List[str], stage: str):
        z, converged = fit(self.residual, self.jacobian, z, robust)
        if not converged:
            warnings.append(f"{stage}: stopped after {MAX_EVALUATIONS} evaluations without converging")
            self.say(f"warning: {warnings[-1]}")
        return z


def identify(geom: Geometry, data: Measurements, robust: bool = True,
             progress: Optional[Callable[[str], None]] = None) -> Identification:
    """The calibration parameters that best explain `data` (see the module's docstring)."""
    say = progress or (lambda _msg: None)
    nominal = CalibratedModel(geom, np.zeros(table.SIZE))
    pred0 = predict(nominal, data)
    J0 = residual_jacobian(nominal, data, pred0)
    basis, null, rank = identifiable_subspace(J0)
    needed = STRUCTURAL_RANK["full" if data.orientation is not None else "position"]
    if J0.shape[0] <= needed:
        raise IdentificationError(
            f"too few poses: {data.count} poses give {J0.shape[0]} residuals for the {needed} identifiable "
            f"parameters; measure at least {needed // data.rows_per_pose + 1} poses (30 or more for accuracy)")
    warnings = [] if rank >= needed else [
        f"the poses identify only {rank} of the {needed} identifiable parameters (too alike?): the other "
        f"directions are held at zero; measure poses spread over the workspace (upu5dof calibrate --suggest)"]
    for w in warnings:
        say(f"warning: {w}")
    say(f"{data.count} poses, {J0.shape[0]} residuals; {rank} of {table.SIZE} parameters identifiable, "
        f"{table.SIZE - rank} held at zero")
    z, counter = np.zeros(rank), [0]
    # continuation: the poses the nominal model already predicts within a few times the median error first (a pose
    # near a fold of the closures can be centimetres off at the nominal model, where its linearisation misleads
    # and its nearest mode may be the wrong one), then every pose from there; each stage's modes start anew
    error0 = np.linalg.norm(pred0.position - data.position, axis=1)
    calm = error0 <= CALM_FACTOR * np.median(error0)
    if not calm.all() and calm.sum() * data.rows_per_pose > 2 * needed:
        say(f"plain least squares on the {int(calm.sum())} poses within {CALM_FACTOR:g} x the median error")
        z = _Problem(geom, basis, data.subset(calm), z, say, counter).fit(z, False, warnings, "the calm poses' fit")
    say("plain least squares")
    z = _Problem(geom, basis, data, z, say, counter).fit(z, False, warnings, "the plain fit")
    keep = np.ones(data.count, bool)
    if robust:
        say("robust least squares (Cauchy loss)")
        z = _Problem(geom, basis, data, z, say, counter).fit(z, True, warnings, "the robust fit")
        # then plain least squares on the inliers only: the robust loss is less efficient on Gaussian noise
        distance = np.linalg.norm(predict(CalibratedModel(geom, basis @ z), data).position - data.position, axis=1)
        inliers = distance <= OUTLIER_SIGMA * data.sigma_position
        if inliers.sum() * data.rows_per_pose > needed:
            say(f"plain least squares on the {int(inliers.sum())} inliers")
            z = _Problem(geom, basis, data.subset(inliers), z, say, counter).fit(z, False, warnings,
                                                                                "the inliers' fit")
            keep = inliers
    m = CalibratedModel(geom, basis @ z)
    pred = predict(m, data)
    # the covariance of the poses the final fit used (the Cramer-Rao bound under the stated noise)
    Jz = residual_jacobian(m, data.subset(keep), _subset_prediction(pred, keep)) @ basis
    cov_z = np.linalg.pinv(Jz.T @ Jz)
    cov = basis @ cov_z @ basis.T
    distance = np.linalg.norm(pred.position - data.position, axis=1)
    outliers = np.flatnonzero(distance > OUTLIER_SIGMA * data.sigma_position)
    keep = np.ones(data.count, bool)
    keep[outliers] = False
    after = rms(data, pred, keep)
    after_all = rms(data, pred)
    rms_after = dict(after, **{f"{k}_all_poses": v for k, v in after_all.items()})
    return Identification(model=m, std=np.sqrt(np.clip(np.diag(cov), 0.0, None)), covariance=cov, rank=rank,
                          unidentifiable=combinations(null),
                          null_space=null, rms_before=rms(data, pred0), rms_after=rms_after,
                          outliers=[int(i) for i in outliers], evaluations=counter[0], warnings=warnings)
