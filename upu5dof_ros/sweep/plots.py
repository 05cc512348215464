"""DIR/pareto.png: every feasible design, the Pareto front and the paper's prototype, one panel per objective pair."""
from __future__ import annotations

import itertools
from pathlib import Path
from typing import Dict, Optional, Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..analysis.figures import save_figure  # noqa: E402
from .spec import DesignSpec  # noqa: E402

UNITS = {"volume": "m$^3$", "usable_volume": "m$^3$", "mean_condition": "unit-free", "peak_effort": "N",
         "min_clearance": "m", "stiffness": "N/m"}


def _label(name: str, sense: str) -> str:
    return f"{name} ({UNITS.get(name, '')}, {sense})"


def pareto_figure(spec: DesignSpec, feasible: Sequence[Dict], front: Sequence[Dict], prototype: Optional[Dict],
                  path: Path) -> Path:
    """Write the figure; `prototype` is the prototype's row (marked when it is feasible)."""
    objectives = list(spec.objectives)
    if len(objectives) >= 2:
        pairs = list(itertools.combinations(range(len(objectives)), 2))
    else:
        pairs = [(0, None)] if objectives else []
    ncol = min(3, max(1, len(pairs)))
    nrow = max(1, -(-len(pairs) // ncol))
    fig, axes = plt.subplots(nrow, ncol, figsize=(5.2 * ncol, 4.4 * nrow), squeeze=False)
    proto_ok = prototype is not None and prototype.get("status") == "ok"
    for ax in axes.ravel()[len(pairs):]:
        ax.axis("off")
    if not pairs:
        axes[0, 0].text(0.5, 0.5, "no objectives: nothing to plot", ha="center", va="center")
    for ax, (a, b) in zip(axes.ravel(), pairs):
        name_a, sense_a = objectives[a]
        xa = lambda rows, n=name_a: [r[n] for r in rows]  # noqa: E731
        if b is None:                                     # one objective: against the first variable
            var = spec.names[0]
            ya = lambda rows, n=var: [r[n] for r in rows]  # noqa: E731
            ylabel = var
        else:
            name_b, sense_b = objectives[b]
            ya = lambda rows, n=name_b: [r[n] for r in rows]  # noqa: E731
            ylabel = _label(name_b, sense_b)
        ax.scatter(xa(feasible), ya(feasible), s=10, c="0.7", label=f"feasible designs ({len(feasible)})")
        order = np.argsort(xa(front)) if front else []
        fr = [front[i] for i in order]
        ax.plot(xa(fr), ya(fr), "o", ms=5, color="tab:blue", label=f"Pareto set ({len(front)})")
        if proto_ok:
            ax.plot(xa([prototype]), ya([prototype]), "*", ms=15, color="tab:red", mec="k",
                    label="paper's prototype (L 1.0, l 0.6 m)")
        ax.set_xlabel(_label(name_a, sense_a))
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    if pairs:
        axes.ravel()[0].legend(fontsize=8, loc="best")
    note = "" if proto_ok else (" (prototype not marked: " + (prototype or {}).get("status", "not evaluated") +
                                ")")
    fig.suptitle(f"design sweep ({spec.method}): {len(feasible)} feasible designs, {len(front)} non-dominated"
                 + note, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)
