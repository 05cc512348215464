"""The tool frame (for machining): a full frame at the tool tip, its z axis the tool axis, and the tool's pose in the
part frame. SI units; quaternions xyzw.

In the platform frame {m} the tool frame has its origin at the tip d = tool.offset and its z axis along the unit
tool axis a = tool.axis (from the tip toward the spindle). Its x axis is the platform's x projected perpendicular to
a, x = (e_x - (e_x . a) a) / |...| (the platform's y instead when a is within TOOL_X_FALLBACK of e_x), and y = z x x.
With the default a = (0, 0, -1) it is the platform frame turned half a turn about its x axis, so at the upright
pose it is aligned with the default part frame.

For a platform pose (o, R) in the base frame the tip is p = o + R d and the axis n = R a (core.tool_kinematics); in
the part frame (position t_wp, rotation R_wp in the base frame) p_part = R_wp^T (p - t_wp), n_part = R_wp^T n.
"""
from __future__ import annotations

from typing import Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .rotations import matrix_from_quaternion, quaternion_from_matrix
from .tool import Tool, Workpiece

#: |e_x . a| above which the platform's x axis is too close to the tool axis to give the tool frame's x (1 - 1e-6).
TOOL_X_FALLBACK = 1.0 - 1e-6


def tool_rotation(tool: Tool) -> NDArray[np.float64]:
    """The tool frame's axes (3, 3; columns x, y, z) in the platform frame: z = tool.axis, x = the platform's x
    projected perpendicular to it (the platform's y where that is degenerate), y = z x x."""
    z = np.asarray(tool.axis, dtype=float)
    z = z / np.linalg.norm(z)
    ref = np.array([0.0, 1.0, 0.0]) if abs(z[0]) > TOOL_X_FALLBACK else np.array([1.0, 0.0, 0.0])
    x = ref - (ref @ z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def tool_transform(tool: Tool) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """platform_frame -> tool frame: (translation = tool.offset (3,), unit quaternion xyzw (4,))."""
    return np.asarray(tool.offset, dtype=float), quaternion_from_matrix(tool_rotation(tool))


def tool_in_part(tool: Tool, part: Workpiece, position: ArrayLike, quaternion: ArrayLike
                 ) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The tool frame in the part frame for the platform pose (position of o (3,), quaternion xyzw (4,), base frame):
    (the tip (3,), the tool frame's unit quaternion xyzw (4,)); its z axis is the tool axis."""
    R = matrix_from_quaternion(np.asarray(quaternion, dtype=float))
    Rwt = np.asarray(part.rotation).T
    tip = R @ np.asarray(tool.offset, dtype=float) + np.asarray(position, dtype=float)
    return Rwt @ (tip - np.asarray(part.position)), quaternion_from_matrix(Rwt @ R @ tool_rotation(tool))


__all__ = ["TOOL_X_FALLBACK", "tool_rotation", "tool_transform", "tool_in_part"]
