"""A target/trajectory (MultiDOFJointTrajectory, as serialised bytes) solved a chunk at a time: each chunk is read
from the bytes (nodes.common.cdr), checked, solved in one batch kernel call and written to the output bytes, so that the
node serves streamed set-points between chunks and never converts 10 000 points to Python messages. Each chunk's
poses are checked against limits.min_clearance in one batch call (a one-point plan, a streamed set-point, in one
single-pose call)."""
from __future__ import annotations

import time
from typing import List, Optional, Sequence

import numpy as np

from ...config import CONTROLLER_FIELDS, Settings
from ...core.rotations import is_unit
from ...core.solve import PoseSolver
from ...core.solution import InverseSolution
from ..common import messages as m
from ..common.cdr import CdrError, JointTrajectoryWriter, MultiDofPlanReader, PlanChunk
from .clearance_guard import ClearanceGuard, batch_q
from ..common.targets import check_magnitude, magnitude, magnitude_bound, solve_targets

#: Points solved per executor turn: about 1.5 ms of work here (benchmarks/bench_plan.py), which bounds what a
#: streamed set-point waits behind a plan.
PLAN_CHUNK = 100
#: A plan's notes (projections) reported in diagnostics: the first few, not one per point.
MAX_PLAN_NOTES = 10


def _unreadable_as_rejection(fn, *args):
    try:
        return fn(*args)
    except CdrError as exc:
        raise m.InputRejected(f"unreadable message: {exc}") from None


class PlanJob:
    """One plan in progress: `step()` solves the next chunk; when `done`, `command` (every field, for
    actuator/command) and `controller` (controller.fields, for controller/joint_trajectory; None if not wanted)
    hold the serialised JointTrajectory outputs."""

    def __init__(self, data: bytes, settings: Settings, wrench: Optional[Sequence[float]], notes: List[str],
                 controller: bool) -> None:
        self.reader = _unreadable_as_rejection(MultiDofPlanReader, data)
        self.wrench, self.notes = wrench, notes
        m.check_frame(self.reader.frame_id, settings.base_frame, "trajectory")
        n = self.reader.count
        if not n:
            raise m.InputRejected("trajectory has no points")
        if n > settings.max_trajectory_points:
            raise m.InputRejected(f"trajectory has {n} points, more than max_trajectory_points = "
                                  f"{settings.max_trajectory_points}")
        stamp, names = self.reader.stamp, settings.joint_names
        self.command = JointTrajectoryWriter(stamp, settings.base_frame, names, n, CONTROLLER_FIELDS)
        self.controller = JointTrajectoryWriter(stamp, settings.base_frame, names, n,
                                                settings.controller_fields) if controller else None
        self.last: Optional[InverseSolution] = None
        self.last_time = -np.inf
        self.compute_s = 0.0
        self.clearance: Optional[float] = None             # a one-point plan: its pose's clearance (m)

    @property
    def count(self) -> int:
        return self.reader.count

    @property
    def done(self) -> bool:
        return self.reader.read >= self.reader.count

    def step(self, settings: Settings, solver: PoseSolver, guard: Optional[ClearanceGuard] = None,
             chunk: int = PLAN_CHUNK) -> bool:
        """Solve the next `chunk` points and check their clearance with `guard` (InputRejected "point k: reason"
        for the first bad one); True when done."""
        t0 = time.perf_counter()
        first = self.reader.read
        c = _unreadable_as_rejection(self.reader.points, chunk)
        self._check(settings, first, c)
        c.twist[~c.has_twist], c.accel[~c.has_accel] = np.nan, np.nan        # solve_batch's "not given"
        batch = solve_targets(settings, solver, c.position, c.quaternion, c.twist, c.accel, self.wrench, first)
        if guard is not None and self.count == 1:           # a streamed set-point: the single-pose call
            try:
                self.clearance = guard.pose(batch_q(batch)[0])
            except m.InputRejected as exc:
                raise m.InputRejected(f"point {first}: {exc}") from None
        elif guard is not None:
            guard.points(batch_q(batch), first)
        if len(self.notes) < MAX_PLAN_NOTES:
            self.notes.extend(batch.notes[:MAX_PLAN_NOTES])
        values = (batch.actuators, batch.velocity, batch.acceleration, batch.efforts[:, :5])
        self.command.points(values, c.stamps)
        if self.controller is not None:
            self.controller.points(values, c.stamps)
        self.last = batch.solution(len(batch) - 1)
        self.last_time = c.times[-1]
        self.compute_s += time.perf_counter() - t0
        return self.done

    def _check(self, settings: Settings, first: int, c: PlanChunk) -> None:
        """Each point as the single-target path checks it (the first bad one gives that path's reason); the
        quaternions normalised in place."""
        def fail(i: int, reason: str):
            raise m.InputRejected(f"point {first + i}: {reason}")
        pos, quat = c.position, c.quaternion
        if not c.has_transform.all():
            fail(int(np.argmin(c.has_transform)), "no transform")
        norms = np.hypot.reduce(quat, axis=1)
        bad = ~(np.isfinite(pos).all(axis=1) & is_unit(norms))
        if bad.any():
            i = int(np.argmax(bad))
            try:
                m.finite(pos[i], "transform position")
                m.unit_quaternion(*quat[i], "transform orientation")
            except m.InputRejected as exc:
                fail(i, str(exc))
        quat /= norms[:, None]
        for rows, given, kind, what in ((c.twist, c.has_twist, "twist", "velocity"),
                                        (c.accel, c.has_accel, "accel", "acceleration")):
            size = magnitude(kind, np.hypot.reduce(rows[:, :3], axis=1), np.hypot.reduce(rows[:, 3:], axis=1),
                             settings.geometry.e)          # hypot: no overflow warning for huge finite values
            bad = given & ~(size <= magnitude_bound(settings, kind))             # NaN/Inf and too large
            if bad.any():
                i = int(np.argmax(bad))
                try:
                    m.finite(rows[i], what)
                    check_magnitude(settings, kind, rows[i], what)
                except m.InputRejected as exc:
                    fail(i, str(exc))
        m.check_times(np.concatenate([[self.last_time], c.times]) if first else c.times, "trajectory",
                      first - 1 if first else 0)
