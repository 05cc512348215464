"""target/tool_path (nav_msgs/Path): each pose's position is a tool tip and its z axis the tool axis (from the tip
toward the spindle), in its frame_id: the part frame `workpiece` (description.prefix in front, as on tool/pose; the
frame of workpiece.position and workpiece.orientation) or base_frame; a pose's empty frame_id is the path's, an empty
path frame_id base_frame. The rotation about the tool axis is free (a 5-axis head): only the axis is used.

In the node (`tool_targets`, on the executor thread): the frames, finite values and unit quaternions are checked
(messages.finite, messages.unit_quaternion: "tool path pose k: <reason>") and the tips and axes turned into the base
frame. In the worker process (`ToolTargets.waypoints`, the PathJob's `targets`): each tip and axis becomes a pose by
the closed-form tool IK (core.tool_kinematics.tool_inverse, tool.*), or on a calibrated machine by its tool IK
(core.calibration.tool: the measured frame whose tip lands on the tip); each pose is then solved and checked as a
target/path pose is (the stroke, angle and condition limits; on a calibrated machine through its IK, at the
equivalent nominal pose) and checked for limits.min_clearance, and the waypoints are planned as a target/path's are
(the same planner, after the latest commanded set-point, the spline between the poses checked for clearance too).
Every refusal names the pose index.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from nav_msgs.msg import Path
from numpy.typing import NDArray

from ...config import Settings
from ...core.clearance import check_for
from ...core.constants import QUATERNION_NORM_TOLERANCE
from ...core.errors import InputRejected, PathRefusedError, Upu5dofError
from ...core.pose import matrix_from_quaternion, q_to_position_quaternion, validate_q
from ...core.calibration.tool import calibrated_tool_inverse
from ...core.tool_kinematics import tool_inverse
from ..common import messages as m
from ..common import qos
from .clearance_guard import batch_q
from ..common.targets import PointRejected, solve_targets, solver_for
from ..common.tool_outputs import WORKPIECE_FRAME
from .path import PlannedPaths
from .path_worker import after_start, check_pose_count

TOPIC = "target/tool_path"
def part_frame(settings: Settings) -> str:
    """The part frame's name, as tool/pose and /tf_static name it."""
    return settings.description_prefix + WORKPIECE_FRAME


def tool_targets(settings: Settings, msg: Path, start: Optional[NDArray[np.float64]]) -> "ToolTargets":
    """The checked tips and unit axes (base frame) of a tool path, for the worker; InputRejected with the reason."""
    base, part = settings.base_frame, part_frame(settings)
    frame = msg.header.frame_id or base
    expected = f"expected '{part}' or '{base}' (no tf lookups are done)"
    if frame not in (base, part):
        raise InputRejected(f"tool path is in frame '{frame}', {expected}")
    poses = msg.poses
    check_pose_count(settings, len(poses), "tool path")
    raw, in_part = np.empty((len(poses), 7)), np.empty(len(poses), dtype=bool)
    for i, ps in enumerate(poses):
        f = ps.header.frame_id or frame
        if f not in (base, part):
            raise InputRejected(f"tool path pose {i}: pose is in frame '{f}', {expected}")
        p, o = ps.pose.position, ps.pose.orientation
        raw[i] = (p.x, p.y, p.z, o.x, o.y, o.z, o.w)
        in_part[i] = f != base
    pos, quat = raw[:, :3], raw[:, 3:]
    norms = np.hypot.reduce(quat, axis=1)              # (hypot: no overflow warning for huge finite values)
    bad = ~(np.isfinite(raw).all(axis=1) & (np.abs(norms - 1.0) <= QUATERNION_NORM_TOLERANCE))
    if bad.any():
        i = int(np.argmax(bad))
        try:
            m.finite(pos[i], "position")
            m.unit_quaternion(*quat[i], "orientation")
        except InputRejected as exc:
            raise InputRejected(f"tool path pose {i}: {exc}") from None
    axes = matrix_from_quaternion(quat / norms[:, None])[:, :, 2]
    wp = settings.bodies.workpiece
    Rw, tw = np.asarray(wp.rotation), np.asarray(wp.position)
    tips = np.where(in_part[:, None], pos @ Rw.T + tw, pos)
    axes = np.where(in_part[:, None], axes @ Rw.T, axes)
    return ToolTargets(settings, tips, axes, None if start is None else np.array(start, dtype=float))


def tool_poses(settings: Settings, tips: NDArray[np.float64], axes: NDArray[np.float64]
               ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(positions (n, 3), quaternions (n, 4)) of the platform frame for tool tips and unit axes (n, 3) in the base
    frame: the nominal closed form (core.tool_kinematics.tool_inverse) on the nominal machine, the calibrated
    machine's tool IK (core.calibration.tool) on a calibrated one (its measured frame, whose tip lands on the tip);
    InputRejected "tool path pose k: unreachable: reason" for the first that has no pose, or for two equal ones."""
    geom, tool, model = settings.geometry, settings.bodies.tool, settings.calibration
    key = np.empty((len(tips), 5 if model is None else 7))
    for i in range(len(tips)):
        try:                                          # ToolPoseError: the axis cannot be held, alpha undetermined
            if model is None:
                key[i] = validate_q(tool_inverse(geom, tool, tips[i], axes[i]))
            else:
                sol = calibrated_tool_inverse(model, tool, tips[i], axes[i])
                key[i, :3], key[i, 3:] = sol.position, sol.quaternion
        except Upu5dofError as exc:
            raise InputRejected(f"tool path pose {i}: unreachable: {exc}") from None
    same = np.flatnonzero(np.all(key[1:] == key[:-1], axis=1))
    if len(same):
        k = int(same[0])
        raise InputRejected(f"tool path poses {k} and {k + 1} are the same tool pose (tip and axis): a path must "
                            "move from each pose to the next")
    if model is None:
        return q_to_position_quaternion(geom, key)
    return key[:, :3], key[:, 3:]


def tool_waypoints(settings: Settings, tips: NDArray[np.float64], axes: NDArray[np.float64]) -> NDArray[np.float64]:
    """q (n, 5) of tool tips and unit axes (n, 3) in the base frame (tool_poses), each checked as a target/path pose
    is, and for limits.min_clearance; InputRejected "tool path pose k: reason" for the first that is refused. On a
    calibrated machine q is each pose's equivalent nominal pose (the planner's waypoints, as target/path's)."""
    position, quat = tool_poses(settings, tips, axes)
    nan = np.full((len(position), 6), np.nan)
    try:                                              # the limits, as target/path's poses (and the calibrated IK)
        q = np.array(batch_q(solve_targets(settings, solver_for(settings), position, quat, nan, nan, None, 0)))
    except PointRejected as exc:
        raise InputRejected(f"tool path pose {exc.index}: {exc.reason}") from None
    check = check_for(settings)
    hit = None if check is None else check.first_below(q)
    if hit is not None:
        raise InputRejected(f"tool path pose {hit[0]}: {check.reason(hit[1])}")
    return q


@dataclass
class ToolTargets:
    """A tool path's tips and unit axes (n, 3) in the base frame, the settings they are solved with and the latest
    commanded set-point's q (None: the path starts at its first pose). A nodes.inverse.path_worker.WaypointSource."""

    settings: Settings
    tips: NDArray[np.float64]
    axes: NDArray[np.float64]
    start: Optional[NDArray[np.float64]]
    offset: int = 0                                   # waypoints before pose 0 (1: the start), set by waypoints()

    def waypoints(self) -> NDArray[np.float64]:
        """The planner's waypoints: the start when it is not the first pose already, then the poses' q."""
        q, self.offset = after_start(tool_waypoints(self.settings, self.tips, self.axes), self.start, "tool path")
        return q

    def refusal(self, exc: PathRefusedError) -> str:
        """The planner's refusal with the tool path's poses where it happens (its s counts waypoints)."""
        if exc.s is None:
            return f"tool path: {exc}"
        k = exc.s - self.offset                       # the poses are at k = 0, 1, ...; the start at k = -1
        near = int(round(k))
        if abs(k - near) <= 1e-9:
            return f"tool path {'at the current set-point' if near < 0 else f'pose {near}'}: {exc}"
        if k < 0.0:
            return f"tool path between the current set-point and pose 0: {exc}"
        return f"tool path between poses {int(k)} and {int(k) + 1}: {exc}"


class ToolPathInput:
    """target/tool_path: read and checked here, made into waypoints and planned in the worker
    (nodes.inverse.path_worker)."""

    def __init__(self, node, planned: PlannedPaths) -> None:
        self.node, self.planned = node, planned
        node.subscribe(Path, TOPIC, self._on_tool_path, qos.PLAN_IN)

    def _on_tool_path(self, msg: Path) -> None:
        node = self.node
        node.stop.admit(TOPIC, False)
        self.planned.replacing(TOPIC)
        targets = tool_targets(node.settings, msg, node.commander.last_q)
        self.planned.start(TOPIC, np.empty((0, 5)), msg.header.stamp, targets)


__all__ = ["TOPIC", "ToolPathInput", "ToolTargets", "part_frame", "tool_poses", "tool_targets", "tool_waypoints"]
