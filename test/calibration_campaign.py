"""A simulated measurement campaign on an independent true machine (test/machine_truth.py), for the calibration tests
and benchmarks/bench_calibration.py: a built machine with errors, the poses a tracker would measure (with noise,
optionally position-only or with gross outliers) and held-out poses to judge a calibration by.

The package is used only to choose readings (the nominal IK of random poses: what an operator would command) and
to give the true machine's root finder a start near the measured mode; every measured pose is the true machine's.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from machine_truth import TrueMachine
from scipy.spatial.transform import Rotation

from upu5dof_ros.core.geometry import Geometry, Limits
from upu5dof_ros.core.solve import solve_inverse

#: The issue's figures: errors of about 1 mm and 0.1 deg; noise 10 um per coordinate, 2e-5 rad per component.
POSITION_ERROR, ANGLE_ERROR = 1.0e-3, np.radians(0.1)
SIGMA_P, SIGMA_O = 1.0e-5, 2.0e-5


def leg_guess(geom: Geometry, q: np.ndarray) -> tuple:
    """(theta2, theta3) of the nominal machine at pose q, computed here from the leg vector a_2 - A_2."""
    a, b, lam, yo, zo = q
    E, e = geom.E, geom.e
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    o = np.array([(E - yo) * np.tan(a), yo, zo])
    y_axis = np.array([-sa * cb, ca * cb, sb])          # R e_y for R = Rz(a) Rx(b) Ry(lam)
    d = o + e * y_axis - np.array([0.0, E, 0.0])
    dy = -sa * d[0] + ca * d[1]
    theta2 = np.arctan2(-dy, d[2])
    return theta2, b - theta2


@dataclass
class Campaign:
    geometry: Geometry
    limits: Limits
    truth: TrueMachine
    rng: np.random.Generator

    @classmethod
    def new(cls, seed: int, geometry: Geometry = Geometry(), limits: Limits = Limits()) -> "Campaign":
        rng = np.random.default_rng(seed)
        truth = TrueMachine.nominal(geometry.base_side, geometry.platform_side).perturbed(
            rng, POSITION_ERROR, ANGLE_ERROR)
        return cls(geometry, limits, truth, rng)

    def random_q(self, n: int, max_condition: float = 250.0) -> np.ndarray:
        """n random poses inside the limits, condition number at most max_condition, where the truth assembles."""
        lim, out = self.limits, []
        while len(out) < n:
            q = self.rng.uniform([lim.alpha[0], lim.beta[0], lim.lambda_[0], -0.3, 0.9],
                                 [lim.alpha[1], lim.beta[1], lim.lambda_[1], 0.3, 1.35])
            s = solve_inverse(self.geometry, q)
            if lim.verdict(q, s.ik.legs, s.condition) or s.condition > max_condition:
                continue
            if self.true_pose(s.actuators, q) is not None:
                out.append(q)
        return np.array(out)

    def readings_of(self, q: np.ndarray) -> np.ndarray:
        return np.array([solve_inverse(self.geometry, x).actuators for x in q])

    def true_pose(self, readings: np.ndarray, q: np.ndarray):
        """The true machine's measured frame (4x4) for these readings, in the mode near pose q (None if none)."""
        nominal = solve_inverse(self.geometry, q).ik.o
        T = self.truth.forward(readings, guess=leg_guess(self.geometry, q)) or self.truth.forward(readings)
        T = [t for t in T if np.linalg.norm(t[:3, 3] - nominal) < 0.1]
        return min(T, key=lambda t: np.linalg.norm(t[:3, 3] - nominal)) if T else None

    def measure(self, q: np.ndarray, orientation: bool = True, outliers: float = 0.0, outlier_size: float = 1e-3):
        """The MEASUREMENTS.yaml document (and the noise-free poses) for poses q: readings, noisy positions and
        (optionally) orientations; a fraction `outliers` of the poses get a gross error of outlier_size (m). Poses
        where the built machine does not assemble are left out (the indices count the rows written)."""
        rows, truth = [], []
        for act, x in zip(self.readings_of(q), q):
            T = self.true_pose(act, x)
            if T is None:                    # the built machine does not assemble there (a pose at an edge)
                continue
            truth.append(T)
            p = T[:3, 3] + SIGMA_P * self.rng.standard_normal(3)
            row = {"actuators": act.tolist(), "position": p.tolist()}
            if orientation:
                R = Rotation.from_rotvec(SIGMA_O * self.rng.standard_normal(3)) * Rotation.from_matrix(T[:3, :3])
                row["orientation"] = R.as_quat().tolist()
            rows.append(row)
        bad = sorted(self.rng.choice(len(rows), int(round(outliers * len(rows))), replace=False).tolist()) \
            if outliers else []
        for k in bad:
            d = self.rng.standard_normal(3)
            rows[k]["position"] = (np.array(rows[k]["position"]) + outlier_size * d / np.linalg.norm(d)).tolist()
        return {"measurements": rows, "noise": {"position": SIGMA_P, "orientation": SIGMA_O}}, truth, bad


def errors_against(predicted_T: list, true_T: list) -> tuple:
    """(3-D position errors (m), orientation error angles (rad)) per pose."""
    dp = np.array([np.linalg.norm(a[:3, 3] - b[:3, 3]) for a, b in zip(predicted_T, true_T)])
    do = np.array([np.linalg.norm(Rotation.from_matrix(a[:3, :3] @ b[:3, :3].T).as_rotvec())
                   for a, b in zip(predicted_T, true_T)])
    return dp, do


def pose_matrix(position, quaternion) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(quaternion).as_matrix()
    T[:3, 3] = position
    return T
