"""Figures (matplotlib, headless Agg backend): W in 3-D and in the paper's front/top/side views (Fig. 4 b-d),
conditioning maps over slices, the clearance and stiffness maps, and the example trajectory (Fig. 5 a-h). One PNG
per figure, axes with units."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap, LogNorm, TwoSlopeNorm  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from ..core.stiffness import N_PER_UM  # noqa: E402
from .figures import save_figure  # noqa: E402
from .workspace import Grid, dilate  # noqa: E402


def _save(fig, out: Path, name: str) -> Path:
    return save_figure(fig, out / name, tight=True)


def workspace_3d(grid: Grid, out: Path) -> Path:
    """Boundary cells of W as a 3-D point cloud coloured by height."""
    inside = grid.inside
    boundary = inside & dilate(~inside)
    pts = grid.points()[boundary]
    step = max(1, len(pts) // 20000)
    pts = pts[::step]
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    ax.scatter(pts[:, 0], pts[:, 1], pts[:, 2], c=pts[:, 2], s=1, cmap="viridis")
    ax.set_xlabel("X (m)")
    ax.set_ylabel("Y (m)")
    ax.set_zlabel("Z (m)")
    ax.set_title(f"Reachable workspace W of o ({grid.volume:.4f} m$^3$, h = {grid.h * 100:.0f} cm)")
    return _save(fig, out, "workspace_3d.png")


def workspace_views(grid: Grid, out: Path) -> Path:
    """Front (X-Z), top (X-Y) and side (Y-Z) views of W, as in Fig. 4 (b)-(d): projections of the cells."""
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    views = [("front view (X-Z)", 1, grid.x, grid.z, "X (m)", "Z (m)"),
             ("top view (X-Y)", 2, grid.x, grid.y, "X (m)", "Y (m)"),
             ("side view (Y-Z)", 0, grid.y, grid.z, "Y (m)", "Z (m)")]
    for ax, (title, along, u, v, xl, yl) in zip(axes, views):
        proj = grid.inside.any(axis=along).astype(float)
        ax.imshow(proj.T, origin="lower", extent=[u[0], u[-1], v[0], v[-1]], cmap="Blues", aspect="equal")
        ax.set_title(title)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
    return _save(fig, out, "workspace_views.png")


def slice_maps(maps: dict, out: Path, name: str, labels: tuple[str, str], title: str) -> Path:
    """Condition number (log colour), sign of det J and the worst leg force over one slice."""
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.5))
    ext = [maps["a"][0], maps["a"][-1], maps["b"][0], maps["b"][-1]]
    panels = [("condition number (log10)", np.log10(maps["condition"]), "magma_r"),
              ("sign of det J", maps["det_sign"], "coolwarm"),
              ("worst |Fa_i| for the paper's load (log10 kN)", np.log10(maps["worst_force"] / 1e3), "viridis")]
    for ax, (t, data, cmap) in zip(axes, panels):
        im = ax.imshow(data.T, origin="lower", extent=ext, cmap=cmap, aspect="equal")
        fig.colorbar(im, ax=ax, shrink=0.85)
        ax.set_title(t)
        ax.set_xlabel(labels[0])
        ax.set_ylabel(labels[1])
    fig.suptitle(title)
    return _save(fig, out, name)


def trajectory(study: dict, out: Path) -> Path:
    """Fig. 5 (a)-(h) in SI: pose parameters, legs, leg velocities and accelerations, forward velocity and
    acceleration, active forces with Fc, and the torques T_alpha, T_lambda, Tc, Tb and the true rod torsion."""
    t = study["t"]
    fig, axes = plt.subplots(5, 2, figsize=(13, 17), sharex=True)
    ax = axes.ravel()
    q = study["q"]
    for k, n in enumerate(["alpha", "beta", "lambda"]):
        ax[0].plot(t, q[:, k], label=f"{n} (rad)")
    ax[0].set_ylabel("angle (rad)")
    ax[0].set_title("(a) pose parameters: angles")
    for k, n in enumerate(["Yo", "Zo"]):
        ax[1].plot(t, q[:, 3 + k], label=f"{n} (m)")
    ax[1].plot(t, study["o"][:, 0], label="Xo (m)")          # Eq. 4c with the study's own geometry
    ax[1].set_ylabel("position (m)")
    ax[1].set_title("(b) pose parameters: position of o")
    for k in range(3):
        ax[2].plot(t, study["legs"][:, k], label=f"r{k + 1}")
        ax[3].plot(t, study["leg_velocity"][:, k], label=f"v_r{k + 1}")
    ax[2].set_ylabel("leg length (m)")
    ax[2].set_title("(c) leg lengths")
    ax[3].set_ylabel("leg velocity (m/s)")
    ax[3].set_title("(d) leg velocities")
    for k in range(3):
        ax[4].plot(t, study["leg_acceleration"][:, k], label=f"a_r{k + 1}")
    ax[4].set_ylabel("leg acceleration (m/s$^2$)")
    ax[4].set_title("(e) leg accelerations")
    for k, n in enumerate(["v_x", "v_y", "v_z", "w_x", "w_y", "w_z"]):
        ax[5].plot(t, study["twist"][:, k], label=f"{n}")
    ax[5].set_ylabel("forward velocity (m/s, rad/s)")
    ax[5].set_title("(f) forward velocity V = J$^{-1}$[v_r, alpha', lambda', 0]")
    for k, n in enumerate(["a_x", "a_y", "a_z", "eps_x", "eps_y", "eps_z"]):
        ax[6].plot(t, study["accel"][:, k], label=f"{n}")
    ax[6].set_ylabel("forward acceleration (m/s$^2$, rad/s$^2$)")
    ax[6].set_title("(f') forward acceleration A = J$^{-1}$(a_in - V$^T$HV)")
    f = study["efforts"] / 1e3
    for k in range(3):
        ax[7].plot(t, f[:, k], label=f"Fa{k + 1}")
    ax[7].plot(t, f[:, 5], label="Fc", ls="--")
    ax[7].set_ylabel("force (kN)")
    ax[7].set_title("(g) active forces and constraint force")
    for data, n in ((f[:, 3], "T_alpha"), (f[:, 4], "T_lambda"), (study["Tc"] / 1e3, "Tc (Eq. 12c)"),
                    (study["Tb"] / 1e3, "Tb = Fc r2"), (study["rod_torsion"] / 1e3, "rod torsion")):
        ax[8].plot(t, data, label=n)
    ax[8].set_ylabel("torque (kN m)")
    ax[8].set_title("(h) torques")
    ax[9].plot(t, study["bending_platform"] / 1e3, label="|M_b| at a2")
    ax[9].plot(t, study["bending_base"] / 1e3, label="|M_b| at A2")
    ax[9].plot(t, np.abs(study["Tb"]) / 1e3, label="|Tb| (Eq. 12c)", ls="--")
    ax[9].set_ylabel("bending moment (kN m)")
    ax[9].set_title("(h') rod-2 bending moments vs the paper's Tb")
    for a in ax:
        a.legend(fontsize=8, loc="best")
        a.grid(alpha=0.3)
    ax[8].set_xlabel("time (s)")
    ax[9].set_xlabel("time (s)")
    return _save(fig, out, "trajectory.png")


def construction(surfaces, grid: Grid, out: Path) -> Path:
    """The paper's boundary-surface family (Steps 1-13) over W's front and side views."""
    fig, axes = plt.subplots(1, 2, figsize=(13, 5))
    for ax, (along, i, j, xl, yl) in zip(axes, ((1, 0, 2, "X (m)", "Z (m)"), (0, 1, 2, "Y (m)", "Z (m)"))):
        u, v = (grid.x, grid.z) if along == 1 else (grid.y, grid.z)
        ax.imshow(grid.inside.any(axis=along).T.astype(float), origin="lower", extent=[u[0], u[-1], v[0], v[-1]],
                  cmap="Greys", alpha=0.35, aspect="equal")
        thetas = sorted({s.theta_deg for s in surfaces})
        colors = plt.cm.plasma(np.linspace(0, 0.85, len(thetas)))
        for th, col in zip(thetas, colors):
            pts = np.vstack([s.points for s in surfaces if s.theta_deg == th] or [np.zeros((0, 3))])
            ax.scatter(pts[:, i], pts[:, j], s=3, color=col, label=f"theta = {th:.0f} deg")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.legend(fontsize=8, markerscale=3)
    fig.suptitle("Section 6 construction: r1, r3 at r_min/r_max steps, r2 = r_max (upper) / r_min (lower), over W")
    return _save(fig, out, "construction.png")


EFFORT_NAMES = ("Fa1", "Fa2", "Fa3", "T_alpha", "T_lambda", "Fc")


def dynamics(dyn: dict, out: Path, label: str) -> Path:
    """Fig. 5 (g)-(h) side by side: the efforts without the mass model (statics, Eq. 12b) and with it, and, in a
    row of their own, the mass model's share (gravity, inertial), which the paper's kN load dwarfs."""
    t = dyn["t"]
    fig, axes = plt.subplots(3, 2, figsize=(13, 11), sharex=True)
    fig.suptitle(f"Example trajectory, paper's load: efforts without and with {label}", y=1.0)
    for col, (key, title) in enumerate((("static", "without mass model (statics)"), ("total", "with mass model"))):
        f = dyn[key] / 1e3
        for k in (0, 1, 2, 5):
            axes[0, col].plot(t, f[:, k], label=EFFORT_NAMES[k], ls="--" if k == 5 else "-")
        for k in (3, 4):
            axes[1, col].plot(t, f[:, k], label=EFFORT_NAMES[k])
        axes[0, col].set_title(f"(g) forces, {title}")
        axes[1, col].set_title(f"(h) motor torques, {title}")
        axes[0, col].set_ylabel("force (kN)")
        axes[1, col].set_ylabel("torque (kN m)")
    for col, part in enumerate(("gravity", "inertial")):
        for k in range(6):
            axes[2, col].plot(t, dyn[part][:, k], label=f"{EFFORT_NAMES[k]} ({'N m' if k in (3, 4) else 'N'})",
                              ls="--" if k == 5 else "-")
        axes[2, col].set_title(f"the mass model's share: {part} part")
        axes[2, col].set_ylabel("N, N m")
        axes[2, col].set_xlabel("t (s)")
    for a in axes.ravel():
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="best")
    return _save(fig, Path(out), "dynamics.png")


def clearance_map(cmap, out: Path, label: str, min_clearance: float) -> Path:
    """The smallest clearance (mm) over Y (front view, X-Z) and over Z (top view, X-Y) of the cells of an
    analysis.clearance_map.ClearanceMap, and the class of the closest pair of the front view's minimum; the colour
    scale turns from green to red at min_clearance (m)."""
    g = cmap.grid
    d = cmap.distance[cmap.mask] * 1e3
    centre = min_clearance * 1e3
    norm = TwoSlopeNorm(centre, min(d.min(), centre - 1.0), max(d.max(), centre + 1.0)) if len(d) else None
    fig, axes = plt.subplots(1, 3, figsize=(17, 4.8))
    classes = cmap.classes
    for ax, (along, u, v, title, xl, yl) in zip(axes, ((1, g.x, g.z, "front view: min over Y", "X (m)", "Z (m)"),
                                                       (2, g.x, g.y, "top view: min over Z", "X (m)", "Y (m)"))):
        best, _ = cmap.projection(along)
        im = ax.imshow(best.T * 1e3, origin="lower", extent=[u[0], u[-1], v[0], v[-1]], cmap="RdYlGn",
                       norm=norm, aspect="equal")
        fig.colorbar(im, ax=ax, shrink=0.85, label="clearance (mm)")
        ax.set_title(f"smallest clearance, {title}")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
    _, cls = cmap.projection(1)
    shown = np.where(cls >= 0, cls, np.nan)
    colors = plt.cm.tab10(np.arange(max(1, len(classes))) % 10)
    axes[2].imshow(shown.T, origin="lower", extent=[g.x[0], g.x[-1], g.z[0], g.z[-1]], aspect="equal",
                   cmap=ListedColormap(colors), vmin=-0.5, vmax=len(classes) - 0.5, interpolation="nearest")
    present = sorted({int(c) for c in cls.ravel() if c >= 0})
    axes[2].legend(handles=[Patch(color=colors[c], label=classes[c]) for c in present],
                   fontsize=8, loc="upper right")
    axes[2].set_title("closest pair class at the front view's minimum")
    axes[2].set_xlabel("X (m)")
    axes[2].set_ylabel("Z (m)")
    worst = cmap.worst
    fig.suptitle(f"Clearance over {label} at the witness poses (h = {g.h * 100:.0f} cm): smallest "
                 + ("-" if worst is None else worst.describe()))
    return _save(fig, out, "clearance_map.png")


def stiffness_map(smap, out: Path, label: str) -> Path:
    """The smallest translational stiffness at the tool tip (N/um, log colour scale) over Y (front view, X-Z) and
    over Z (top view, X-Y) of the cells of an analysis.stiffness_map.StiffnessMap, and its distribution."""
    g = smap.grid
    v = smap.values / N_PER_UM
    norm = LogNorm(v.min(), max(v.max(), 1.001 * v.min())) if len(v) else None
    ticks = np.geomspace(norm.vmin, norm.vmax, 6) if len(v) else None
    fig, axes = plt.subplots(1, 3, figsize=(17, 4.8))
    for ax, (along, u, w, title, xl, yl) in zip(axes, ((1, g.x, g.z, "front view: min over Y", "X (m)", "Z (m)"),
                                                       (2, g.x, g.y, "top view: min over Z", "X (m)", "Y (m)"))):
        im = ax.imshow(smap.projection(along).T / N_PER_UM, origin="lower", extent=[u[0], u[-1], w[0], w[-1]],
                       cmap="viridis", norm=norm, aspect="equal")
        bar = fig.colorbar(im, ax=ax, shrink=0.85, label="stiffness (N/um)")
        if ticks is not None:
            bar.set_ticks(ticks, labels=[f"{t:.3g}" for t in ticks])
        ax.set_title(title)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
    if len(v):
        axes[2].hist(v, bins=np.geomspace(v.min(), max(v.max(), 1.001 * v.min()), 60), color="tab:blue")
        axes[2].axvline(np.median(v), color="k", ls="--", label=f"median {np.median(v):.3g} N/um")
        axes[2].set_xscale("log")
        axes[2].set_xticks(ticks, labels=[f"{t:.3g}" for t in ticks])
        axes[2].minorticks_off()
        axes[2].legend(fontsize=8, loc="upper right")
    axes[2].set_title("the cells' smallest tip stiffness")
    axes[2].set_xlabel("min translational stiffness (N/um)")
    axes[2].set_ylabel("cells")
    worst = "-" if smap.worst is None else \
        f"{smap.worst / N_PER_UM:.3g} N/um at position {np.round(smap.worst_position, 3).tolist()} m"
    fig.suptitle(f"Tool-tip stiffness (no load) over {label} at the witness poses (h = {g.h * 100:.0f} cm): "
                 f"smallest {worst}")
    return _save(fig, out, "stiffness_map.png")
