"""Figures of a recorded run (`upu5dof plot FILE.mcap --out DIR`), matplotlib with the headless Agg backend.

Times are the messages' header stamps (every output carries the stamp of the input that produced it, so a target,
its command and its FK pose share one), in seconds from the first; a message stamped 0 uses its receive time.

1. commands_vs_fk.png: the actuator commands (actuator/command, else actuator/setpoint positions) and the forward
   node's FK pose (platform/pose) against the target (target/pose or target/trajectory; the IK's commanded pose is
   not published, the target is what it solved).
2. efforts.png: each drive's effort (actuator/command, else actuator/setpoint) against +-limits.actuator_effort.
3. tracking_error.png: |p_target - p_FK| and the rotation angle between the target and FK orientations, the target
   interpolated to the FK stamps (exact where the stamps are equal, as in the open loop).
4. conditioning.png: the condition number of J from /diagnostics (the inverse node's, and any other node's that
   reports one) against limits.max_condition.
A figure whose topics are not in the file is skipped with the reason.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..config import Settings  # noqa: E402
from ..core.planning.plan import EFFORT_NAMES  # noqa: E402
from .bag import BagError, BagReader  # noqa: E402

COMMAND, SETPOINT, FK_POSE = "/actuator/command", "/actuator/setpoint", "/platform/pose"
TARGET_POSE, TARGET_TRAJECTORY, DIAGNOSTICS = "/target/pose", "/target/trajectory", "/diagnostics"
USED = (COMMAND, SETPOINT, FK_POSE, TARGET_POSE, TARGET_TRAJECTORY, DIAGNOSTICS)
FIGURES = ("commands_vs_fk.png", "efforts.png", "tracking_error.png", "conditioning.png")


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

    def arrays(self, t0: int):
        order = np.argsort(np.asarray(self.t, dtype=np.int64), kind="stable")
        t = (np.asarray(self.t, dtype=np.int64)[order] - t0) * 1e-9
        return t, np.asarray(self.v, dtype=float)[order]

    def __len__(self) -> int:
        return len(self.t)


@dataclass
class Run:
    """What the figures need, read from a bag."""

    positions: Series = field(default_factory=Series)       # actuator commands (5 per sample)
    efforts: Series = field(default_factory=Series)
    command_topic: str = ""
    fk: Series = field(default_factory=Series)              # x y z qx qy qz qw
    target: Series = field(default_factory=Series)
    target_topic: str = ""
    condition: Dict[str, Series] = field(default_factory=dict)
    counts: Dict[str, int] = field(default_factory=dict)
    notes: List[str] = field(default_factory=list)

    def t0(self) -> int:
        firsts = [min(s.t) for s in (self.positions, self.efforts, self.fk, self.target, *self.condition.values())
                  if len(s)]
        return min(firsts) if firsts else 0


def _reorder(names: Sequence[str], values: Sequence[float], wanted: Sequence[str]) -> Optional[List[float]]:
    """values in `wanted` order (by name; as sent when the names are missing or do not match); None if too few."""
    values = list(values)
    if names and all(n in names for n in wanted):
        index = {n: k for k, n in enumerate(names)}
        return [float(values[index[n]]) for n in wanted] if len(values) == len(names) else None
    return [float(x) for x in values[:5]] if len(values) >= 5 else None


def _add_joints(run: Run, t: int, joint_names: Sequence[str], positions, efforts, wanted: Sequence[str]) -> None:
    """One sample of joint positions and efforts (each kept when it has the wanted joints) at stamp t."""
    pos = _reorder(joint_names, positions, wanted)
    if pos is not None:
        run.positions.add(t, pos)
    eff = _reorder(joint_names, efforts, wanted)
    if eff is not None:
        run.efforts.add(t, eff)


def read_run(path: str | Path, settings: Settings) -> Run:
    run = Run()
    names = settings.joint_names
    with BagReader(path) as bag:
        topics = bag.topics()
        run.counts = {name: t.count for name, t in topics.items()}
        command_topic = COMMAND if topics.get(COMMAND, None) and topics[COMMAND].count else \
            SETPOINT if topics.get(SETPOINT, None) and topics[SETPOINT].count else ""
        target_topic = TARGET_POSE if topics.get(TARGET_POSE) and topics[TARGET_POSE].count else \
            TARGET_TRAJECTORY if topics.get(TARGET_TRAJECTORY) and topics[TARGET_TRAJECTORY].count else ""
        run.command_topic, run.target_topic = command_topic, target_topic
        wanted = [t for t in (command_topic, target_topic, FK_POSE, DIAGNOSTICS) if t and t in topics]
        for m in bag.messages(wanted):
            msg = m.msg
            if msg is None:
                continue
            stamp = _ns(msg.header.stamp) if hasattr(msg, "header") else 0
            t = stamp or m.log_time
            if m.topic == COMMAND:                     # trajectory_msgs/JointTrajectory: each point at its time
                for p in msg.points:
                    _add_joints(run, t + _ns(p.time_from_start), msg.joint_names, p.positions, p.effort, names)
            elif m.topic == SETPOINT:                  # sensor_msgs/JointState
                _add_joints(run, t, msg.name, msg.position, msg.effort, names)
            elif m.topic in (FK_POSE, TARGET_POSE):
                p, o = msg.pose.position, msg.pose.orientation
                (run.fk if m.topic == FK_POSE else run.target).add(t, (p.x, p.y, p.z, o.x, o.y, o.z, o.w))
            elif m.topic == TARGET_TRAJECTORY:         # MultiDOFJointTrajectory: transforms[0] of each point
                for pt in msg.points:
                    if pt.transforms:
                        tr, r = pt.transforms[0].translation, pt.transforms[0].rotation
                        run.target.add(t + _ns(pt.time_from_start), (tr.x, tr.y, tr.z, r.x, r.y, r.z, r.w))
            elif m.topic == DIAGNOSTICS:
                for status in msg.status:
                    for kv in status.values:
                        if kv.key == "condition_number":
                            try:
                                value = float(kv.value)
                            except ValueError:
                                continue
                            run.condition.setdefault(status.name, Series()).add(t, (value,))
        run.notes += bag.notes
    return run


def _finish(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _quat_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions (rows xyzw), accurate for small angles: 2 atan2(|a - b|, |a + b|)
    with b's sign chosen nearest to a."""
    s = np.where(np.sum(a * b, axis=1) < 0.0, -1.0, 1.0)[:, None]
    return 2.0 * np.arctan2(np.linalg.norm(a - s * b, axis=1), np.linalg.norm(a + s * b, axis=1))


def _interpolate(t: np.ndarray, tt: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The target (rows x y z qx qy qz qw at times tt) at times t: linear, quaternions sign-aligned and normalised."""
    q = target[:, 3:].copy()
    for k in range(1, len(q)):                          # a continuous quaternion path (q and -q are one rotation)
        if np.dot(q[k], q[k - 1]) < 0.0:
            q[k] = -q[k]
    cols = [np.interp(t, tt, target[:, j]) for j in range(3)] + [np.interp(t, tt, q[:, j]) for j in range(4)]
    out = np.column_stack(cols)
    out[:, 3:] /= np.linalg.norm(out[:, 3:], axis=1)[:, None]
    return out


def commands_figure(run: Run, t0: int, path: Path) -> Path:
    t, pos = run.positions.arrays(t0)
    tf, fk = run.fk.arrays(t0)
    fig, ax = plt.subplots(2, 2, figsize=(13, 7.5), sharex=True)
    for j, name in enumerate(("r1", "r2", "r3")):
        ax[0, 0].plot(t, pos[:, j], lw=1.2, label=name)
    for j, name in zip((3, 4), ("alpha", "lambda")):
        ax[1, 0].plot(t, pos[:, j], lw=1.2, label=name)
    ax[0, 0].set_title(f"leg lengths commanded ({run.command_topic})", fontsize=9)
    ax[0, 0].set_ylabel("m")
    ax[1, 0].set_title(f"angle actuators commanded ({run.command_topic})", fontsize=9)
    ax[1, 0].set_ylabel("rad")
    target = run.target.arrays(t0) if len(run.target) else None
    colours = ("tab:blue", "tab:orange", "tab:green", "tab:red")
    for j, name in enumerate("xyz"):
        ax[0, 1].plot(tf, fk[:, j], lw=1.2, color=colours[j], label=f"{name} FK")
        if target is not None:
            ax[0, 1].plot(target[0], target[1][:, j], lw=1.0, ls="--", color=colours[j], alpha=0.7,
                          label=f"{name} target")
    for j, name in enumerate(("qx", "qy", "qz", "qw")):
        ax[1, 1].plot(tf, fk[:, 3 + j], lw=1.2, color=colours[j], label=f"{name} FK")
        if target is not None:
            ax[1, 1].plot(target[0], target[1][:, 3 + j], lw=1.0, ls="--", color=colours[j], alpha=0.7,
                          label=f"{name} target")
    against = f"target ({run.target_topic}, dashed)" if target is not None else "no target recorded"
    ax[0, 1].set_title(f"platform position: FK ({FK_POSE}) and {against}", fontsize=9)
    ax[0, 1].set_ylabel("m")
    ax[1, 1].set_title(f"platform orientation (quaternion): FK and {against}", fontsize=9)
    for a in ax.flat:
        a.grid(alpha=0.3)
        a.legend(fontsize=7, ncol=2)
    for a in ax[1]:
        a.set_xlabel("t (s)")
    fig.suptitle("actuator commands and the forward node's poses")
    return _finish(fig, path)


def efforts_figure(run: Run, t0: int, limits: Sequence[float], path: Path) -> Path:
    t, eff = run.efforts.arrays(t0)
    fig, axes = plt.subplots(5, 1, figsize=(11, 10), sharex=True)
    for j, ax in enumerate(axes):
        unit = "N" if j < 3 else "N m"
        peak = float(np.max(np.abs(eff[:, j]))) if len(eff) else 0.0
        ax.plot(t, eff[:, j], lw=1.2, color="tab:blue")
        ax.axhline(limits[j], color="tab:red", ls="--", lw=0.9)
        ax.axhline(-limits[j], color="tab:red", ls="--", lw=0.9)
        ax.set_ylabel(f"{EFFORT_NAMES[j]} ({unit})", fontsize=8)
        ax.set_title(f"{EFFORT_NAMES[j]}: peak |effort| {peak:.4g} {unit} = {peak / limits[j]:.1%} of "
                     f"limits.actuator_effort {limits[j]:.4g} {unit}", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"drive efforts ({run.command_topic}) against their limits (dashed)")
    return _finish(fig, path)


def tracking_figure(run: Run, t0: int, path: Path) -> Optional[Path]:
    tf, fk = run.fk.arrays(t0)
    tt, target = run.target.arrays(t0)
    inside = (tf >= tt[0]) & (tf <= tt[-1])
    if not np.any(inside):
        return None
    tf, fk = tf[inside], fk[inside]
    ref = _interpolate(tf, tt, target)
    dp = np.linalg.norm(fk[:, :3] - ref[:, :3], axis=1)
    dtheta = _quat_angle(ref[:, 3:], fk[:, 3:] / np.linalg.norm(fk[:, 3:], axis=1)[:, None])
    fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    axes[0].plot(tf, dp, lw=1.0)
    axes[0].set_ylabel("|p_target - p_FK| (m)")
    axes[0].set_title(f"position error: max {dp.max():.3g} m, RMS {np.sqrt(np.mean(dp ** 2)):.3g} m "
                      f"({len(dp)} FK poses)", fontsize=9)
    axes[1].plot(tf, dtheta, lw=1.0, color="tab:orange")
    axes[1].set_ylabel("rotation angle (rad)")
    axes[1].set_title(f"orientation error: max {dtheta.max():.3g} rad, RMS {np.sqrt(np.mean(dtheta ** 2)):.3g} rad",
                      fontsize=9)
    for a in axes:
        a.grid(alpha=0.3)
        a.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3))
    axes[-1].set_xlabel("t (s)")
    fig.suptitle(f"tracking error: target ({run.target_topic}) against FK ({FK_POSE})")
    return _finish(fig, path)


def conditioning_figure(run: Run, t0: int, max_condition: float, path: Path) -> Path:
    fig, ax = plt.subplots(1, 1, figsize=(11, 4.5))
    order = sorted(run.condition, key=lambda n: (not n.split(":")[0].endswith("inverse"), n))
    for name in order:
        t, c = run.condition[name].arrays(t0)
        ax.plot(t, c[:, 0], lw=1.4 if name == order[0] else 1.0, marker=".", ms=3, label=name)
    ax.axhline(max_condition, color="tab:red", ls="--", lw=0.9, label=f"limits.max_condition {max_condition:g}")
    ax.set_yscale("log")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("condition number of J (unit-free)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title(f"conditioning over time ({DIAGNOSTICS})")
    return _finish(fig, path)


def plot_bag(path: str | Path, out_dir: str | Path, settings: Settings) -> dict:
    """Write the figures of a recorded run into out_dir: {"figures": [...], "skipped": {file: reason}, ...}."""
    path, out = Path(path), Path(out_dir)
    if not path.is_file():
        raise BagError(f"{path}: no such file")
    run = read_run(path, settings)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BagError(f"cannot create --out {out}: {exc.strerror or exc}") from None
    t0 = run.t0()
    figures: List[str] = []
    skipped: Dict[str, str] = {}

    def missing(*topics: str) -> str:
        return f"no {' or '.join(topics)} messages in {path.name}"

    name1, name2, name3, name4 = FIGURES
    if not len(run.positions):
        skipped[name1] = missing(COMMAND, SETPOINT)
    elif not len(run.fk):
        skipped[name1] = missing(FK_POSE)
    else:
        figures.append(str(commands_figure(run, t0, out / name1)))
    if not len(run.efforts):
        skipped[name2] = missing(COMMAND, SETPOINT) + " with effort"
    else:
        figures.append(str(efforts_figure(run, t0, settings.actuator_limits.effort, out / name2)))
    if not len(run.target):
        skipped[name3] = missing(TARGET_POSE, TARGET_TRAJECTORY)
    elif not len(run.fk):
        skipped[name3] = missing(FK_POSE)
    else:
        written = tracking_figure(run, t0, out / name3)
        if written is None:
            skipped[name3] = "no FK pose within the time span of the targets"
        else:
            figures.append(str(written))
    if not run.condition:
        skipped[name4] = missing(DIAGNOSTICS) + " with condition_number"
    else:
        figures.append(str(conditioning_figure(run, t0, settings.limits.max_condition, out / name4)))
    return {"bag": str(path), "figures": figures, "skipped": skipped, "notes": run.notes,
            "messages": {t: run.counts[t] for t in USED if t in run.counts}}
