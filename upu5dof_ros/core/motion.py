"""The forward side of one actuator vector: every assembly mode with its motion (forward_modes), the motion of one
known mode (mode_motion, Eqs. 12a and 17), and tracking: the upright mode nearest the previous pose (track_motion),
what a tracking node does per measurement. One kernel call each (core.kernels.chains); the results are typed
(ForwardMode, TrackedMotion) and are the only readers of the kernels' buffers (FM_*, FX_* in core.kernels.layout).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .constants import FK_OK, SINGULAR_RATIO, STATUS_NONE, STATUS_OK, STATUSES
from .errors import InputShapeError, NonFiniteResultError
from .forward import forward_displacement, validate_actuators
from .geometry import Geometry, Limits
from .kernels import chains as k
from .kernels import layout
from .kernels.equations import quaternion_from_q
from .policy import NONFINITE_RESULT
from .validation import as_array, one_vector as _one

@dataclass(slots=True)
class ForwardMode:
    """One assembly mode: pose, and twist/acceleration where rates/accelerations were given (None if singular)."""

    q: NDArray[np.float64]
    position: NDArray[np.float64]
    quaternion: NDArray[np.float64]
    condition: float
    twist: Optional[NDArray[np.float64]]
    accel: Optional[NDArray[np.float64]]
    notes: list[str]
    upright: bool = True                    # False: |beta| >= 90 deg, the platform flipped (a real mode all the same)
    passive: Optional[NDArray[np.float64]] = None   # calibrated machine only: the UPU's theta2, theta3 (rad)


def forward_modes(geom: Geometry, actuators: ArrayLike, rates: ArrayLike | None = None,
                  accels: ArrayLike | None = None) -> tuple[str, list[ForwardMode], int]:
    """(status, modes, n_flipped) for one actuator vector: every real assembly mode with its motion, upright
    first-class and flipped ones (|beta| >= 90 deg) flagged `upright=False`, each group sorted by beta."""
    act = validate_actuators(actuators)
    if act.ndim != 1:
        raise InputShapeError(f"forward_modes takes one actuator vector, got shape {act.shape}")
    rates = None if rates is None else _one(rates, 5, "actuator rates")
    accels = None if accels is None else _one(accels, 5, "actuator accelerations")
    sols = forward_displacement(geom, act)
    modes = [mode_motion(geom, q, rates, accels) for q in sols.solutions()]
    modes += [mode_motion(geom, q, rates, accels, upright=False) for q in sols.q[sols.real & ~sols.upright]]
    return str(sols.status), modes, int(sols.n_outside_domain)


_NO_RATES = np.zeros(5)


def mode_motion(geom: Geometry, q: NDArray[np.float64], rates: NDArray[np.float64] | None,
                accels: NDArray[np.float64] | None, upright: bool = True) -> ForwardMode:
    """Pose, forward velocity and forward acceleration (Eqs. 12a, 17) of one known assembly mode q: one kernel call
    (core.kernels.chains.forward_motion)."""
    q = np.ascontiguousarray(q, dtype=np.float64)
    out = np.empty(layout.FM_SIZE)
    k.forward_motion(geom.packed, q, _NO_RATES if rates is None else np.asarray(rates, dtype=np.float64),
                     _NO_RATES if accels is None else np.asarray(accels, dtype=np.float64), rates is not None,
                     accels is not None, out)
    return _mode_from(out, q, np.array(quaternion_from_q(q)), rates is not None, accels is not None, upright)


class TrackedMotion:
    """One measurement through the forward chain: the upright mode nearest the previous pose and its motion."""

    __slots__ = ("status", "mode", "jump", "flipped", "inside_limits", "initialised", "_modes", "_upright")

    def __init__(self, status: str, mode: Optional[ForwardMode], jump: float, modes: NDArray[np.float64],
                 upright: NDArray[np.float64], flipped: int, inside_limits: bool) -> None:
        self.status = status                 # 'ok', 'no_solution' (no upright mode) or 'continuum'
        self.mode = mode                     # the chosen mode with its twist/acceleration; None unless 'ok'
        self.jump = jump                     # pose_distance(previous, chosen); inf without a solution
        self.flipped = flipped               # real modes with |beta| >= 90 deg (never chosen)
        self.inside_limits = inside_limits   # the chosen mode's legs and angles within `limits`
        self.initialised = False             # a tracker's: True when `previous` was a start pose, not a tracked one
        self._modes, self._upright = modes, upright

    @property
    def q(self) -> Optional[NDArray[np.float64]]:
        """(5,) the chosen pose; None unless status is 'ok'."""
        return None if self.mode is None else self.mode.q

    @property
    def upright_modes(self) -> NDArray[np.float64]:
        """(k, 5) every upright mode, the chosen one included (built on first use: most callers never ask)."""
        return self._modes[self._upright != 0.0]


def track_motion(geom: Geometry, actuators: ArrayLike, previous: ArrayLike, rates: ArrayLike | None = None,
                 accels: ArrayLike | None = None, limits: Limits | None = None) -> TrackedMotion:
    """The upright mode nearest `previous` (in pose_distance), its motion (mode_motion) and the limit test, in one
    kernel call (core.kernels.chains.forward_chain): what a
    tracking node does per measurement."""
    inp = np.zeros(layout.FIN_SIZE)
    inp[layout.FIN_ACT:layout.FIN_ACT + 5] = _one(actuators, 5, "actuators")
    inp[layout.FIN_PREV:layout.FIN_PREV + 5] = _one(previous, 5, "previous pose q")
    if rates is not None:
        inp[layout.FIN_RATES:layout.FIN_RATES + 5] = _one(rates, 5, "actuator rates")
        inp[layout.FIN_HAS_RATES] = 1.0
    if accels is not None:
        inp[layout.FIN_ACCELS:layout.FIN_ACCELS + 5] = _one(accels, 5, "actuator accelerations")
        inp[layout.FIN_HAS_ACCELS] = 1.0
    inp[layout.FIN_LIMITS:layout.FIN_LIMITS + 8] = (NO_LIMITS if limits is None else limits).packed
    out = np.empty(layout.FX_SIZE)
    k.forward_chain(geom.packed, inp, out)
    head = out[:layout.FX_MODES].tolist()                  # valid, status, count, best, jump as Python numbers
    if head[layout.FX_VALID] == layout.FC_NONFINITE_RESULT:
        raise NonFiniteResultError(NONFINITE_RESULT)
    if head[layout.FX_VALID] != layout.FC_VALID:
        validate_actuators(inp[layout.FIN_ACT:layout.FIN_ACT + 5])             # raises the error with its message
        for name, at in (("actuator rates", layout.FIN_RATES), ("actuator accelerations", layout.FIN_ACCELS),
                         ("previous pose q", layout.FIN_PREV)):
            as_array(inp[at:at + 5], 5, name)
    count, best = int(head[layout.FX_COUNT]), int(head[layout.FX_BEST])
    modes = out[layout.FX_MODES:layout.FX_MODES + 5 * count].reshape(count, 5)
    upright = out[layout.FX_UPRIGHT:layout.FX_UPRIGHT + count]
    flipped = count - int(np.count_nonzero(upright))
    if best < 0:
        code = int(head[layout.FX_STATUS])
        return TrackedMotion(STATUS_NONE if code == FK_OK else STATUSES[code], None, math.inf, modes, upright,
                             flipped, False)
    motion = out[layout.FX_MOTION:layout.FX_MOTION + layout.FM_SIZE]
    mode = _mode_from(motion, modes[best], out[layout.FX_QUAT:layout.FX_QUAT + 4], rates is not None,
                      accels is not None)
    return TrackedMotion(STATUS_OK, mode, head[layout.FX_JUMP], modes, upright, flipped, out[layout.FX_INSIDE] != 0.0)


#: Limits that everything is inside (track_motion without limits).
NO_LIMITS = Limits(leg_min=1e-300, leg_max=1e300, alpha=(-1.5707, 1.5707), beta=(-1.5707, 1.5707),
                    lambda_=(-1.5707, 1.5707))


def _mode_from(motion: NDArray[np.float64], q: NDArray[np.float64], quaternion: NDArray[np.float64],
               has_rates: bool, has_accels: bool, upright: bool = True) -> ForwardMode:
    """A ForwardMode from a forward_motion buffer (layout FM_* in core.kernels.layout)."""
    notes: list[str] = []
    twist = accel = None
    if motion[layout.FM_STATUS] == layout.MOTION_SINGULAR_VELOCITY:
        notes.append(f"forward velocity needs J^-1 but J is singular at this pose (|det J| / prod(row norms) < "
                     f"{SINGULAR_RATIO:g})")
    else:
        twist = motion[layout.FM_TWIST:layout.FM_TWIST + 6] if has_rates else None
        accel = motion[layout.FM_ACCEL:layout.FM_ACCEL + 6] if has_accels else None
    return ForwardMode(q=q, position=motion[layout.FM_POS:layout.FM_POS + 3], quaternion=quaternion,
                       condition=float(motion[layout.FM_COND]), twist=twist, accel=accel, notes=notes, upright=upright)


__all__ = ["ForwardMode", "TrackedMotion", "forward_modes", "mode_motion", "track_motion", "NO_LIMITS"]
