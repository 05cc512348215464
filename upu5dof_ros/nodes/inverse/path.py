"""target/path (nav_msgs/Path), and what both planned inputs share (target/path, target/tool_path): one path at a
time is planned in the worker process (nodes/inverse/path_worker.py: node.paths), a newer one of either replacing one
still being
planned; a timer collects the result and commands it as a plan, or reports its refusal under the input's topic."""
from __future__ import annotations

from typing import List, Optional, Tuple

import numpy as np
from nav_msgs.msg import Path
from numpy.typing import NDArray

from ...core.errors import InputRejected
from ..common import qos
from .path_worker import WaypointSource, path_waypoints

TOPIC = "target/path"
#: Period (s) of the timer that collects a path planned in the worker process.
PATH_POLL_PERIOD = 0.01


class PlannedPaths:
    """The path being planned: the input it came from (`topic`), its wrench's flags and notes, the poll timer."""

    def __init__(self, node) -> None:
        self.node = node
        self.topic = TOPIC
        self.flags: List[str] = []
        self.notes: Tuple[str, ...] = ()
        self.timer = node.create_timer(PATH_POLL_PERIOD, lambda: node.guarded(self.topic, self._collect))
        self.timer.cancel()

    def replacing(self, topic: str) -> None:
        """A new path arrived on `topic`: the one still being planned (if any) is reported as replaced."""
        if self.node.paths.busy:
            newer = "one" if topic == self.topic else topic
            self.node.reject(f"{self.topic}: a path still being planned was replaced by a newer {newer}")

    def start(self, topic: str, waypoints: NDArray[np.float64], stamp, targets: Optional[WaypointSource] = None
              ) -> None:
        """Plan `waypoints` (or the worker's `targets`) with the latest wrench; `stamp` the path's header stamp."""
        node = self.node
        motion = node.motion.now()
        self.flags, self.notes = motion.of("wrench")
        # controller/joint_trajectory is always written (in the worker) and sent if wanted when the plan is done: a
        # controller that subscribes while the path is planned gets it (deciding here lost it: a demo's flake)
        node.paths.start(node.settings, waypoints, motion.wrench, (stamp.sec, stamp.nanosec), controller=True,
                         targets=targets)
        self.topic = topic
        if self.timer.is_canceled():
            self.timer.reset()

    def _collect(self) -> None:
        node = self.node
        result = node.paths.poll()
        if not node.paths.busy:
            self.timer.cancel()
        if result is None:
            return
        if result.reason is not None:
            raise InputRejected(result.reason)
        node.commander.plan(result.command, result.controller, result.end_q)
        node.status.accept(result.solve_s, self.flags,
                           {"path_duration_s": result.duration, "path_points": result.points}, self.notes)

    def cancel(self) -> None:
        """Forget the path being planned (its result is dropped)."""
        self.node.paths.cancel()
        self.timer.cancel()


class PathInput:
    """target/path: the poses read as target/pose reads them (nodes.inverse.path_worker.path_waypoints), after the
    latest commanded
    set-point, then planned in the worker."""

    def __init__(self, node, planned: PlannedPaths) -> None:
        self.node, self.planned = node, planned
        node.subscribe(Path, TOPIC, self._on_path, qos.PLAN_IN)

    def _on_path(self, msg: Path) -> None:
        node = self.node
        node.stop.admit(TOPIC, False)
        self.planned.replacing(TOPIC)
        waypoints = path_waypoints(node.settings, node.solver, msg, node.commander.last_q)
        self.planned.start(TOPIC, waypoints, msg.header.stamp)


__all__ = ["PATH_POLL_PERIOD", "PathInput", "PlannedPaths"]
