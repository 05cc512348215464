"""The tool tip's stiffness over the usable workspace: the report's map (analysis.stiffness_map, its
summary and figure) and `upu5dof design`'s `stiffness` objective, each against stiffness() of every usable cell's
witness pose computed here one pose at a time (the single-pose path, not the batch)."""
import csv
import json
from pathlib import Path

import numpy as np
import pytest

from upu5dof_ros.analysis import design as adesign
from upu5dof_ros.analysis import workspace as ws
from upu5dof_ros.analysis.report import workspace_summary
from upu5dof_ros.analysis.stiffness_map import stiffness_map
from upu5dof_ros.cli import main
from upu5dof_ros.config import load_settings
from upu5dof_ros.core.stiffness import stiffness
from upu5dof_ros.sweep.evaluate import EvaluationJob, evaluate_design

RESOLUTION = (0.16, 0.08)


def config(tmp_path: Path, name: str, **groups) -> Path:
    path = tmp_path / name
    path.write_text(json.dumps({"/**": {"ros__parameters": groups}}))
    return path


def usable_witnesses(settings, resolution=RESOLUTION, options=ws.WorkspaceOptions()):
    """(grid, usable mask) as the report builds them: volume_study's levels, design.usable at max_condition."""
    study, _ = workspace_summary(settings, options, list(resolution))
    grid = study.grids[-1]
    mask, _ = adesign.usable(settings.geometry, settings.limits, grid, settings.limits.max_condition, options)
    return grid, mask


def single_pose_figures(settings, q):
    """min_translational_stiffness (N/m) and weakest direction of each pose, one stiffness() call each."""
    res = [stiffness(settings.geometry, settings.stiffness, settings.bodies.tool, x) for x in q]
    return np.array([r.min_translational_stiffness for r in res]), np.array([r.weakest_direction for r in res])


@pytest.fixture(scope="module")
def prototype():
    s = load_settings(None)
    grid, mask = usable_witnesses(s)
    return s, grid, mask


def test_map_summary_equals_single_pose_stiffness_of_every_witness(prototype, tmp_path):
    s, grid, mask = prototype
    smap = stiffness_map(s.geometry, s.stiffness, s.bodies.tool, grid, mask)
    q, pts = grid.witness[mask], grid.points()[mask]
    assert len(q) > 100
    k, u = single_pose_figures(s, q)
    assert np.all(k > 0.0) and smap.singular == 0
    np.testing.assert_allclose(smap.stiffness[mask], k, rtol=1e-9)
    assert np.all(np.isnan(smap.stiffness[~mask]))
    summary = smap.summary()
    assert summary["cells"] == len(q) and summary["grid_h_m"] == grid.h
    assert summary["min_N_per_um"] == pytest.approx(k.min() * 1e-6, rel=1e-9)
    # the mirror image of a cell about O-YZ has the same figure: the smallest may be at either of a pair
    j = int(np.flatnonzero(np.all(q == summary["q"], axis=1))[0])
    assert k[j] <= k.min() * (1 + 1e-9)
    assert summary["median_N_per_um"] == pytest.approx(np.median(k) * 1e-6, rel=1e-9)
    np.testing.assert_array_equal(summary["q"], q[j])
    np.testing.assert_array_equal(summary["position"], pts[j])
    np.testing.assert_allclose(summary["weakest_direction"], u[j], atol=1e-7)
    # the witness is at its cell: Xo = (E - Yo) tan(alpha), (Yo, Zo) of the pose
    E = s.geometry.E
    np.testing.assert_allclose([(E - q[j, 3]) * np.tan(q[j, 0]), q[j, 3], q[j, 4]], pts[j], atol=1e-9)
    # the projections: the smallest over Y and over Z, NaN exactly where no usable cell
    for along in (1, 2):
        proj = smap.projection(along)
        assert np.nanmin(proj) == pytest.approx(k[j], rel=1e-9)
        assert np.all(np.isnan(proj) == ~mask.any(axis=along))
        expected = np.where(mask, smap.stiffness, np.inf).min(axis=along)
        np.testing.assert_array_equal(proj[mask.any(axis=along)], expected[mask.any(axis=along)])
    import matplotlib.image as mpimg

    from upu5dof_ros.analysis import plots
    img = mpimg.imread(plots.stiffness_map(smap, tmp_path, "the usable workspace"))
    assert img.shape[0] > 200 and img.std() > 0.01


def test_an_empty_mask_has_no_figures(prototype):
    s, grid, mask = prototype
    smap = stiffness_map(s.geometry, s.stiffness, s.bodies.tool, grid, np.zeros_like(mask))
    assert smap.worst is None and smap.median is None and smap.singular == 0
    assert smap.summary() == {"cells": 0, "singular": 0, "grid_h_m": grid.h, "min_N_per_um": None,
                              "median_N_per_um": None}


def test_the_springs_scale_the_map(prototype):
    """The springs are the design's: halving every spring halves K, so the map; stiffer legs never lower a cell's
    figure and raise some (the drives R1, R4 do not enter it: alpha and lambda, the Z-X-Y angles of R, do not move
    with o, so their rows of J have no translational part)."""
    from dataclasses import replace
    s, grid, mask = prototype
    base = stiffness_map(s.geometry, s.stiffness, s.bodies.tool, grid, mask)
    half = replace(s.stiffness, leg_axial=tuple(x / 2 for x in s.stiffness.leg_axial),
                   rotary=tuple(x / 2 for x in s.stiffness.rotary), constraint=s.stiffness.constraint / 2)
    np.testing.assert_allclose(stiffness_map(s.geometry, half, s.bodies.tool, grid, mask).stiffness[mask],
                               base.stiffness[mask] / 2, rtol=1e-9)
    stiff = replace(s.stiffness, leg_axial=tuple(10 * x for x in s.stiffness.leg_axial))
    stiffer = stiffness_map(s.geometry, stiff, s.bodies.tool, grid, mask).stiffness[mask]
    assert np.all(stiffer >= base.stiffness[mask] * (1 - 1e-12)) and np.any(stiffer > 1.01 * base.stiffness[mask])
    drives = replace(s.stiffness, rotary=tuple(10 * x for x in s.stiffness.rotary))
    np.testing.assert_allclose(stiffness_map(s.geometry, drives, s.bodies.tool, grid, mask).stiffness[mask],
                               base.stiffness[mask], rtol=1e-9)


def test_design_stiffness_objective_is_the_smallest_tip_stiffness_of_the_usable_witnesses(capsys, tmp_path):
    """A 2-design grid over base_side with the stiffness objective (`upu5dof design`, the CSV) and evaluate_design
    with a stiffness variable: each value is the smallest single-pose stiffness() over design.usable's cells (the
    other usable search) at their witnesses, for that design's parameters."""
    spec = tmp_path / "spec.yaml"
    spec.write_text(json.dumps({"variables": {"geometry.base_side": [0.9, 1.1]}, "method": "grid", "grid": 2,
                                "objectives": {"volume": "max", "stiffness": "max"},
                                "resolution": list(RESOLUTION)}))
    assert main(["design", str(spec), "--out", str(tmp_path / "out"), "--workers", "1", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert r["designs"] == 2 and r["feasible"] == 2
    rows = list(csv.DictReader(open(tmp_path / "out" / "designs.csv", newline="")))
    assert list(rows[0]) == ["id", "geometry.base_side", "volume", "stiffness", "status", "reason", "seconds"]
    values = []
    for row in rows:
        side = float(row["geometry.base_side"])
        ds = load_settings(config(tmp_path, f"d{side}.yaml", geometry={"base_side": side}))
        grid, mask = usable_witnesses(ds)
        expected = single_pose_figures(ds, grid.witness[mask])[0].min()
        assert float(row["stiffness"]) == pytest.approx(expected, rel=1e-9) and expected > 0.0
        values.append(expected)
    assert values[0] != pytest.approx(values[1], rel=1e-3)          # the geometry changes it
    job = EvaluationJob(base={}, objectives=("stiffness",), constraints={}, resolution=RESOLUTION)
    out = evaluate_design({"stiffness.constraint": 5e7}, job)
    ds = load_settings(config(tmp_path, "soft.yaml", stiffness={"constraint": 5e7}))
    grid, mask = usable_witnesses(ds)
    assert out["status"] == "ok" and out["stiffness"] == pytest.approx(
        single_pose_figures(ds, grid.witness[mask])[0].min(), rel=1e-9)


def test_design_stiffness_without_usable_cells_is_infeasible_and_a_bad_sense_refused(capsys, tmp_path):
    job = EvaluationJob(base={"limits.max_condition": 1.5}, objectives=("stiffness",), constraints={},
                        resolution=RESOLUTION)
    out = evaluate_design({}, job)
    assert out["status"] == "infeasible" and out["stiffness"] is None
    assert "stiffness undefined" in out["reason"] and "no usable workspace cell" in out["reason"]
    spec = tmp_path / "bad.yaml"
    spec.write_text(json.dumps({"variables": {"geometry.base_side": [0.9, 1.1]}, "objectives": {"stiffness": "up"}}))
    assert main(["design", str(spec), "--out", str(tmp_path / "never")]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "objective stiffness must be max or min" in err, err
    assert not (tmp_path / "never").exists()
