"""Writing a matplotlib figure (headless Agg backend): the one place the figures of analysis/ and sweep/ are saved."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def save_figure(fig, path: str | Path, tight: bool = False) -> Path:
    """Write `fig` to `path` (its folder created) at 110 dpi, close it and return the path; `tight` crops the
    margins (bbox_inches="tight")."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, **({"bbox_inches": "tight"} if tight else {}))
    plt.close(fig)
    return path
