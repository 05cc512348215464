"""MEASUREMENTS.yaml (docs/calibration.md): measured poses for `upu5dof calibrate`, read and checked.

    measurements:
      - actuators: [r1, r2, r3, alpha, lambda]   # encoder readings (m, rad)
        position: [x, y, z]                      # measured platform frame origin, base frame (m)
        orientation: [qx, qy, qz, qw]            # optional (every pose or none): a position-only tracker omits it
    noise: {position: 1.0e-5, orientation: 2.0e-5}   # optional standard deviations (m, rad)

Every problem is one MeasurementError naming the field (`measurements[3].position`), "not finite" for NaN or Inf,
or "YAML" and where parsing stopped.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, List, Optional, Sequence

import numpy as np

from ..constants import MEASURED_QUATERNION_TOLERANCE
from ..errors import Upu5dofError
from ..files import read_yaml_file
from ..geometry import Limits
from ..rotations import is_unit
from .identify import DEFAULT_NOISE, Measurements


class MeasurementError(Upu5dofError):
    """MEASUREMENTS.yaml is not YAML, or a field is missing, not numbers, not finite or outside the limits."""


def _number(x: Any, where: str) -> float:
    """x as a finite float, or MeasurementError naming `where` ("not a number", "not finite")."""
    if isinstance(x, bool):
        raise MeasurementError(f"{where} is not a number: {x!r}")
    try:
        f = float(x)
    except (TypeError, ValueError):
        raise MeasurementError(f"{where} is not a number: {x!r}") from None
    if not math.isfinite(f):
        raise MeasurementError(f"{where} is not finite ({x!r}: NaN or Inf)")
    return f


def _numbers(value: Any, n: int, where: str) -> List[float]:
    if not isinstance(value, (list, tuple)) or len(value) != n:
        raise MeasurementError(f"{where} must be a list of {n} numbers, got {value!r}")
    return [_number(x, f"{where}[{k}]") for k, x in enumerate(value)]


def _positive(value: Any, where: str) -> float:
    f = _number(value, where)
    if not f > 0.0:
        raise MeasurementError(f"{where} must be a positive standard deviation, got {value!r}")
    return f


def reading_violations(limits: Limits, act: Sequence[float]) -> List[str]:
    """Why readings (r1, r2, r3, alpha, lambda) are outside the limits ([] when inside)."""
    out = []
    for k in range(3):
        if not limits.leg_min <= act[k] <= limits.leg_max:
            out.append(f"r{k + 1} = {act[k]:.6g} m outside [{limits.leg_min}, {limits.leg_max}] m")
    for k, name, (lo, hi) in ((3, "alpha", limits.alpha), (4, "lambda", limits.lambda_)):
        if not lo <= act[k] <= hi:
            out.append(f"{name} = {act[k]:.6g} rad outside [{lo}, {hi}] rad")
    return out


def parse_measurements(data: Any, limits: Limits, where: str = "measurements") -> Measurements:
    """Measurements from the YAML document `data` (a mapping with `measurements` and an optional `noise`)."""
    rows = data.get("measurements") if isinstance(data, dict) else None
    if not isinstance(rows, list) or not rows:
        raise MeasurementError(f"{where}: expected a non-empty list under 'measurements'")
    readings, positions, orientations = [], [], []
    for i, row in enumerate(rows):
        at = f"measurements[{i}]"
        if not isinstance(row, dict):
            raise MeasurementError(f"{at} must be a mapping with actuators, position (and orientation)")
        unknown = sorted(set(map(str, row)) - {"actuators", "position", "orientation"})
        if unknown:
            raise MeasurementError(f"{at}: unknown key(s) {', '.join(unknown)}")
        for key in ("actuators", "position"):
            if key not in row:
                raise MeasurementError(f"{at}.{key} is missing")
        act = _numbers(row["actuators"], 5, f"{at}.actuators")
        bad = reading_violations(limits, act)
        if bad:
            raise MeasurementError(f"{at}.actuators outside the limits: {'; '.join(bad)}")
        readings.append(act)
        positions.append(_numbers(row["position"], 3, f"{at}.position"))
        if "orientation" in row:
            quat = _numbers(row["orientation"], 4, f"{at}.orientation")
            norm = math.sqrt(sum(x * x for x in quat))
            if not is_unit(norm, MEASURED_QUATERNION_TOLERANCE):
                raise MeasurementError(f"{at}.orientation is not a unit quaternion (norm {norm:.6g})")
            orientations.append([x / norm for x in quat])
    if orientations and len(orientations) != len(rows):
        raise MeasurementError(f"{where}: orientation is given for {len(orientations)} of {len(rows)} poses: give it "
                               "for every pose (a full-pose tracker) or for none (a position-only one)")
    noise = data.get("noise") or {}
    if not isinstance(noise, dict) or set(map(str, noise)) - {"position", "orientation"}:
        raise MeasurementError(f"{where}: noise must be a mapping with position and/or orientation, got {noise!r}")
    sp = _positive(noise["position"], "noise.position") if "position" in noise else DEFAULT_NOISE[0]
    so = _positive(noise["orientation"], "noise.orientation") if "orientation" in noise else DEFAULT_NOISE[1]
    return Measurements(np.array(readings), np.array(positions), np.array(orientations) if orientations else None,
                        sp, so)


def read_measurements(path: str | Path, limits: Limits) -> Measurements:
    """parse_measurements of the file `path` (MeasurementError when it is not YAML or not valid)."""
    data = read_yaml_file(path, MeasurementError, keys=("measurements", "noise"), required=("measurements",))
    return parse_measurements(data, limits, str(path))


def measurements_document(readings: np.ndarray, positions: Optional[np.ndarray] = None,
                          orientations: Optional[np.ndarray] = None, noise: Optional[dict] = None) -> dict:
    """The MEASUREMENTS.yaml form: readings only (a plan to measure) or with what was measured."""
    rows = []
    for k, act in enumerate(readings):
        row: dict = {"actuators": [float(x) for x in act]}
        if positions is not None:
            row["position"] = [float(x) for x in positions[k]]
        if orientations is not None:
            row["orientation"] = [float(x) for x in orientations[k]]
        rows.append(row)
    out: dict = {"measurements": rows}
    if noise:
        out["noise"] = {k: float(v) for k, v in noise.items()}
    return out
