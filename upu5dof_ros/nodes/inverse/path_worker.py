"""target/path and target/tool_path (nav_msgs/Path) for the inverse node: the waypoints planned time-optimally along
the spline through them (core.planning, docs/planning.md) in a worker process, so that streamed set-points are not
held up while it plans, and written as today's plans are (actuator/command and controller/joint_trajectory) at
plan.rate points per second. A target/path's poses are read like target/pose (Z-X-Y decomposition, constraint
policy; path_waypoints, in the node); a target/tool_path's tips and axes become waypoints in the worker (its job's
`targets`: nodes/inverse/tool_path.py).

The worker is a separate process (spawned on the first path): the planner's batch kernels are parallel, and
numba's default threading layer does not allow two threads to launch them at once; a process also keeps the
GIL out of the way of the 1 kHz stream. The worker runs at a lower CPU priority (WORKER_NICE) with one kernel thread,
so that on a small machine the node's stream keeps a core and preempts the planning.
"""
from __future__ import annotations

import multiprocessing
import os
import time
from concurrent.futures import Future, ProcessPoolExecutor
from dataclasses import dataclass
from typing import TYPE_CHECKING, Optional, Protocol, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

from ...config import CONTROLLER_FIELDS, Settings
from ...core.actuator_limits import ActuatorLimits
from ...core.clearance import ClearanceCheck, check_for
from ...core.errors import InputRejected, PathRefusedError, Upu5dofError
from ...core.geometry import Geometry, Limits
from ...core.mass import MassModel
from ...core.solve import PoseSolver
from ..common import messages as m
from ..common.cdr import JointTrajectoryWriter
from ..common.private_apis import worker_processes
from ..common.targets import PointRejected, solve_targets

#: The worker's CPU priority relative to the node (os.nice increment): planning is background work.
WORKER_NICE = 10

if TYPE_CHECKING:                                     # (the node does not import the planner: the worker does)
    from ...core.planning.plan import PlanSamples


def _worker_init() -> None:
    """In the worker: low priority, one thread for the parallel kernels (one core stays the node's)."""
    try:
        os.nice(WORKER_NICE)
    except OSError:
        pass
    from ...core.backend import set_kernel_threads
    set_kernel_threads(1)


class WaypointSource(Protocol):
    """Waypoints made in the worker (a target/tool_path's tips and axes): `waypoints()` gives q (k, 5) or raises
    InputRejected with the reason; `refusal(exc)` words the planner's refusal (its s) in the source's own terms."""

    def waypoints(self) -> NDArray[np.float64]: ...

    def refusal(self, exc: PathRefusedError) -> str: ...


@dataclass(frozen=True)
class PathJob:
    """What the worker needs to plan a path and write its outputs (plain values: they cross a process boundary)."""
    geometry: Geometry
    limits: Limits
    actuator_limits: ActuatorLimits
    mass: MassModel
    waypoints: NDArray[np.float64]
    wrench: NDArray[np.float64]
    rate: float
    stamp: Tuple[int, int]
    frame_id: str
    joint_names: Tuple[str, ...]
    controller_fields: Optional[Tuple[str, ...]]       # None: no controller/joint_trajectory wanted
    clearance: Optional[ClearanceCheck] = None          # limits.check_clearance on: the path's clearance is checked
    targets: Optional[WaypointSource] = None            # the waypoints are made in the worker (waypoints is empty)


@dataclass(frozen=True)
class PathResult:
    """A planned target/path as it comes back from the worker: `reason` is None when it was planned, else why it
    was refused. The outputs are serialised already (actuator/command, controller/joint_trajectory or None), so
    that the node only publishes bytes: writing 2 x 3000 points costs tens of ms, which would hold up the stream."""
    reason: Optional[str]
    duration: float = 0.0
    solve_s: float = 0.0
    points: int = 0
    end_q: Optional[NDArray[np.float64]] = None
    command: bytes = b""
    controller: Optional[bytes] = None


def plan_job(job: PathJob) -> PathResult:
    """The worker's job: the time-optimal plan along the waypoints (core.planning.plan_path) sampled at job.rate
    and written as the node's plan outputs, or the reason it is refused."""
    from ...core.planning.plan import plan_path
    t0 = time.perf_counter()
    source = job.targets
    try:
        waypoints = job.waypoints if source is None else source.waypoints()
        planned = plan_path(job.geometry, job.limits, job.actuator_limits, job.mass, waypoints, job.wrench,
                            clearance=job.clearance)
    except PathRefusedError as exc:
        return PathResult(reason=str(exc) if source is None else source.refusal(exc))
    except (InputRejected, Upu5dofError) as exc:
        return PathResult(reason=str(exc))
    samples = planned.sample(job.rate)
    command, controller, points = plan_outputs(job, samples)
    return PathResult(None, planned.duration, time.perf_counter() - t0, points, samples.q[-1], command, controller)


#: A first waypoint this close (rad, m in every q) to the latest commanded set-point is that set-point.
SAME_START = 1e-9


def check_pose_count(settings: Settings, n: int, what: str) -> None:
    """InputRejected when a `what` ("path", "tool path") of n poses has none or more than max_trajectory_points."""
    if not n:
        raise m.InputRejected(f"{what} has no poses")
    if n > settings.max_trajectory_points:
        raise m.InputRejected(f"{what} has {n} poses, more than max_trajectory_points = "
                              f"{settings.max_trajectory_points}")


def after_start(q: NDArray[np.float64], start: Optional[NDArray[np.float64]], what: str
                ) -> Tuple[NDArray[np.float64], int]:
    """(waypoints, the number put before pose 0): `start` (the latest commanded set-point) first when there is one
    and it is not the first pose already; InputRejected when that leaves no motion."""
    offset = 0
    if start is not None and np.abs(q[0] - start).max() > SAME_START:
        q, offset = np.vstack([start, q]), 1
    if len(q) < 2:
        raise m.InputRejected(f"{what}: one pose at the current set-point is no motion (give two poses, or a "
                              "target/pose)")
    return q, offset


def path_waypoints(settings: Settings, solver: PoseSolver, msg, start: Optional[NDArray[np.float64]]
                   ) -> NDArray[np.float64]:
    """The waypoints q (k, 5) of a nav_msgs/Path: each pose checked and decomposed as target/pose is (frames,
    finite values, unit quaternions, the constraint policy, the limits), after `start` (the latest commanded set-point)
    when there is one and it is not the first pose already. InputRejected with the pose and the reason."""
    m.check_frame(msg.header.frame_id, settings.base_frame, "path")
    poses = msg.poses
    check_pose_count(settings, len(poses), "path")
    pos, quat = np.empty((len(poses), 3)), np.empty((len(poses), 4))
    for i, ps in enumerate(poses):
        try:
            m.check_frame(ps.header.frame_id, settings.base_frame, "pose")
            p, o = ps.pose.position, ps.pose.orientation
            pos[i] = m.finite((p.x, p.y, p.z), "position")
            quat[i] = m.unit_quaternion(o.x, o.y, o.z, o.w, "orientation")
        except m.InputRejected as exc:
            raise m.InputRejected(f"path pose {i}: {exc}") from None
    nan = np.full((len(poses), 6), np.nan)
    try:
        batch = solve_targets(settings, solver, pos, quat, nan, nan, None, 0)
    except PointRejected as exc:
        raise m.InputRejected(f"path pose {exc.index}: {exc.reason}") from None
    q = np.array([batch.solution(i).q for i in range(len(batch))])
    return after_start(q, start, "path")[0]


class PathPlanner:
    """The inverse node's target/path: one plan at a time in a worker process; `poll()` returns the finished
    result once."""

    def __init__(self) -> None:
        self._pool: Optional[ProcessPoolExecutor] = None
        self.future: Optional[Future] = None

    @property
    def busy(self) -> bool:
        return self.future is not None

    def start(self, settings: Settings, waypoints: NDArray[np.float64], wrench: Optional[Sequence[float]],
              stamp: Tuple[int, int], controller: bool, targets: Optional[WaypointSource] = None) -> None:
        """Plan this path (a newer one replaces one in progress: its result is dropped); `controller`: write
        controller/joint_trajectory too; `targets`: the waypoints are made in the worker."""
        fresh = self._pool is None
        if fresh:
            self._pool = ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                                             initializer=_worker_init)
        if self.future is not None:
            self.future.cancel()
        W = np.zeros(6) if wrench is None else np.asarray(wrench, dtype=float)
        job = PathJob(settings.geometry, settings.limits, settings.actuator_limits, settings.mass, waypoints, W,
                      settings.plan_rate, stamp, settings.base_frame, tuple(settings.joint_names),
                      tuple(settings.controller_fields) if controller else None, check_for(settings), targets)
        self.future = self._pool.submit(plan_job, job)
        if fresh:                      # lower the worker's priority now, before its imports (the initializer: after)
            for proc in worker_processes(self._pool):
                try:
                    os.setpriority(os.PRIO_PROCESS, proc.pid, WORKER_NICE)
                except (OSError, AttributeError):
                    pass

    def poll(self) -> Optional[PathResult]:
        """The result of the plan in progress when it is done (then forgotten), else None."""
        if self.future is None or not self.future.done():
            return None
        future, self.future = self.future, None
        if future.cancelled():
            return None
        exc = future.exception()
        if exc is not None:
            return PathResult(reason=f"planner failed: {type(exc).__name__}: {exc}")
        return future.result()

    def cancel(self) -> None:
        """Forget the plan in progress (its result is dropped)."""
        if self.future is not None:
            self.future.cancel()
            self.future = None

    def close(self) -> None:
        """Stop the worker process (a plan in progress is abandoned)."""
        if self._pool is not None:
            for proc in worker_processes(self._pool):
                proc.terminate()
                proc.join(2.0)
            # then join the executor's own thread, so that its exit hook finds nothing to wake (it wrote to a
            # closed pipe at interpreter exit: "Exception ignored ... Bad file descriptor")
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def plan_outputs(job: PathJob, smp: "PlanSamples") -> Tuple[bytes, Optional[bytes], int]:
    """(actuator/command bytes, controller/joint_trajectory bytes or None, points) of a planned path: every sample
    after t = 0 (the start is where the drives are), with its time_from_start, stamped with the path's stamp."""
    keep = smp.t > 0.0
    values = (smp.actuators[keep], smp.velocity[keep], smp.acceleration[keep], smp.effort[keep, :5])
    ns = np.round(smp.t[keep] * 1e9).astype(np.int64)
    times = [(int(x // 1_000_000_000), int(x % 1_000_000_000)) for x in ns]
    command = JointTrajectoryWriter(job.stamp, job.frame_id, job.joint_names, len(times), CONTROLLER_FIELDS)
    command.points(values, times)
    out = None
    if job.controller_fields is not None:
        writer = JointTrajectoryWriter(job.stamp, job.frame_id, job.joint_names, len(times), job.controller_fields)
        writer.points(values, times)
        out = writer.bytes()
    return command.bytes(), out, len(times)
