"""The machining path in joint space: q and the actuators (r1 r2 r3 alpha lambda) at any s, with their first three
derivatives along s by five-point finite differences of the exact path (or the first two by three-point ones, at
the output samples), each run's pieces extended beyond its ends, so a stop's kink is never differenced across.

The pose of a tip and an axis is core.tool_kinematics.tool_inverse's; for the usual mount (the tip on the tool
axis through o, the default) its closed form is evaluated here over whole batches (the same formulas: o = p - h n,
alpha = atan(Xo / (E - Yo)), lambda from the x component of Rz(-alpha) n, beta from its y, z), and checked against
tool_inverse in test_machining.py. Any other mount, and every point this batch cannot solve, goes through
tool_inverse itself, which then gives the refusal's reason (ToolPoseError).

On a calibrated machine (a CalibratedModel with errors: `calibration`) the closed form's pose is the start of the
calibrated tool IK over the batch (core.calibration.tool_batch, exact to rounding, so the stencils difference the
path's motion only): the actuators are the calibrated machine's readings, q its equivalent nominal pose (the
nominal machine's pose with the same readings, which the checks, the efforts and the stiffness take, as on the
nodes' target/path), and `reached` the tip and axis its measured frame reaches (tool_frames). Points it cannot
solve get core.calibration.tool.calibrated_tool_inverse's reason. Without errors the nominal route runs as it is.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..calibration.model import CalibratedModel
from ..calibration.tool import calibrated_tool_inverse
from ..calibration.tool_batch import calibrated_tool_batch
from ..constants import HALF_PI_DOMAIN
from ..geometry import Geometry
from ..inverse import inverse_displacement
from ..tool import Tool, Workpiece
from ..tool_kinematics import tool_inverse, tool_pose
from .path import MachiningPath

#: The largest finite-difference step along s (m): small against the pieces, large against rounding (the third
#: derivative's rounding error is ~1e-16 / h^3 relative).
STEP_MAX = 2e-5
#: The step is at most this fraction of the piece (and its neighbours) it is taken on.
STEP_FRACTION = 1.0 / 16.0
#: Pieces shorter than this (m) neither set a step nor get grid points: blends that (almost) meet leave such
#: straights, parts of a C2 curve that the stencils may cross.
MIN_SPAN = 1e-6
_OFFSETS = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
_OFFSETS3 = np.array([-1.0, 0.0, 1.0])
CHUNK = 1 << 16
#: The step is at most this fraction of the half-width of a blend acting on the piece (2 h / 16, as for a piece).
BLEND_FRACTION = 1.0 / 8.0


def _wrap(x):
    """x wrapped into [-pi, pi) (angle differences)."""
    return x - 2.0 * np.pi * np.floor((x + np.pi) / (2.0 * np.pi))


def tool_inverse_batch(geom: Geometry, tool: Tool, tips: NDArray[np.float64], axes: NDArray[np.float64],
                       part: Workpiece) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """(q (n, 5), ok (n,)) for tips and unit axes (n, 3) in the part frame: tool_inverse's closed form for a tip
    on the tool axis (ok False where it has no pose: those rows are NaN), tool_inverse row by row otherwise."""
    Rw, tw = part.rotation, np.asarray(part.position)
    p, n = tips @ Rw.T + tw, axes @ Rw.T
    d, a = np.asarray(tool.offset), np.asarray(tool.axis)
    h = float(d @ a)
    q = np.full((len(p), 5), np.nan)
    if np.linalg.norm(d - h * a) > 1e-15:
        ok = np.zeros(len(p), dtype=bool)
        for i in range(len(p)):
            try:
                q[i] = tool_inverse(geom, tool, p[i], n[i])
                ok[i] = True
            except Exception:           # the caller asks tool_inverse again for the reason
                pass
        return q, ok
    o = p - h * n
    den = geom.E - o[:, 1]
    ok = np.abs(den) > 1e-12 * geom.E
    alpha = np.arctan(o[:, 0] / np.where(ok, den, 1.0))
    ca, sa = np.cos(alpha), np.sin(alpha)
    m0, m1, m2 = ca * n[:, 0] + sa * n[:, 1], -sa * n[:, 0] + ca * n[:, 1], n[:, 2]
    rho, phi = np.hypot(a[0], a[2]), np.arctan2(a[2], a[0])
    ok &= (rho > 0) & (np.abs(m0) <= rho * (1 + 1e-12))
    c = np.clip(m0 / max(rho, 1e-300), -1.0, 1.0)
    best_b, best_l, best_cost = np.full(len(p), np.nan), np.full(len(p), np.nan), np.full(len(p), np.inf)
    theta, acos = np.arctan2(m2, m1), np.arccos(c)
    for sign in (1.0, -1.0):
        lam = _wrap(phi + sign * acos)
        uy, uz = a[1], -a[0] * np.sin(lam) + a[2] * np.cos(lam)
        beta = _wrap(theta - np.arctan2(uz, uy))
        good = (np.abs(lam) < HALF_PI_DOMAIN) & (np.abs(beta) < HALF_PI_DOMAIN)
        cost = np.where(good, np.abs(beta) + np.abs(lam), np.inf)
        take = cost < best_cost
        best_b, best_l, best_cost = (np.where(take, beta, best_b), np.where(take, lam, best_l),
                                     np.where(take, cost, best_cost))
    ok &= np.isfinite(best_cost)
    q[ok] = np.column_stack([alpha, best_b, best_l, o[:, 1], o[:, 2]])[ok]
    return q, ok


def calibrated(model: CalibratedModel | None) -> CalibratedModel | None:
    """The model when it has errors (the calibrated route), else None (the nominal route, bit for bit)."""
    return None if model is None or model.is_nominal else model


def first_unreachable(geom: Geometry, tool: Tool, part: Workpiece, tips, axes, ok,
                      calibration: CalibratedModel | None = None) -> tuple[int, str]:
    """(index, reason) of the first row the batch could not solve: tool_inverse's ToolPoseError text (on a
    calibrated machine calibrated_tool_inverse's, or the batch's code)."""
    i = int(np.flatnonzero(~ok)[0])
    model = calibrated(calibration)
    try:
        if model is None:
            tool_inverse(geom, tool, tips[i], axes[i], part)
        else:
            calibrated_tool_inverse(model, tool, tips[i], axes[i], part=part)
            q0, _ = tool_inverse_batch(geom, tool, tips[i:i + 1], axes[i:i + 1], part)
            reason = calibrated_tool_batch(model, tool, tips[i:i + 1], axes[i:i + 1], q0, part).reason(0)
            if reason is not None:
                return i, reason
    except Exception as exc:            # ToolPoseError, or an input error on a degenerate axis
        return i, " ".join(str(exc).split())
    return i, "the tool pose has no solution here"


@dataclass(frozen=True)
class JointSamples:
    """At path parameters s (n,): the tip and axis (part frame), q and the actuators with d/ds, d2/ds2, d3/ds3;
    `ok` False where a stencil point has no pose (then the rows are NaN)."""

    s: NDArray[np.float64]
    piece: NDArray[np.int64]
    tip: NDArray[np.float64]
    axis: NDArray[np.float64]
    q: NDArray[np.float64]
    dq: NDArray[np.float64]
    ddq: NDArray[np.float64]
    act: NDArray[np.float64]
    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    dtip: NDArray[np.float64]         # |d tip / ds| (n,)
    ok: NDArray[np.bool_]
    bad_tip: NDArray[np.float64]      # the stencil points without a pose (for the refusal's reason)
    bad_axis: NDArray[np.float64]
    reached: NDArray[np.float64] | None = None   # calibrated: the tip and axis reached (n, 6), base frame


def tool_frames(geom: Geometry, tool: Tool, js: JointSamples) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(tips, axes) (n, 3) of the machine at the samples, base frame: the nominal tool pose of q, or on a calibrated
    machine the calibrated one its readings reach."""
    if js.reached is None:
        return tool_pose(geom, tool, js.q)
    return js.reached[:, :3], js.reached[:, 3:]


def piece_steps(path: MachiningPath) -> NDArray[np.float64]:
    """The finite-difference step of each piece: STEP_MAX, or a fraction of it, of the blends acting on it and of
    its run neighbours."""
    span = np.maximum(path.s1 - path.s0, 0.0)
    span = np.where(span > MIN_SPAN, span, np.inf)
    blend = path.blend_scale()
    h = np.minimum(np.minimum(STEP_MAX, STEP_FRACTION * span), BLEND_FRACTION * blend)
    left, right = np.roll(h, 1), np.roll(h, -1)
    same_left = np.concatenate([[False], path.run[1:] == path.run[:-1]])
    same_right = np.concatenate([path.run[:-1] == path.run[1:], [False]])
    h = np.minimum(h, np.where(same_left, left, np.inf))
    return np.minimum(h, np.where(same_right, right, np.inf))


def joint_samples(geom: Geometry, tool: Tool, part: Workpiece, path: MachiningPath, s: NDArray[np.float64],
                  piece: NDArray[np.int64], steps: NDArray[np.float64] | None = None,
                  third: bool = True, calibration: CalibratedModel | None = None) -> JointSamples:
    """JointSamples at s on the given pieces (each evaluated within its run); without `third`, by three-point
    differences (C zero): the output samples, which need the first two derivatives only. Over chunks of CHUNK
    points (the memory stays bounded). With a calibrated `calibration`, on the calibrated machine (module
    docstring)."""
    s = np.asarray(s, dtype=np.float64)
    steps = piece_steps(path) if steps is None else steps
    model = calibrated(calibration)
    if len(s) > CHUNK:
        parts = [joint_samples(geom, tool, part, path, s[i:i + CHUNK], piece[i:i + CHUNK], steps, third, model)
                 for i in range(0, len(s), CHUNK)]
        return JointSamples(**{f.name: None if getattr(parts[0], f.name) is None else
                               np.concatenate([getattr(x, f.name) for x in parts])
                               for f in dataclasses.fields(JointSamples)})
    h = steps[piece]
    run = path.run[piece]
    offsets = _OFFSETS if third else _OFFSETS3
    w, c = len(offsets), len(offsets) // 2
    S = s[None, :] + offsets[:, None] * h[None, :]               # (w, n)
    pc = path.piece_at(S.ravel(), np.tile(run, w))
    tips, axes = path.evaluate(S.ravel(), pc)
    q, ok = tool_inverse_batch(geom, tool, tips, axes, part)
    if model is not None:
        cal = calibrated_tool_batch(model, tool, tips, axes, q, part)
        q, ok = cal.q, cal.ok
    good = ok.reshape(w, -1).all(axis=0)
    act = np.full((len(q), 5), np.nan)
    okr = np.tile(good, w)
    if model is not None:
        act[okr] = cal.actuators[okr]
        reached = np.hstack([cal.tip, cal.axis]).reshape(w, -1, 6)[c]
    elif np.any(okr):
        act[okr] = inverse_displacement(geom, q[okr], check_legs=False).actuators
    Q, T, X = q.reshape(w, -1, 5), tips.reshape(w, -1, 3), act.reshape(w, -1, 5)
    hh = h[:, None]
    if third:
        d1 = lambda F: (F[0] - 8 * F[1] + 8 * F[3] - F[4]) / (12 * hh)                       # noqa: E731
        d2 = lambda F: (-F[0] + 16 * F[1] - 30 * F[2] + 16 * F[3] - F[4]) / (12 * hh**2)      # noqa: E731
        d3 = lambda F: (-F[0] + 2 * F[1] - 2 * F[3] + F[4]) / (2 * hh**3)                     # noqa: E731
    else:
        d1 = lambda F: (F[2] - F[0]) / (2 * hh)                                                # noqa: E731
        d2 = lambda F: (F[2] - 2 * F[1] + F[0]) / hh**2                                        # noqa: E731
        d3 = lambda F: np.zeros_like(F[1])                                                     # noqa: E731
    Qu = Q.copy()
    Qu[..., :3] = Q[c][None, :, :3] + _wrap(Q[..., :3] - Q[c][None, :, :3])
    bad = ~ok.reshape(w, -1)
    return JointSamples(s=s, piece=piece, tip=T[c], axis=axes.reshape(w, -1, 3)[c], q=Q[c], dq=d1(Qu),
                        ddq=d2(Qu), act=X[c], A=d1(X), B=d2(X), C=d3(X), dtip=np.linalg.norm(d1(T), axis=1),
                        ok=good, bad_tip=tips.reshape(w, -1, 3).transpose(1, 0, 2)[bad.T],
                        bad_axis=axes.reshape(w, -1, 3).transpose(1, 0, 2)[bad.T],
                        reached=None if model is None else reached)
