"""`upu5dof report`: volumes (reachable, usable), symmetry check, singular set, conditioning maps, the clearance
and the tool tip's stiffness over the usable workspace and the example-trajectory extremes for a configuration, as
Markdown + PNG figures + JSON."""
from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Callable, Optional, Tuple

import numpy as np

from ..config import DYNAMICS_EXAMPLE_NAME, Settings, default_params_file, load_settings, params_file_candidates
from ..core.mass import MassModel
from ..core.membership import INSIDE
from ..core.trajectories import PAPER_WRENCH
from . import design
from . import plots
from .clearance_map import clearance_map
from . import workspace as ws
from .construction import paper_surfaces
from .stiffness_map import stiffness_map
from .trajectory import dynamics_extremes, dynamics_study, extremes, trajectory_study

USABLE_THRESHOLDS = (100.0, 1000.0)


def workspace_summary(settings: Settings, options: ws.WorkspaceOptions, resolutions, progress=None,
                      workers: int = 2) -> tuple[design.VolumeStudy, dict]:
    study = design.volume_study(settings.geometry, settings.limits, resolutions, options, progress, workers)
    summary = {"volume_m3": study.volume, "volume_error_m3": study.error, "extents": study.extents,
               "symmetry_mismatch": study.symmetry_mismatch,
               "convergence": [{"h_m": g.h, "volume_m3": v} for g, v in zip(study.grids, study.volumes)],
               "beta_refinement_cells": study.beta_refinement_cells, "undecided_cells": study.undecided_cells}
    if options.min_clearance is not None:
        summary["min_clearance_m"] = options.min_clearance
    return study, summary


def report_mass_model(settings: Settings) -> Tuple[MassModel, str]:
    """The configuration's mass model, or the shipped example's when every mass is zero; and how to name it."""
    if not settings.mass.is_static:
        return settings.mass, "the configured mass model"
    path = default_params_file(DYNAMICS_EXAMPLE_NAME)
    if path is None:
        raise FileNotFoundError(f"{DYNAMICS_EXAMPLE_NAME} not found in {params_file_candidates(DYNAMICS_EXAMPLE_NAME)}")
    return load_settings(path).mass, f"the EXAMPLE mass model of {DYNAMICS_EXAMPLE_NAME}, steel parts, estimated"


def write_report(settings: Settings, out: Path, progress: Optional[Callable] = None,
                 resolutions=(0.04, 0.02, 0.01), workers: int = 2) -> dict:
    t0 = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    g, lim = settings.geometry, settings.limits
    study, summary = workspace_summary(settings, ws.WorkspaceOptions(), resolutions, progress, workers)
    grid_usable = study.grids[min(1, len(study.grids) - 1)]
    usable = {}
    for thr in USABLE_THRESHOLDS:
        mask, cond = design.usable(g, lim, grid_usable, thr)
        usable[str(thr)] = float(mask.sum() * grid_usable.h**3)
    summary["usable_volume_m3"] = usable
    summary["usable_grid_h_m"] = grid_usable.h
    summary["never_better_than_1000_fraction"] = float((grid_usable.inside & ~(cond <= 1000)).sum()
                                                       / max(1, grid_usable.inside.sum()))
    figures = {"workspace_3d": plots.workspace_3d(study.grids[-1], out),
               "workspace_views": plots.workspace_views(study.grids[-1], out)}
    # the clearance over the usable workspace (condition <= limits.max_condition) at the cells' witness poses
    usable_cells = grid_usable.inside & (cond <= lim.max_condition)
    usable_label = f"the usable workspace (condition <= {lim.max_condition:g})"
    cmap = clearance_map(g, settings.bodies, grid_usable, usable_cells)
    summary["clearance_usable"] = {"max_condition": lim.max_condition, **cmap.summary()}
    figures["clearance_map"] = plots.clearance_map(cmap, out, usable_label, settings.limits_min_clearance)
    # the tool tip's stiffness (no load) at the same witness poses
    smap = stiffness_map(g, settings.stiffness, settings.bodies.tool, grid_usable, usable_cells)
    summary["stiffness_usable"] = {"max_condition": lim.max_condition, **smap.summary()}
    figures["stiffness_map"] = plots.stiffness_map(smap, out, usable_label)
    home = settings.home
    e = study.extents
    h = resolutions[-1]
    top = design.slice_maps(g, lim, (home[1], home[2]), "z", home[4], (e["x"], e["y"]), h, PAPER_WRENCH)
    front = design.slice_maps(g, lim, (home[1], home[2]), "y", home[3], (e["x"], e["z"]), h, PAPER_WRENCH)
    figures["maps_top"] = plots.slice_maps(top, out, "maps_top.png", ("X (m)", "Y (m)"),
                                           f"slice Z = {home[4]} m at beta = {home[1]}, lambda = {home[2]} rad")
    figures["maps_front"] = plots.slice_maps(front, out, "maps_front.png", ("X (m)", "Z (m)"),
                                             f"slice Y = {home[3]} m at beta = {home[1]}, lambda = {home[2]} rad")
    summary["singular_in_top_slice_fraction"] = _fraction(top["condition"] > lim.max_condition, top["condition"])
    surfaces = paper_surfaces(g, lim)
    figures["construction"] = plots.construction(surfaces, study.grids[-1], out)
    summary["construction_points"] = int(sum(len(s.q) for s in surfaces))
    summary["construction_points_inside_W"] = _fraction_inside(g, lim, surfaces)
    traj = trajectory_study(g)
    figures["trajectory"] = plots.trajectory(traj, out)
    summary["trajectory_extremes"] = extremes(traj)
    mass, label = report_mass_model(settings)
    dyn = dynamics_study(g, mass, traj)
    figures["dynamics"] = plots.dynamics(dyn, out, label)
    summary["dynamics"] = {"mass_model": label, **dynamics_extremes(dyn)}
    summary["run_time_s"] = time.perf_counter() - t0
    (out / "report.json").write_text(json.dumps(summary, indent=2))
    (out / "report.md").write_text(_markdown(settings, summary, figures))
    return summary


def _fraction_inside(geom, limits, surfaces) -> float:
    """Share of the construction poses whose position the membership test puts in W (legs and alpha allowed 1e-9
    past the limits: the construction puts them exactly on the limits, where the feasible set is a point)."""
    from dataclasses import replace
    pts = np.vstack([s.points for s in surfaces])
    if not len(pts):
        return float("nan")
    loose = replace(limits, leg_min=limits.leg_min - 1e-9, leg_max=limits.leg_max + 1e-9,
                    alpha=(limits.alpha[0] - 1e-9, limits.alpha[1] + 1e-9))
    status, _ = ws.certify(geom, loose, pts)
    return float(np.mean(status == INSIDE))


def _fraction(mask, data) -> float:
    valid = np.isfinite(data)
    return float(mask[valid].sum() / max(1, valid.sum()))


def _clearance_text(c: dict) -> str:
    """The report's clearance bullets: the smallest clearance over the usable cells, its pair and where."""
    head = (f"* {c['cells']} usable cells (condition <= {c['max_condition']:g}, grid {c['grid_h_m'] * 100:.0f} cm), "
            "each at its witness pose (the membership test's first feasible orientation)")
    if c["min_m"] is None:
        return head + ": none"
    q = ", ".join(f"{x:.3f}" for x in c["q"])
    shares = ", ".join(f"{k} {100 * v:.1f} %" for k, v in c["pair_classes"].items())
    return "\n".join([head, f"* Smallest clearance: **{c['min_m'] * 1e3:.1f} mm between {c['pair'][0]} and "
                            f"{c['pair'][1]}** (negative: interpenetration) at q = [{q}]",
                      f"* Closest pair by class (share of the usable cells): {shares}",
                      "* clearance_map.png: the smallest clearance over Y and over Z, and the closest pair's class"])


def _stiffness_text(k: dict) -> str:
    """The report's stiffness bullets: the smallest and the median tip stiffness over the usable cells, and where."""
    head = (f"* {k['cells']} usable cells (condition <= {k['max_condition']:g}, grid {k['grid_h_m'] * 100:.0f} cm), "
            f"each at its witness pose, as for the clearance; {k['singular']} witnesses singular (left out)")
    if k["min_N_per_um"] is None:
        return head + ": none"
    q = ", ".join(f"{x:.3f}" for x in k["q"])
    p = ", ".join(f"{x:.3f}" for x in k["position"])
    u = ", ".join(f"{x:.3f}" for x in k["weakest_direction"])
    return "\n".join([head, f"* Smallest translational stiffness at the tool tip: **{k['min_N_per_um']:.3g} N/um** "
                            f"along ({u}) at o = ({p}) m, q = [{q}]",
                      f"* Median over the usable cells: **{k['median_N_per_um']:.3g} N/um**",
                      "* stiffness_map.png: the smallest over Y and over Z (N/um, log scale) and the cells' "
                      "distribution. The figure is min_translational_stiffness (no load; the smallest eigenvalue "
                      "of K_tool's translational block, the platform's turning held)"])


def _dynamics_table(d: dict) -> str:
    """Markdown table: largest |effort| without and with the mass model, and the mass model's share."""
    names = ("Fa1 (N)", "Fa2 (N)", "Fa3 (N)", "T_alpha (N m)", "T_lambda (N m)", "Fc (N)")
    rows = ["| max over the trajectory | " + " | ".join(names) + " |", "|---" * (len(names) + 1) + "|"]
    for key, label in (("static", "without mass model"), ("dynamic", "with mass model"),
                       ("mass_share", "mass model's share"), ("gravity", "gravity part"),
                       ("inertial", "inertial part")):
        rows.append(f"| {label} | " + " | ".join(f"{x:.4g}" for x in d[key]) + " |")
    return "\n".join(rows)


def _markdown(settings: Settings, s: dict, figures: dict) -> str:
    lim = settings.limits
    conv = "\n".join(f"| {c['h_m'] * 100:.0f} cm | {c['volume_m3']:.5f} |" for c in s["convergence"])
    ex = s["extents"]
    tr = s["trajectory_extremes"]
    fig = "\n\n".join(f"![{k}]({Path(p).name})" for k, p in figures.items())
    return f"""# 2SPS+UPU design report

Geometry L = {settings.geometry.base_side} m, l = {settings.geometry.platform_side} m; legs
[{lim.leg_min}, {lim.leg_max}] m; alpha {list(lim.alpha)}, beta {list(lim.beta)}, lambda {list(lim.lambda_)} rad.

## Reachable workspace W of o (above the base)

* Volume: **{s['volume_m3']:.4f} m^3 +- {s['volume_error_m3']:.4f} m^3** (finest grid: cells proved inside, each
  with a witness pose; error = change from the previous resolution plus the {s['undecided_cells']} cells that the
  certified branch and bound left undecided; its deeper pass settled {s['beta_refinement_cells']} cells).
* Extents: X {ex['x'][0]:.3f} .. {ex['x'][1]:.3f} m, Y {ex['y'][0]:.3f} .. {ex['y'][1]:.3f} m,
  Z {ex['z'][0]:.3f} .. {ex['z'][1]:.3f} m.
* Symmetry about O-YZ (the paper's claim): mismatch |W xor mirror(W)| / |W| = {s['symmetry_mismatch']:.2e}.

| grid | volume (m^3) |
|---|---|
{conv}

## The paper's construction (Section 6, Steps 1-13)

{s['construction_points']} poses solved for theta = 60, 75, 90, 135, 160 deg with r1 in {{r_min, r_max}}, r2 = r_max
(upper) or r_min (lower), r3 stepped by 5 cm and alpha over its limits (each pose solved exactly and checked by
IK); the membership test puts {100 * s['construction_points_inside_W']:.1f} % of them in W. These surfaces have legs
on their limits, so they run through W's boundary region, but they are a family of level sets, not W's boundary:
W itself comes from the exact membership test. See construction.png.

## Usable workspace (some feasible orientation with condition number <= threshold; grid {s['usable_grid_h_m'] * 100:.0f} cm)

""" + "\n".join(f"* condition <= {k}: {v:.4f} m^3" for k, v in s["usable_volume_m3"].items()) + f"""
* Fraction of W where no sampled feasible orientation reaches condition <= 1000: {s['never_better_than_1000_fraction']:.3f}
* In the top slice at the home orientation, {100 * s['singular_in_top_slice_fraction']:.1f} % of the reachable
  cells have condition > limits.max_condition: the singular hypersurface through alpha = lambda = 0 crosses W
  (the paper does not notice it; see the errata).

## Clearance over the usable workspace (the body model, docs/clearance.md)

""" + _clearance_text(s["clearance_usable"]) + """

## Tool-tip stiffness over the usable workspace (the lumped-spring model, docs/stiffness.md)

""" + _stiffness_text(s["stiffness_usable"]) + f"""

## Example trajectory (demo trajectory, 10 s, paper's load F = (-20, 30, 60) kN, T = (-300, -300, 1000) N m)

* Legs {tr['leg_length_m'][0]:.4f} .. {tr['leg_length_m'][1]:.4f} m; max |leg velocity| {tr['max_abs_leg_velocity_m_s']:.4f} m/s;
  max |leg acceleration| {tr['max_abs_leg_acceleration_m_s2']:.4f} m/s^2
* max |Fa| = {', '.join(f'{x / 1e3:.1f}' for x in tr['max_abs_Fa_N'])} kN; max |Fc| = {tr['max_abs_Fc_N'] / 1e3:.1f} kN;
  max |T_alpha| = {tr['max_abs_T_alpha_Nm'] / 1e3:.1f} kN m; max |T_lambda| = {tr['max_abs_T_lambda_Nm'] / 1e3:.1f} kN m
* Eq. 12c: max |Tc| = {tr['max_abs_Tc_Nm'] / 1e3:.1f} kN m, max |Tb| = {tr['max_abs_Tb_Nm'] / 1e3:.1f} kN m; true rod
  torsion max {tr['max_abs_rod_torsion_Nm'] / 1e3:.1f} kN m, largest bending moment {tr['max_bending_moment_Nm'] / 1e3:.1f} kN m
  (size the rod with these, not with Tc/Tb)
* Forward velocity/acceleration round trip: {tr['forward_velocity_round_trip_error']:.1e} / {tr['forward_acceleration_round_trip_error']:.1e}

## Inverse dynamics along the example trajectory ({s['dynamics']['mass_model']})

""" + _dynamics_table(s["dynamics"]) + f"""

The paper's 60 kN load dwarfs the machine's own weight and inertia along this slow trajectory: the mass model's
share is what the drives need on top of the statics (and all they need without an external load). See dynamics.png.

Run time {s['run_time_s']:.0f} s.

{fig}
"""
