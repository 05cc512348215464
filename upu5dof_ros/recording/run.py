"""A recorded run read into arrays (no matplotlib, no rclpy): what `upu5dof plot` draws, in a form tests can check.

Times are the messages' header stamps (every output carries the stamp of the input that produced it, so a target,
its command and its FK pose share one), in seconds from the first; a message stamped 0 uses its receive time. A
JointTrajectory's points are at stamp + time_from_start; a trajectory of several points (a plan) replaces the
commanded samples from its start on, as a trajectory controller does.

- commanded actuators: actuator/command (trajectory_msgs/JointTrajectory), else actuator/setpoint (JointState):
  positions (m, rad) and efforts;
- measured actuators: joint_states (sensor_msgs/JointState from the simulator or the machine: position, effort);
- `actuator_data()`: both per actuator, the following error (commanded - measured position, the commanded
  interpolated linearly to the measured stamps within its span) and the efforts in kN (legs) and kN m (alpha,
  lambda).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence, Tuple

import numpy as np
from numpy.typing import NDArray

from ..config import Settings
from .bag import open_bag

COMMAND, SETPOINT, MEASURED = "/actuator/command", "/actuator/setpoint", "/joint_states"
FK_POSE, TARGET_POSE, TARGET_TRAJECTORY, DIAGNOSTICS = "/platform/pose", "/target/pose", "/target/trajectory", \
    "/diagnostics"
USED = (COMMAND, SETPOINT, MEASURED, FK_POSE, TARGET_POSE, TARGET_TRAJECTORY, DIAGNOSTICS)
#: Units of the five actuators' positions, of their efforts as plotted (kN, kN m), and the factor from N, N m.
POSITION_UNITS = ("m", "m", "m", "rad", "rad")
EFFORT_UNITS = ("kN", "kN", "kN", "kN m", "kN m")
KILO = 1e-3


def _ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


@dataclass
class Series:
    """Samples of one quantity: times (ns) and rows of values."""

    t: List[int] = field(default_factory=list)
    v: List[Sequence[float]] = field(default_factory=list)

    def add(self, t: int, v: Sequence[float]) -> None:
        self.t.append(t)
        self.v.append(v)

    def cut_from(self, t: int) -> None:
        """Drop the samples at t and later (a new plan replaces them)."""
        keep = [k for k, tk in enumerate(self.t) if tk < t]
        if len(keep) < len(self.t):
            self.t, self.v = [self.t[k] for k in keep], [self.v[k] for k in keep]

    def arrays(self, t0: int) -> Tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(times in s from t0, values) in time order (stable: samples of equal time keep their order)."""
        if not self.t:
            return np.zeros(0), np.zeros((0, 0))
        order = np.argsort(np.asarray(self.t, dtype=np.int64), kind="stable")
        t = (np.asarray(self.t, dtype=np.int64)[order] - t0) * 1e-9
        return t, np.asarray(self.v, dtype=float)[order]

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class Run:
    """What the figures need, read from a bag."""

    positions: Series = field(default_factory=Series)       # commanded actuator positions (5 per sample)
    efforts: Series = field(default_factory=Series)         # commanded efforts (N, N m)
    command_topic: str = ""
    measured_positions: Series = field(default_factory=Series)
    measured_efforts: Series = field(default_factory=Series)
    fk: Series = field(default_factory=Series)              # x y z qx qy qz qw
    target: Series = field(default_factory=Series)
    target_topic: str = ""
    condition: Dict[str, Series] = field(default_factory=dict)
    counts: Dict[str, int] = field(default_factory=dict)
    notes: List[str] = field(default_factory=list)

    def t0(self) -> int:
        series = (self.positions, self.efforts, self.measured_positions, self.measured_efforts, self.fk,
                  self.target, *self.condition.values())
        firsts = [min(s.t) for s in series if len(s)]
        return min(firsts) if firsts else 0


def _reorder(names: Sequence[str], values: Sequence[float], wanted: Sequence[str]) -> Optional[List[float]]:
    """values in `wanted` order (by name; as sent when the names are missing or do not match); None if too few."""
    values = list(values)
    if names and all(n in names for n in wanted):
        index = {n: k for k, n in enumerate(names)}
        return [float(values[index[n]]) for n in wanted] if len(values) == len(names) else None
    return [float(x) for x in values[:5]] if len(values) >= 5 else None


def _add_joints(positions: Series, efforts: Series, t: int, joint_names, pos, eff, wanted) -> None:
    """One sample of joint positions and efforts (each kept when it has the wanted joints) at stamp t."""
    p = _reorder(joint_names, pos, wanted)
    if p is not None:
        positions.add(t, p)
    e = _reorder(joint_names, eff, wanted)
    if e is not None:
        efforts.add(t, e)


def _first_with_messages(topics, *names: str) -> str:
    return next((n for n in names if topics.get(n) is not None and topics[n].count), "")


def read_run(path: str | Path, settings: Settings) -> Run:
    """The run recorded in an MCAP file or a rosbag2 folder (BagError when it is neither)."""
    run = Run()
    names = settings.joint_names
    with open_bag(path) as bag:
        topics = bag.topics()
        run.counts = {name: t.count for name, t in topics.items()}
        run.command_topic = _first_with_messages(topics, COMMAND, SETPOINT)
        run.target_topic = _first_with_messages(topics, TARGET_POSE, TARGET_TRAJECTORY)
        wanted = [t for t in (run.command_topic, run.target_topic, MEASURED, FK_POSE, DIAGNOSTICS)
                  if t and t in topics]
        for m in bag.messages(wanted):
            if m.msg is not None:
                _read_message(run, m.topic, m.msg, m.log_time, names)
        run.notes += bag.notes
    return run


def _read_message(run: Run, topic: str, msg, log_time: int, names: Sequence[str]) -> None:
    stamp = _ns(msg.header.stamp) if hasattr(msg, "header") else 0
    t = stamp or log_time
    if topic == COMMAND:                       # trajectory_msgs/JointTrajectory: each point at its time
        if len(msg.points) > 1:
            run.positions.cut_from(t)
            run.efforts.cut_from(t)
        for p in msg.points:
            _add_joints(run.positions, run.efforts, t + _ns(p.time_from_start), msg.joint_names, p.positions,
                        p.effort, names)
    elif topic == SETPOINT:                    # sensor_msgs/JointState
        _add_joints(run.positions, run.efforts, t, msg.name, msg.position, msg.effort, names)
    elif topic == MEASURED:                    # the machine's joint_states: only by name when it names its joints
        if msg.name and not all(n in msg.name for n in names):
            note = f"{MEASURED} names {list(msg.name)}, not every one of joint_names {list(names)}: not used"
            if note not in run.notes:
                run.notes.append(note)
            return
        _add_joints(run.measured_positions, run.measured_efforts, t, msg.name, msg.position, msg.effort, names)
    elif topic in (FK_POSE, TARGET_POSE):
        p, o = msg.pose.position, msg.pose.orientation
        (run.fk if topic == FK_POSE else run.target).add(t, (p.x, p.y, p.z, o.x, o.y, o.z, o.w))
    elif topic == TARGET_TRAJECTORY:           # MultiDOFJointTrajectory: transforms[0] of each point
        for pt in msg.points:
            if pt.transforms:
                tr, r = pt.transforms[0].translation, pt.transforms[0].rotation
                run.target.add(t + _ns(pt.time_from_start), (tr.x, tr.y, tr.z, r.x, r.y, r.z, r.w))
    elif topic == DIAGNOSTICS:
        for status in msg.status:
            for kv in status.values:
                if kv.key == "condition_number":
                    try:
                        value = float(kv.value)
                    except ValueError:
                        continue
                    run.condition.setdefault(status.name, Series()).add(t, (value,))


def _distinct_times(t: NDArray[np.float64], v: NDArray[np.float64]):
    """Samples at distinct increasing times: of samples with equal times (in time order), the last one."""
    if len(t) < 2:
        return t, v
    last = np.append(t[1:] != t[:-1], True)
    return t[last], v[last]


@dataclass
class ActuatorData:
    """Commanded and measured actuators of a run, per actuator (columns in joint_names order), times in s from t0.

    Positions in m (legs) and rad (alpha, lambda); efforts in kN (legs) and kN m (alpha, lambda); the following
    error = commanded - measured position at the measured times within the commanded span (m, rad)."""

    names: Tuple[str, ...]
    command_topic: str
    t_command: NDArray[np.float64]
    command_position: NDArray[np.float64]
    t_command_effort: NDArray[np.float64]
    command_effort: NDArray[np.float64]
    t_measured: NDArray[np.float64]
    measured_position: NDArray[np.float64]
    t_measured_effort: NDArray[np.float64]
    measured_effort: NDArray[np.float64]
    t_error: NDArray[np.float64]
    following_error: NDArray[np.float64]


def following_error(t_command, command, t_measured, measured):
    """(times, commanded - measured): the commanded (rows at increasing times; equal times: the last) interpolated
    linearly to the measured times inside its span. Empty when either has too few samples."""
    t_c, c = _distinct_times(np.asarray(t_command, float), np.asarray(command, float))
    t_m, m = np.asarray(t_measured, float), np.asarray(measured, float)
    if len(t_c) < 2 or not len(t_m):
        return np.zeros(0), np.zeros((0, m.shape[1] if m.ndim == 2 else 5))
    inside = (t_m >= t_c[0]) & (t_m <= t_c[-1])
    t_e = t_m[inside]
    ref = np.column_stack([np.interp(t_e, t_c, c[:, j]) for j in range(c.shape[1])])
    return t_e, ref - m[inside]


def actuator_data(run: Run, t0: int, names: Sequence[str]) -> ActuatorData:
    """The commanded and measured actuators of `run` (see ActuatorData)."""
    t_c, p_c = run.positions.arrays(t0)
    t_ce, e_c = run.efforts.arrays(t0)
    t_m, p_m = run.measured_positions.arrays(t0)
    t_me, e_m = run.measured_efforts.arrays(t0)
    t_e, err = following_error(t_c, p_c, t_m, p_m)
    return ActuatorData(tuple(names), run.command_topic, t_c, p_c.reshape(-1, 5), t_ce, e_c.reshape(-1, 5) * KILO,
                        t_m, p_m.reshape(-1, 5), t_me, e_m.reshape(-1, 5) * KILO, t_e, err.reshape(-1, 5))
