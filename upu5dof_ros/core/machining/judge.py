"""What the output samples of a machining plan are judged by, and what each sample is named after: the use of
every drive limit by the issue's judgement (finite differences at the output rate), the limit that binds at each
sample (the `limit` of `upu5dof machine --json`), and the samples check_path sees.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .timing import DRIVES

#: The output samples are checked (stroke, angles, condition, clearance) at least this often along the path (m of s);
#: the grid, at most the grid step apart, is checked at every point.
CHECK_STEP = 5e-4
#: A sample whose most used limit is below this fraction of it, at rest, is named "stop".
STOP_USE = 0.5
#: A limit's fraction is lowered over this many grid points on either side of a sample that exceeds it ...
NEAR = 2
#: ... to what keeps it below the limit (the judged excess removed, and this much more).
BACKOFF = 0.995


def limit_use(smp, vel, acc, jerk) -> NDArray[np.float64]:
    """(n, 3, 5): each sample's use of each drive's velocity, acceleration and jerk limit, judged at the output
    rate: the larger of the reported value and the finite differences over the intervals on either side (the
    actuators for the velocity, the velocities for the acceleration; the jerk from the accelerations only)."""
    n = len(smp.t)
    out = np.zeros((n, 3, 5))
    out[:, 0] = np.abs(smp.velocity) / vel
    out[:, 1] = np.abs(smp.acceleration) / acc
    if n < 2:
        return out
    dt = np.diff(smp.t)[:, None]
    for i, (x, lim) in enumerate(((smp.actuators, vel), (smp.velocity, acc), (smp.acceleration, jerk))):
        d = np.abs(np.diff(x, axis=0)) / dt / lim
        out[:-1, i] = np.maximum(out[:-1, i], d)
        out[1:, i] = np.maximum(out[1:, i], d)
    return out


def cap_limits(path, piece, s, sd, sdd, sddd, caps, grid_s) -> list:
    """What binds at each sample: the cap's term at the cap ("corner" for a curvature term within a lone blend),
    else the path jerk or acceleration bound; "stop" at rest. Between them (a change of speed below the bounds of
    this point, held by those elsewhere in its section): the bound of the phase it is in."""
    g = np.clip(np.searchsorted(grid_s, s), 0, len(grid_s) - 1)
    cap = np.interp(s, grid_s, caps.cap)
    name = caps.cap_name[g].astype(str)
    at_cap = sd >= 0.99 * cap
    out = np.where(at_cap, name, None)
    curve = np.char.startswith(name, "acceleration") | np.char.startswith(name, "jerk")
    out = np.where(at_cap & curve & path.in_blend(s, piece, lone_only=True), "corner", out)
    free = out == None  # noqa: E711
    out = np.where(free & (np.abs(sddd) >= 0.98 * caps.jmax[g]), caps.jmax_name[g], out)
    free = out == None  # noqa: E711
    out = np.where(free & (np.abs(sdd) >= 0.98 * caps.amax[g]), caps.amax_name[g], out)
    free = out == None  # noqa: E711
    out = np.where(free & (sd <= 1e-9), "stop", out)
    free = out == None  # noqa: E711
    out = np.where(free & (sddd != 0), caps.jmax_name[g], out)
    free = out == None  # noqa: E711
    out = np.where(free & (sdd != 0), caps.amax_name[g], out)
    out = np.where(out == None, name, out)  # noqa: E711
    return [str(x) for x in out]


def checked_samples(s: NDArray[np.float64], step: float = CHECK_STEP) -> NDArray[np.int64]:
    """The samples check_path sees: the first of every `step` / 2 of s, and the last before each gap, so that the
    checked ones are at most `step` apart along the path where the samples are closer (and every sample where
    they are farther apart); the last sample too."""
    b = np.floor(np.asarray(s) / (0.5 * step)).astype(np.int64)
    first = np.concatenate([[True], b[1:] != b[:-1]])
    before_gap = np.concatenate([np.abs(np.diff(b)) > 1, [True]])
    return np.flatnonzero(first | before_gap)


def lower_fractions(margin: NDArray[np.float64], grid_s: NDArray[np.float64], s: NDArray[np.float64],
                    use: NDArray[np.float64]) -> None:
    """Where a sample (at s, its use (n, 3, 5) of the velocity, acceleration and jerk limits) exceeds a limit, lower
    that kind's fraction (margin (m, 3) at the grid grid_s) over NEAR grid points on either side, by the excess
    and BACKOFF (at most halved). In place."""
    k, kind = np.nonzero(np.max(use, axis=2) > 1.0)
    if not len(k):
        return
    f = np.clip(BACKOFF / np.max(use[k, kind], axis=1), 0.5, BACKOFF)
    g = np.searchsorted(grid_s, s[k])
    idx = (g[:, None] + np.arange(-NEAR, NEAR + 1)[None]).clip(0, len(grid_s) - 1).ravel()
    which = np.repeat(np.arange(len(k)), 2 * NEAR + 1)
    np.minimum.at(margin, (idx, kind[which]), margin[idx, kind[which]] * f[which])


def judged_limits(use: NDArray[np.float64], feed_use: NDArray[np.float64], effort_use: NDArray[np.float64],
                  corner: NDArray[np.bool_], at_rest: NDArray[np.bool_]) -> list:
    """What binds at each sample of a timing that runs at its limits (machining.refine): the most used of the
    velocity, acceleration and jerk limits (use (n, 3, 5), limit_use), the feed (feed_use (n,): the tip speed over
    the programmed feed) and the efforts (effort_use (n, 5)); "corner" where that is an acceleration or jerk within
    a lone blend (`corner`: the curvature terms bind), "stop" at rest where nothing is used by STOP_USE."""
    names = np.array([f"{kind} {d}" for kind in ("velocity", "acceleration", "jerk") for d in DRIVES]
                     + ["feed"] + [f"effort {d}" for d in DRIVES], dtype=object)
    table = np.column_stack([use.reshape(len(use), -1), feed_use, effort_use])
    k = np.argmax(table, axis=1)
    out = names[k]
    curve = (k >= 5) & (k < 15)
    out = np.where(corner & curve, "corner", out)
    out = np.where(at_rest & (table[np.arange(len(k)), k] < STOP_USE), "stop", out)
    return [str(x) for x in out]


__all__ = ["limit_use", "cap_limits", "judged_limits", "lower_fractions", "checked_samples", "CHECK_STEP"]
