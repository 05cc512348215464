"""`upu5dof forward`'s assembly modes, judged one way on the nominal and the calibrated machine:
the limits and the condition number (Limits.verdict), the clearance (core.clearance) and whether a floor-standing
machine can reach the mode: upright (|beta| < 90 deg) with the platform above the base (Zo > 0). Modes are listed
upright and above the base first, then upright below the base, then flipped (each group in the kinematics' order,
by beta). On the calibrated machine every check is made at the mode's equivalent nominal pose (the nominal pose
with the same readings, core.calibration.solver), as the forward node does.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Sequence

import numpy as np

from .config import Settings
from .core.calibration.solver import measured_mode
from .core.clearance import Clearance, ClearanceModel, collision_reason
from .core.errors import Upu5dofError
from .core.motion import ForwardMode, forward_modes

#: Largest difference of the UPU's passive angles (rad) at which a calibrated mode is the one that Newton reaches
#: from a nominal mode (its equivalent nominal pose).
SAME_MODE = 1e-6
#: Why a calibrated mode without an equivalent nominal pose is judged on its readings only.
NO_EQUIVALENT = ("no equivalent nominal pose (the nominal machine has no mode that leads to this one): only the "
                 "readings' limits checked")


def pose_clearance(model: ClearanceModel, settings: Settings, q: np.ndarray) -> tuple[Optional[dict], list[str]]:
    """(the pose's Clearance.as_dict() or None, warnings): a warning naming the pair when the clearance is below
    limits.min_clearance (with limits.check_clearance), or why it cannot be computed (then None)."""
    try:
        c = model.clearance(q)
    except Upu5dofError as exc:            # a zero-length leg, a flipped pose (|beta| >= 90 deg)
        return None, [f"clearance not computed: {' '.join(str(exc).split())}"]
    below = settings.limits_check_clearance and not c.distance >= settings.limits_min_clearance
    return c.as_dict(), [collision_reason(c, settings.limits_min_clearance)] if below else []


def describe_clearance(clearance: Optional[dict]) -> str:
    """Clearance.describe() of a JSON clearance (or why there is none)."""
    if clearance is None:
        return "not computed (see the warnings)"
    return Clearance(clearance["distance"], tuple(clearance["pair"]), np.asarray(clearance["points"])).describe()


def below_base(zo: float) -> str:
    """The note of an upright mode with the platform below the base."""
    return f"the platform is {-zo:.3g} m below the base (Zo = {zo:.6g} m): a floor-standing machine cannot reach it"


@dataclass(frozen=True)
class Verdict:
    """One mode judged: its JSON fields and its warnings (without the 'solution k: ' prefix)."""

    within_limits: bool
    above_base: bool
    clearance: Optional[dict]
    warnings: List[str]


def judge(settings: Settings, model: ClearanceModel, q: np.ndarray, legs: np.ndarray, condition: float,
          notes: Sequence[str] = (), upright: bool = True) -> Verdict:
    """A mode at pose q (the equivalent nominal pose on the calibrated machine) with these leg lengths."""
    limits = settings.limits.verdict(q, legs, condition)
    clearance, clear = pose_clearance(model, settings, q)
    above = bool(q[4] > 0.0)
    base = [] if above or not upright else [below_base(float(q[4]))]
    return Verdict(not limits, above, clearance, limits + list(notes) + clear + base)


def floor_order(upright: Sequence[bool], above: Sequence[bool]) -> List[int]:
    """The listing order: upright above the base, upright below it, flipped; stable within each group."""
    return sorted(range(len(upright)), key=lambda k: (not upright[k], not above[k]))


def floor_standing(solutions: Sequence[dict]) -> List[int]:
    """Indices of the listed modes a floor-standing machine can reach (upright, above the base)."""
    return [k for k, s in enumerate(solutions) if s["upright"] and s["above_base"]]


def equivalent_modes(settings: Settings, readings: Sequence[float],
                     passive: np.ndarray) -> List[Optional[ForwardMode]]:
    """For each calibrated mode (its passive angles, (k, 2)): the nominal mode of the same readings from which
    Newton reaches it (measured_mode), or None."""
    act = np.asarray(readings, dtype=float)
    _, nominal, _ = forward_modes(settings.geometry, act)
    reached = []
    for m in nominal:
        try:
            reached.append((m, measured_mode(settings.calibration, m, act, None).passive))
        except Upu5dofError:               # no calibrated mode near this nominal one
            continue
    out: List[Optional[ForwardMode]] = []
    for theta in np.asarray(passive, dtype=float).reshape(-1, 2):
        gaps = [float(np.max(np.abs(p - theta))) for _, p in reached]
        best = int(np.argmin(gaps)) if gaps else -1
        out.append(reached[best][0] if best >= 0 and gaps[best] < SAME_MODE else None)
    return out


def summary(r: dict) -> str:
    """The table's last line: which modes a floor-standing machine can reach, and which are within the limits."""
    def listed(ks):
        return ", ".join(str(k) for k in ks) if ks else "none"
    inside = [k for k, s in enumerate(r["solutions"]) if s.get("within_limits")]
    return (f"floor-standing (upright, platform above the base: Zo > 0): {listed(r['floor_standing'])}; "
            f"within the limits: {listed(inside)}")
