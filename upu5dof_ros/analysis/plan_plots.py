"""The figure of `upu5dof plan --plot`: each actuator's velocity, acceleration and effort against its limits."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..core.actuator_limits import UNITS, ActuatorLimits  # noqa: E402
from ..core.planning.plan import ACTUATOR_NAMES, EFFORT_NAMES, PlanSamples  # noqa: E402
from .figures import save_figure  # noqa: E402


def plan_figure(samples: PlanSamples, limits: ActuatorLimits, path: Path) -> Path:
    """Write a 3 x 5 grid of plots (rows: velocity, acceleration, effort; columns: r1 r2 r3 alpha lambda), the
    limits dashed; return the file written."""
    rows = (("velocity", samples.velocity), ("acceleration", samples.acceleration), ("effort", samples.effort[:, :5]))
    fig, axes = plt.subplots(3, 5, figsize=(17, 8), sharex=True)
    for r, (name, values) in enumerate(rows):
        bound = limits.array(name)
        for j in range(5):
            ax = axes[r, j]
            ax.plot(samples.t, values[:, j], lw=1.2)
            ax.axhline(bound[j], color="tab:red", ls="--", lw=0.8)
            ax.axhline(-bound[j], color="tab:red", ls="--", lw=0.8)
            peak = float(np.max(np.abs(values[:, j])))
            ax.set_ylim(-1.15 * max(bound[j] if peak > 0.05 * bound[j] else peak, 1e-12),
                        1.15 * max(bound[j] if peak > 0.05 * bound[j] else peak, 1e-12))
            unit = UNITS[name][0 if j < 3 else 1]
            label = EFFORT_NAMES[j] if name == "effort" else ACTUATOR_NAMES[j]
            ax.set_title(f"{label} {name[:3]}. ({unit}), peak {peak / bound[j]:.1%}", fontsize=8)
            ax.grid(alpha=0.3)
            if r == 2:
                ax.set_xlabel("t (s)")
    fig.suptitle(f"time-optimal plan: duration {samples.t[-1]:.4f} s (limits dashed)")
    fig.tight_layout()
    return save_figure(fig, path)
