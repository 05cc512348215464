"""Oracles and fixtures shared by test_calibration.py and test_calibration_identify.py: poses away
from singularities and folds, readings, random error vectors, the independent true machine (machine_truth) built
from a packed calibrated model, and pose comparisons."""
from pathlib import Path

import numpy as np
from helpers import GEOM, independent_actuators
from machine_truth import TrueMachine
from scipy.optimize import root
from scipy.spatial.transform import Rotation

from upu5dof_ros.core.calibration import parameters as table
from upu5dof_ros.core.calibration.identify import Measurements
from upu5dof_ros.core.calibration.model import CalibratedModel
from upu5dof_ros.core.forward import forward_displacement
from upu5dof_ros.core.geometry import Limits
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.core.solve import solve_inverse

ROOT = Path(__file__).resolve().parent.parent
LIMITS = Limits()
ZERO = np.zeros(table.SIZE)
#: The ranks of the identification Jacobian (41 parameters), the same on every seed tried: 6 combinations a
#: full-pose tracker cannot see (the prismatic's tilt about x, a passive-angle offset; the alpha and lambda offsets
#: against turns of the axes and of the measured frame; shifts of the chain beyond R3 along y and along the leg,
#: the latter against the r2 offset; a turn about x of R4 against the measured frame's), 9 for a position-only
#: tracker (the measured frame's turn, 3 more).
RANK_FULL, RANK_POSITION = 35, 32



# -- oracles ----------------------------------------------------------------------------------------------------
def conditioned_poses(rng: np.random.Generator, n: int, max_condition: float = 250.0) -> np.ndarray:
    """n random poses q inside LIMITS, condition number at most max_condition, and no other assembly mode within
    0.3 (rad or m, any pose parameter): away from singularities and from folds of the closures, where an error of
    a millimetre can make two nearby modes meet and vanish."""
    out = []
    while len(out) < n:
        q = rng.uniform([LIMITS.alpha[0], LIMITS.beta[0], LIMITS.lambda_[0], -0.3, 0.9],
                        [LIMITS.alpha[1], LIMITS.beta[1], LIMITS.lambda_[1], 0.3, 1.35])
        s = solve_inverse(GEOM, q)
        if LIMITS.verdict(q, s.ik.legs, s.condition) or s.condition > max_condition:
            continue
        gap = np.abs(forward_displacement(GEOM, s.actuators).solutions(upright_only=False) - q).max(axis=1)
        if np.sort(gap)[1:2].min(initial=np.inf) >= 0.3:
            out.append(q)
    return np.array(out)


def readings_of(q: np.ndarray) -> np.ndarray:
    """Readings of poses q: the nominal IK, recomputed independently (helpers.independent_actuators)."""
    return independent_actuators(GEOM, q)


def random_errors(rng: np.random.Generator, position: float = 1e-3, angle: float = 2e-3) -> np.ndarray:
    """An error vector with ~position (m) and ~angle (rad) per component, by the parameters' units."""
    scale = np.array([position if u == "m" else angle for u in table.UNITS])
    return scale * rng.standard_normal(table.SIZE)


def truth_of(model: CalibratedModel) -> TrueMachine:
    """The independent machine with the packed model's screws, home frame, balls and offsets: the balls of the
    platform go to TrueMachine's platform frame (the measured frame) by home^-1."""
    axes, points = model.screws
    H = np.eye(4)
    H[:3] = model.home
    base_balls, home_balls = model.balls
    Hinv = np.linalg.inv(H)
    platform = home_balls @ Hinv[:3, :3].T + Hinv[:3, 3]
    return TrueMachine(axes=axes.copy(), points=points.copy(), home=H, base_balls=base_balls.copy(),
                       platform_balls=platform, offsets=model.offsets.copy())


def rotation(quaternion) -> np.ndarray:
    return Rotation.from_quat(quaternion).as_matrix()


def turn(Ra: np.ndarray, Rb: np.ndarray) -> np.ndarray:
    """The rotation vector of Ra Rb^T (the base-frame turn from Rb to Ra)."""
    return Rotation.from_matrix(Ra @ Rb.T).as_rotvec()


def pose_error(T: np.ndarray, position, quaternion) -> float:
    """max(|position error| (m), |rotation matrix entry error|) between T (4x4) and (position, quaternion)."""
    return max(np.abs(T[:3, 3] - position).max(), np.abs(T[:3, :3] - rotation(quaternion)).max())


def machines(seeds):
    """(rng, CalibratedModel, TrueMachine) of random error vectors."""
    for seed in seeds:
        rng = np.random.default_rng(seed)
        model = CalibratedModel(GEOM, random_errors(rng))
        yield rng, model, truth_of(model)


def true_mode(truth: TrueMachine, readings, guess) -> np.ndarray:
    """The true machine's measured frame (4x4) at the solution of its two SPS closures from the passive angles
    `guess`. (TrueMachine.forward(guess=...) trusts scipy's `success`, which hybr denies when it has converged
    to rounding before xtol = 1e-14; the closures' residual is what counts.)"""
    x = np.asarray(readings, dtype=float) + truth.offsets

    def closure(t):
        return truth.legs(truth.chain([x[3], t[0], x[1], t[1], x[4]])) - x[[0, 2]]

    sol = root(closure, np.asarray(guess, dtype=float), method="hybr", options={"xtol": 1e-14})
    assert np.abs(closure(sol.x)).max() < 1e-11, (readings, guess)
    return truth.chain([x[3], sol.x[0], x[1], sol.x[1], x[4]])


def calibrated_passive(model: CalibratedModel, readings, position) -> np.ndarray:
    """The passive angles of the calibrated mode nearest `position` (a start for the true machine's closures)."""
    modes = model.forward(readings)
    return modes.passive[modes.nearest(position)]


def nominal_measurements(q: np.ndarray, orientation: bool) -> Measurements:
    pos, quat = q_to_position_quaternion(GEOM, q)
    return Measurements(readings_of(q), pos, quat if orientation else None)
