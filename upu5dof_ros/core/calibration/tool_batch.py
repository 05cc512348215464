"""The calibrated tool IK over batches (kernels.calibrated_tool.tool_inverse_batch): for tool tips and axes (n, 3),
in the base frame or in the part frame of a workpiece, the calibrated machine's readings, the tip and axis it
reaches (exact to rounding: a finite-difference stencil along a path may difference them), its passive angles
and the equivalent nominal pose q (the nominal machine's pose with the same readings: the package's convention on a
calibrated machine, docs/calibration.md "On the calibrated machine"), with an ok flag per point. The same solve as
core.calibration.tool.calibrated_tool_inverse (per point, in Python, with the refusal's reasons), started from the
nominal closed form's pose of each point (or a neighbour's correction to it).

    batch = calibrated_tool_batch(model, tool, tips, axes, start, part)   # start: nominal q (n, 5), NaN: none
    batch.actuators[batch.ok], batch.q[batch.ok]
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..errors import InputShapeError
from ..kernels import calibrated_tool as kernel
from ..kernels import layout
from ..tool import Tool, Workpiece
from .model import CalibratedModel

#: What a point's code means (the refusal's reason where core.calibration.tool's per-point solve gives none).
REASONS = {
    layout.CTOOL_NO_START: "the nominal closed form has no pose for this tip and axis",
    layout.CTOOL_SINGULAR: "the tip and the axis do not determine the calibrated machine's pose here (the tool "
                           "constraints are singular)",
    layout.CTOOL_NO_CONVERGENCE: "the calibrated tool IK did not converge: out of reach?",
    layout.CTOOL_DOMAIN: "the calibrated machine holds this axis only beyond the pose domain (|alpha|, |beta|, "
                         "|lambda| < 90 deg)",
    layout.CTOOL_NO_NOMINAL: "the nominal machine has no upright pose for these calibrated readings",
}


@dataclass(frozen=True)
class CalibratedToolBatch:
    """The calibrated tool IK of n points (rows NaN where not ok)."""

    actuators: NDArray[np.float64]      # (n, 5) readings r1 r2 r3 alpha lambda of the calibrated machine
    q: NDArray[np.float64]              # (n, 5) the equivalent nominal pose
    tip: NDArray[np.float64]            # (n, 3) the tip reached, t + R tool.offset of the measured frame (base frame)
    axis: NDArray[np.float64]           # (n, 3) the axis reached, R tool.axis (base frame)
    passive: NDArray[np.float64]        # (n, 2) theta2, theta3
    iterations: NDArray[np.int64]       # (n,) Newton steps
    code: NDArray[np.int64]             # (n,) layout.CTOOL_* (REASONS)
    ok: NDArray[np.bool_]               # (n,) code == CTOOL_OK

    def reason(self, i: int) -> Optional[str]:
        """Why point i has no pose (None: it has one)."""
        return None if self.ok[i] else REASONS[int(self.code[i])]


def calibrated_tool_batch(model: CalibratedModel, tool: Tool, tips: ArrayLike, axes: ArrayLike,
                          start: ArrayLike, part: Workpiece | None = None) -> CalibratedToolBatch:
    """The calibrated tool IK (module docstring) of tips and unit axes (n, 3), in the part frame of `part` (or the
    base frame without), started from the nominal poses start (n, 5) (machining.joints.tool_inverse_batch's; a
    NaN row: no start, that point is not ok)."""
    p, n = np.asarray(tips, dtype=np.float64), np.asarray(axes, dtype=np.float64)
    q0 = np.ascontiguousarray(start, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or n.shape != p.shape or q0.shape != (len(p), 5):
        raise InputShapeError(f"tips and axes (n, 3) and start poses (n, 5) expected, got {p.shape}, {n.shape}, "
                              f"{q0.shape}")
    if part is not None:
        Rw = np.asarray(part.rotation)
        p, n = p @ Rw.T + np.asarray(part.position), n @ Rw.T
    d = np.concatenate([np.asarray(tool.offset, dtype=np.float64), np.asarray(tool.axis, dtype=np.float64)])
    out = np.empty((len(p), layout.CT_SIZE))
    kernel.tool_inverse_batch(model.geometry.packed, model.packed, d, np.ascontiguousarray(p),
                              np.ascontiguousarray(n), q0, out)
    code = out[:, layout.CT_CODE].astype(np.int64)
    f = layout.CT.fields
    return CalibratedToolBatch(actuators=f["ACT"].of(out), q=f["Q"].of(out), tip=f["TIP"].of(out),
                               axis=f["AXIS"].of(out), passive=f["THETA"].of(out),
                               iterations=out[:, layout.CT_ITERATIONS].astype(np.int64), code=code,
                               ok=code == layout.CTOOL_OK)


__all__ = ["CalibratedToolBatch", "REASONS", "calibrated_tool_batch"]
