"""Assembly-mode tracking for the forward node: continuity with the previous solution, branch-jump detection.
Pure Python + core; no rclpy."""
from __future__ import annotations

from typing import Optional

import numpy as np
from numpy.typing import NDArray

from ...config import Settings
from ...core.calibration.solver import measured_mode
from ...core.errors import Upu5dofError
from ...core.constants import STATUS_CONTINUUM, STATUS_NONE
from ...core.motion import TrackedMotion, track_motion
from ...core.errors import InputRejected


#: A measured leg longer than this many times limits.leg_max is refused as implausible (a broken sensor or a unit
#: mistake), before any kinematics.
PLAUSIBLE_LEG_FACTOR = 10.0


class BranchTracker:
    """Keeps the previous solution; picks the FK solution nearest to it; refuses jumps > max_branch_jump."""

    def __init__(self, settings: Settings):
        self.settings = settings
        self.previous: Optional[NDArray[np.float64]] = None

    def reset(self) -> None:
        self.previous = None

    def update(self, actuators: NDArray[np.float64], rates: Optional[NDArray[np.float64]] = None,
               accels: Optional[NDArray[np.float64]] = None) -> TrackedMotion:
        """Solve and track one measurement; InputRejected (state unchanged) on no solution or a branch jump."""
        s = self.settings
        plausible = PLAUSIBLE_LEG_FACTOR * s.limits.leg_max
        for name, r in zip(s.joint_names[:3], actuators[:3]):
            if not r <= plausible:
                raise InputRejected(f"{name} = {r:.6g} m is implausible: more than {PLAUSIBLE_LEG_FACTOR:g} x "
                                    f"limits.leg_max ({plausible:g} m)")
        ref = s.home if self.previous is None else self.previous
        try:
            tr = track_motion(s.geometry, actuators, ref, rates, accels, s.limits)
        except Upu5dofError as exc:
            raise InputRejected(str(exc)) from None
        if tr.status == STATUS_NONE:
            raise InputRejected("actuator values have no forward-kinematics solution (no assembly mode)" if not
                                tr.flipped else f"actuator values have no upright assembly mode, only {tr.flipped} "
                                "flipped one(s) with |beta| >= 90 deg (not tracked)")
        if tr.status == STATUS_CONTINUUM:
            raise InputRejected("alpha = lambda = 0 with r1 = r3: a continuum of poses (self-motion), pose undefined")
        if self.previous is not None and tr.jump > s.max_branch_jump:
            raise InputRejected(f"branch jump: the nearest assembly mode is {tr.jump:.4g} away from the tracked "
                                f"pose (max_branch_jump {s.max_branch_jump:g}); call ~/reset to re-initialise")
        mode = tr.mode
        if (rates is not None and mode.twist is None) or (accels is not None and mode.accel is None):
            raise InputRejected("; ".join(mode.notes) or "forward velocity/acceleration undefined at this pose")
        if s.calibration is not None:                   # the built machine's measured frame (core.calibration)
            try:
                tr.mode = measured_mode(s.calibration, mode, actuators, rates)
            except Upu5dofError as exc:
                raise InputRejected(str(exc)) from None
        if self.previous is None:                       # chosen by nearness to `home`, not by continuity
            tr.initialised, tr.jump = True, 0.0
        self.previous = mode.q
        return tr
