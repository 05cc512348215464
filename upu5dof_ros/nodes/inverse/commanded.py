"""What the inverse node last commanded, for a stop to brake from (nodes.inverse.stop): the latest two messages
published on
actuator/command (a streamed set-point or a plan, as the bytes that went out), read only when a stop needs the state
they command at that moment. Recording costs two assignments per message; no rclpy here.

The commanded state at a time t:
- a streamed set-point is reached controller.time_from_start after it was sent (docs/nodes.md "Driving ros2_control
  controllers"): until then the drives are in its state (positions, rates, accelerations); later they rest at its
  positions. A set-point without rates (a pose-only stream commands velocity 0 while its positions move) gets the
  rate of its positions: the difference to the previous set-point over their stamps' interval, when that is positive
  and the two arrived within controller.time_from_start of each other;
- a plan (a multi-point target/trajectory, a target/path) is the controller's from its start (its header stamp, or
  its publication when the stamp is 0): the state is its samples' interpolated at t, at rest at its last point
  after its end (and at its first point before its start).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np
from numpy.typing import NDArray

from ..common.cdr import CdrError, CdrReader

#: A JointTrajectoryPoint with 5 positions, velocities, accelerations and efforts that starts 8-aligned in CDR.
_POINT = np.dtype([("n1", "<u4"), ("x1", "<u4"), ("positions", "<f8", 5), ("n2", "<u4"), ("x2", "<u4"),
                   ("velocities", "<f8", 5), ("n3", "<u4"), ("x3", "<u4"), ("accelerations", "<f8", 5),
                   ("n4", "<u4"), ("x4", "<u4"), ("effort", "<f8", 5), ("sec", "<i4"), ("nanosec", "<u4")])


@dataclass(frozen=True)
class PlanSamples:
    """A JointTrajectory's points as arrays: times (k,) = time_from_start (s), then (k, 5) each."""

    stamp: Tuple[int, int]
    times: NDArray[np.float64]
    position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    acceleration: NDArray[np.float64]
    effort: NDArray[np.float64]


def read_plan_samples(data: bytes) -> PlanSamples:
    """The points of a serialised JointTrajectory whose points all carry 5 positions, velocities, accelerations and
    efforts (actuator/command, as nodes.common.cdr.JointTrajectoryWriter writes it): the first point read field by
    field,
    the others (8-aligned, 200 bytes each) as one numpy view. CdrError for anything else."""
    r = CdrReader(data)
    stamp = r.stamp()
    r.string()
    for _ in range(r.u32()):
        r.string()
    n = r.u32()
    if n == 0:
        raise CdrError("the plan has no points")
    first = []
    for _ in range(4):
        if r.u32() != 5:
            raise CdrError("a plan point without 5 positions, velocities, accelerations and efforts")
        first.append(r.doubles(5))
    sec, nanosec = r.stamp()
    rows = np.frombuffer(data, dtype=_POINT, count=n - 1, offset=r.pos) if n > 1 else np.zeros(0, _POINT)
    if (r.pos - 4) % 8 or not all(np.all(rows[f"n{i}"] == 5) for i in range(1, 5)):
        raise CdrError("a plan point without 5 positions, velocities, accelerations and efforts")
    times = np.concatenate([[sec + nanosec * 1e-9], rows["sec"] + rows["nanosec"] * 1e-9])
    fields = [np.vstack([f[None], rows[name]]) for f, name in zip(first, ("positions", "velocities",
                                                                          "accelerations", "effort"))]
    return PlanSamples(stamp, times, *fields)


def plan_state(samples: PlanSamples, elapsed: float) -> Tuple[NDArray[np.float64], ...]:
    """(position, velocity, acceleration, effort) of a plan `elapsed` s after its start: linear between its
    samples, its first sample before its first time, at rest at its last point after its end."""
    t = samples.times
    if elapsed >= t[-1]:
        return samples.position[-1].copy(), np.zeros(5), np.zeros(5), samples.effort[-1].copy()
    k = int(np.searchsorted(t, elapsed, side="right"))
    if k == 0:
        return (samples.position[0].copy(), samples.velocity[0].copy(), samples.acceleration[0].copy(),
                samples.effort[0].copy())
    w = (elapsed - t[k - 1]) / (t[k] - t[k - 1])
    return tuple((1.0 - w) * x[k - 1] + w * x[k] for x in (samples.position, samples.velocity,
                                                            samples.acceleration, samples.effort))


class CommandedState:
    """The latest two messages on actuator/command: `record(data, now)` per message (its bytes and when it went
    out); `state(now, reach, ros_offset)` what they command the drives to be doing at `now`."""

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        self._last: Optional[Tuple[bytes, float]] = None
        self._previous: Optional[Tuple[bytes, float]] = None

    def record(self, data, now: float) -> None:
        if type(data) is bytes:                           # (every command the node publishes is bytes)
            self._previous, self._last = self._last, (data, now)

    def state(self, now: float, reach: float, ros_offset: float, estimate: bool = True
              ) -> Optional[Tuple[Tuple[NDArray[np.float64], ...], str]]:
        """((position, velocity, acceleration, effort), where from) at `now` (the node's now_s), or None when nothing
        was commanded. `reach`: controller.time_from_start (s), after which a streamed set-point counts as reached;
        `ros_offset`: the node's ROS time minus now_s (a plan's stamp is ROS time); `estimate`: set-points without
        rates may be rate-less (false with the online filter, whose zero rates are true ones)."""
        if self._last is None:
            return None
        data, received = self._last
        samples = read_plan_samples(data)                # (our own bytes: a CdrError is an internal error)
        sec, nanosec = samples.stamp
        if len(samples.times) > 1:                       # a plan, on the controller from its start
            start = received if sec == 0 and nanosec == 0 else sec + nanosec * 1e-9 - ros_offset
            t = now - start
            where = (f"the plan at {t:.3f} s of {samples.times[-1]:.3f} s" if 0.0 <= t < samples.times[-1] else
                     "the plan's first point (not started)" if t < 0.0 else "the plan's end, at rest")
            return plan_state(samples, t), where
        p, v, a, effort = (x[0].copy() for x in (samples.position, samples.velocity, samples.acceleration,
                                                  samples.effort))
        age = now - received
        if not 0.0 <= age <= reach:
            return (p, np.zeros(5), np.zeros(5), effort), f"at rest at the last set-point ({age:.3g} s old)"
        if estimate and not np.any(v) and self._previous is not None:
            before = read_plan_samples(self._previous[0])
            dt = (sec - before.stamp[0]) + (nanosec - before.stamp[1]) * 1e-9
            if len(before.times) == 1 and dt > 0.0 and 0.0 <= received - self._previous[1] <= reach:
                v = (p - before.position[0]) / dt
                return (p, v, np.zeros(5), effort), "the last set-point, moving as its positions did (stamps)"
        return (p, v, a, effort), "the last set-point"
