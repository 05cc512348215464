"""Figures of a recorded run (`upu5dof plot FILE.mcap|BAGDIR --out DIR`), matplotlib with the headless Agg backend.

The data come from run.py (read_run, actuator_data): times are header stamps in seconds from the first.

1. commands_vs_fk.png: the actuator commands (actuator/command, else actuator/setpoint positions) and the forward
   node's FK pose (platform/pose) against the target (target/pose or target/trajectory; the IK's commanded pose is
   not published, the target is what it solved).
2. efforts.png: each drive's commanded effort (actuator/command, else actuator/setpoint) and measured effort
   (joint_states: the simulated or real drives'), in kN (legs) and kN m (alpha, lambda), against
   +-limits.actuator_effort.
3. tracking_error.png: |p_target - p_FK| and the rotation angle between the target and FK orientations, the target
   interpolated to the FK stamps (exact where the stamps are equal, as in the open loop).
4. conditioning.png: the condition number of J from /diagnostics (the inverse node's, and any other node's that
   reports one) against limits.max_condition.
5. following_error.png: per actuator, commanded against measured (joint_states) position, and the following error
   commanded - measured (the commanded interpolated to the measured stamps), in mm (legs) and mrad (angles).
A figure whose topics are not in the file is skipped with the reason.
"""
from __future__ import annotations

from pathlib import Path
from typing import Dict, List, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..config import Settings  # noqa: E402
from ..core.planning.plan import EFFORT_NAMES  # noqa: E402
from ..core.rotations import quaternion_angle  # noqa: E402
from .bag import BagError  # noqa: E402
from .run import (COMMAND, DIAGNOSTICS, EFFORT_UNITS, FK_POSE, KILO, MEASURED, SETPOINT, TARGET_POSE,  # noqa: E402
                  TARGET_TRAJECTORY, USED, ActuatorData, Run, actuator_data, read_run)

FIGURES = ("commands_vs_fk.png", "efforts.png", "tracking_error.png", "conditioning.png", "following_error.png")
#: The following error as plotted: mm for the legs, mrad for the angles (the arrays are in m and rad).
ERROR_SCALE, ERROR_UNITS = 1e3, ("mm", "mm", "mm", "mrad", "mrad")


def _finish(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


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


def _percent(x: float) -> str:
    return f"{100.0 * x:.2g}%"


def efforts_figure(data: ActuatorData, limits: Sequence[float], path: Path) -> Path:
    """Commanded and measured efforts (kN, kN m) against +-limits.actuator_effort (drawn when the efforts come
    within half of them; the axes fit the efforts, the titles give the limits)."""
    fig, axes = plt.subplots(5, 1, figsize=(11, 11), sharex=True)
    for j, ax in enumerate(axes):
        unit, limit = EFFORT_UNITS[j], limits[j] * KILO
        parts, top = [], 0.0
        for t, e, label, colour in ((data.t_command_effort, data.command_effort, "commanded", "tab:blue"),
                                    (data.t_measured_effort, data.measured_effort, "measured", "tab:orange")):
            if len(e):
                peak = float(np.max(np.abs(e[:, j])))
                top = max(top, peak)
                ax.plot(t, e[:, j], lw=1.1 if label == "commanded" else 0.9, color=colour, label=label,
                        zorder=3 if label == "commanded" else 2)             # the commanded on top
                parts.append(f"peak |{label}| {peak:.4g} {unit} = {_percent(peak / limit)}")
        if top >= 0.5 * limit:
            ax.axhline(limit, color="tab:red", ls="--", lw=0.9)
            ax.axhline(-limit, color="tab:red", ls="--", lw=0.9)
            top = max(top, limit)
        ax.set_ylim(-1.1 * top - 1e-9, 1.1 * top + 1e-9)
        ax.set_ylabel(f"{EFFORT_NAMES[j]} ({unit})", fontsize=8)
        ax.set_title(f"{EFFORT_NAMES[j]}: {', '.join(parts)} of limits.actuator_effort {limit:.4g} {unit}",
                     fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t (s)")
    sources = [s for s, e in ((data.command_topic, data.command_effort), (MEASURED, data.measured_effort)) if len(e)]
    fig.suptitle(f"drive efforts ({' and '.join(sources)}) against their limits (dashed, when within reach)")
    return _finish(fig, path)


def following_figure(data: ActuatorData, path: Path) -> Path:
    """Per actuator: commanded against measured position, and the following error (commanded - measured)."""
    fig, axes = plt.subplots(5, 2, figsize=(13, 11), sharex=True)
    for j in range(5):
        left, right = axes[j]
        unit = "m" if j < 3 else "rad"
        left.plot(data.t_command, data.command_position[:, j], lw=1.1, color="tab:blue", label="commanded")
        left.plot(data.t_measured, data.measured_position[:, j], lw=0.9, ls="--", color="tab:orange",
                  label="measured")
        left.set_ylabel(f"{data.names[j]} ({unit})", fontsize=8)
        left.legend(fontsize=7, loc="upper right")
        e = data.following_error[:, j] * ERROR_SCALE
        right.plot(data.t_error, e, lw=0.9, color="tab:green")
        right.set_ylabel(f"error ({ERROR_UNITS[j]})", fontsize=8)
        if len(e):
            right.set_title(f"{data.names[j]} following error: max |e| {np.max(np.abs(e)):.3g} {ERROR_UNITS[j]}, "
                            f"RMS {np.sqrt(np.mean(e ** 2)):.3g} {ERROR_UNITS[j]}", fontsize=8)
        for a in (left, right):
            a.grid(alpha=0.3)
    for a in axes[-1]:
        a.set_xlabel("t (s)")
    fig.suptitle(f"commanded ({data.command_topic}) against measured ({MEASURED}) positions; following error = "
                 f"commanded - measured")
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
    dtheta = quaternion_angle(ref[:, 3:], fk[:, 3:] / np.linalg.norm(fk[:, 3:], axis=1)[:, None])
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
    """Write the figures of a recorded run (an MCAP file or a rosbag2 folder) into out_dir: {"figures": [...],
    "skipped": {file: reason}, ...}."""
    path, out = Path(path), Path(out_dir)
    if not path.exists():
        raise BagError(f"{path}: no such file or folder")
    run = read_run(path, settings)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BagError(f"cannot create --out {out}: {exc.strerror or exc}") from None
    t0 = run.t0()
    data = actuator_data(run, t0, settings.joint_names)
    figures: List[str] = []
    skipped: Dict[str, str] = {}

    def missing(*topics: str) -> str:
        return f"no {' or '.join(topics)} messages in {path.name}"

    name1, name2, name3, name4, name5 = FIGURES
    if not len(run.positions):
        skipped[name1] = missing(COMMAND, SETPOINT)
    elif not len(run.fk):
        skipped[name1] = missing(FK_POSE)
    else:
        figures.append(str(commands_figure(run, t0, out / name1)))
    if not len(run.efforts) and not len(run.measured_efforts):
        skipped[name2] = missing(COMMAND, SETPOINT, MEASURED) + " with effort"
    else:
        figures.append(str(efforts_figure(data, settings.actuator_limits.effort, out / name2)))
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
    if not len(run.positions):
        skipped[name5] = missing(COMMAND, SETPOINT)
    elif not len(run.measured_positions):
        skipped[name5] = missing(MEASURED) + " (the measured positions)"
    elif not len(data.t_error):
        skipped[name5] = f"no {MEASURED} sample within the time span of the commands"
    else:
        figures.append(str(following_figure(data, out / name5)))
    return {"bag": str(path), "figures": figures, "skipped": skipped, "notes": run.notes,
            "messages": {t: run.counts[t] for t in USED if t in run.counts}}
