"""The clearance model on the command line: `inverse` and `forward` report each pose's clearance (checked
against coal through the independent oracles of clearance_oracles) and warn below limits.min_clearance like a pose
outside the limits; `plan` refuses a path through a collision at its first s; `workspace --clearance` is the
workspace filtered at the witness poses; the report's clearance map; `design`'s clearance constraint and
min_clearance objective."""
import json
import re
from pathlib import Path

import numpy as np
import pytest
from clearance_oracles import CoalScene, segment_segment_brute
from helpers import independent_actuators

from upu5dof_ros.analysis import design as adesign
from upu5dof_ros.analysis import workspace as ws
from upu5dof_ros.analysis.clearance_map import clearance_map, pair_class
from upu5dof_ros.analysis.report import workspace_summary
from upu5dof_ros.cli import main
from upu5dof_ros.config import load_settings
from upu5dof_ros.core.clearance import Clearance, clearance_batch, collision_reason
from upu5dof_ros.core.planning.path import spline_path
from upu5dof_ros.sweep.evaluate import EvaluationJob, evaluate_design

ROOT = Path(__file__).resolve().parent.parent
HOME = np.array([0.15, 0.0, 0.2, 0.0, 1.1])
#: A long fat spindle: about 1 in 11 poses inside the limits collides with a leg (helper notes).
LONG_SPINDLE = {"spindle_length": 0.45, "spindle_radius": 0.08}


def config(tmp_path: Path, name="c.yaml", **groups) -> Path:
    """A --config file: {group: {key: value}} under /**: ros__parameters (JSON is YAML)."""
    path = tmp_path / name
    path.write_text(json.dumps({"/**": {"ros__parameters": groups}}))
    return path


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *args):
    code, out, err = run(capsys, *args, "--json")
    assert code == 0, err
    return json.loads(out)


def coal_distances(settings, q) -> dict:
    """{pair: distance} of every checked pair from coal at the oracle's placement of the bodies at pose q."""
    scene = CoalScene(settings.geometry, settings.bodies)
    scene.update(q)
    return {pair: scene.distance(*pair)[0] for pair in settings.bodies.pair_names}


def coal_clearance(settings, q):
    """(smallest distance, a pair at it) over the checked pairs (coal)."""
    d = coal_distances(settings, q)
    pair = min(d, key=d.get)
    return d[pair], pair


def assert_clearance(c: dict, settings, q):
    """The reported clearance is coal's smallest over the pairs, and the reported pair is at that distance (pairs
    can tie: the three rods are all e from a spindle through o)."""
    d = coal_distances(settings, q)
    assert c["distance"] == pytest.approx(min(d.values()), abs=1e-7)
    assert d[tuple(c["pair"])] == pytest.approx(c["distance"], abs=1e-7)


def test_inverse_reports_the_clearance_its_pair_and_points(capsys):
    settings = load_settings()
    rng = np.random.default_rng(270)
    for q in [HOME, *(HOME + rng.uniform(-1, 1, (4, 5)) * [0.3, 0.3, 0.3, 0.1, 0.1])]:
        r = run_json(capsys, "inverse", "--q", *q)
        c = r["clearance"]
        assert set(c) == {"distance", "pair", "points"} and "pose" in r and "warnings" in r   # old keys kept
        assert_clearance(c, settings, q)
        p1, p2 = np.array(c["points"])
        assert np.linalg.norm(p1 - p2) == pytest.approx(abs(c["distance"]), abs=1e-9)   # base frame, on the bodies
        assert c["distance"] > settings.limits_min_clearance and not any("clearance" in w for w in r["warnings"])
    c = run_json(capsys, "inverse", "--q", *HOME)["clearance"]
    code, out, _ = run(capsys, "inverse", "--q", *HOME)
    assert code == 0 and f"\nclearance: {c['distance'] * 1e3:.3f} mm between {c['pair'][0]} and {c['pair'][1]}\n" in out


def test_forward_gives_each_mode_its_clearance(capsys):
    settings = load_settings()
    acts = independent_actuators(settings.geometry, HOME)
    r = run_json(capsys, "forward", "--actuators", *acts)
    assert any(np.max(np.abs(np.array(s["q"]) - HOME)) < 1e-9 for s in r["solutions"])
    for k, s in enumerate(r["solutions"]):
        assert {"q", "upright", "position", "quaternion_xyzw", "condition_number", "within_limits"} <= set(s)
        if s["upright"]:
            assert_clearance(s["clearance"], settings, np.array(s["q"]))
        else:                          # a flipped mode is outside the (alpha, beta, ...) parametrisation
            assert s["clearance"] is None
            assert any(w.startswith(f"solution {k}: clearance not computed") for w in r["warnings"])
    code, out, _ = run(capsys, "forward", "--actuators", *acts)
    assert code == 0 and out.count("    clearance: ") == len(r["solutions"])


@pytest.mark.parametrize("command", ["inverse", "forward"])
def test_a_collision_is_a_warning_naming_the_pair_like_the_limits(capsys, tmp_path, command):
    """Outside the limits is a warning (exit 0), so a pose below limits.min_clearance is one too, with the text of
    core.clearance.collision_reason; limits.check_clearance false: no warning, the clearance still reported."""
    fat = config(tmp_path, bodies={"spindle_radius": 0.35})          # the rods reach 0.327 m from the axis
    settings = load_settings(fat)
    args = ["--q", *HOME] if command == "inverse" else ["--actuators", *independent_actuators(settings.geometry,
                                                                                              HOME)]
    r = run_json(capsys, command, *args, "--config", fat)
    entry = r if command == "inverse" else next(s for s in r["solutions"]
                                                if np.max(np.abs(np.array(s["q"]) - HOME)) < 1e-9)
    c = entry["clearance"]
    assert_clearance(c, settings, HOME)
    assert c["distance"] < 0.0 and c["pair"][1] == "spindle" and re.match(r"r\d_rod", c["pair"][0])
    reason = collision_reason(Clearance(c["distance"], tuple(c["pair"]), np.array(c["points"])), 0.005)
    assert reason.endswith("below limits.min_clearance 5 mm") and "interpenetrate" in reason
    assert any(w.endswith(reason) for w in r["warnings"])
    code, out, err = run(capsys, command, *args, "--config", fat)
    assert code == 0 and err == "" and f"warning: {'' if command == 'inverse' else 'solution '}" in out
    assert any(line.startswith("warning: ") and line.endswith(reason) for line in out.splitlines())
    off = config(tmp_path, "off.yaml", bodies={"spindle_radius": 0.35}, limits={"check_clearance": False})
    r = run_json(capsys, command, *args, "--config", off)
    assert not any("min_clearance" in w for w in r["warnings"])
    entry = r if command == "inverse" else next(s for s in r["solutions"]
                                                if np.max(np.abs(np.array(s["q"]) - HOME)) < 1e-9)
    assert entry["clearance"]["distance"] == c["distance"]


def test_a_leg_of_zero_length_never_crashes(capsys):
    g = load_settings().geometry
    code, out, err = run(capsys, "inverse", "--q", 0, 0, 0, g.E - g.e, 0)       # a2 = A2: r2 = 0
    assert code == 2 and out == "" and err.count("\n") == 1 and "leg length" in err
    r = run_json(capsys, "inverse", "--q", 0, 0, 0, g.E - g.e, 1e-8)           # r2 = 1e-8 m: computed
    assert r["clearance"] is None or np.isfinite(r["clearance"]["distance"])


def test_plan_through_a_collision_is_refused_at_its_first_s(capsys, tmp_path):
    """docs/plan_example.yaml with a spindle of radius 0.3 m, 0.45 m long: clear at the start (the rods are e =
    0.346 m from the spindle's axis), a rod comes within 5 mm of it mid-path. One stderr line naming the pair and
    s, exit 2; the distance there and before it from coal and a brute-force segment distance."""
    fat = config(tmp_path, bodies={"spindle_radius": 0.3, "spindle_length": 0.45})
    settings = load_settings(fat)
    example = ROOT / "docs" / "plan_example.yaml"
    code, out, err = run(capsys, "plan", example, "--config", fat)
    assert code == 2 and out == "" and err.count("\n") == 1
    m = re.match(r"upu5dof: error: path refused at s = ([\d.]+): clearance: ([\d.]+) mm between (r\d_(?:rod|cylinder)) "
                 r"and spindle, below limits\.min_clearance 5 mm", err)
    assert m, err
    s, reported, body = float(m.group(1)), float(m.group(2)) * 1e-3, m.group(3)
    import yaml
    path = spline_path(yaml.safe_load(example.read_text())["waypoints"])
    assert 0.0 < s < path.length
    scene = CoalScene(settings.geometry, settings.bodies)
    placed = scene.update(path.q(s))
    d = scene.distance(body, "spindle")[0]
    assert d == pytest.approx(reported, abs=2e-6) and d < settings.limits_min_clearance
    a, b = placed[body], placed["spindle"]
    brute = np.sqrt(segment_segment_brute(a.core[0], a.core[1], b.core[0], b.core[1])) - a.radius - b.radius
    assert brute == pytest.approx(d, abs=1e-6)
    for x in np.linspace(0.0, s - 0.05, 25):                        # clear before it
        assert coal_clearance(settings, path.q(x))[0] >= settings.limits_min_clearance
    off = config(tmp_path, "off.yaml", bodies={"spindle_radius": 0.3, "spindle_length": 0.45},
                 limits={"check_clearance": False})
    assert run(capsys, "plan", example, "--config", off, "--json")[0] == 0


@pytest.fixture(scope="module")
def long_spindle(tmp_path_factory):
    """The long fat spindle's settings, its --config and the unfiltered grid at 8 cm (as volume_study's one level:
    the undecided cells certified)."""
    cfg = config(tmp_path_factory.mktemp("ws"), bodies=LONG_SPINDLE)
    s = load_settings(cfg)
    grid = ws.compute_grid(s.geometry, s.limits, ws.bounding_box(s.geometry, s.limits), 0.08)
    return s, cfg, grid


def test_workspace_clearance_is_the_share_of_clear_witnesses(capsys, long_spindle):
    s, cfg, grid = long_spindle
    args = ("workspace", "--config", cfg, "--resolution", 0.08)
    free = run_json(capsys, *args)
    assert free["volume_m3"] == pytest.approx(grid.volume, rel=1e-12) and "min_clearance_m" not in free
    d = clearance_batch(s.geometry, s.bodies, grid.witness[grid.inside]).distance
    for m in (0.0, 0.005, 0.05):
        r = run_json(capsys, *args, "--clearance", m)
        assert r["min_clearance_m"] == m
        assert r["volume_m3"] == pytest.approx(np.sum(d >= m) * grid.h**3, rel=1e-12)
        assert r["volume_m3"] < 0.99 * free["volume_m3"]
    assert run_json(capsys, *args, "--clearance", -10)["volume_m3"] == free["volume_m3"]
    # coal agrees on a few witnesses removed and kept at 5 mm
    rng = np.random.default_rng(271)
    q = grid.witness[grid.inside]
    for k in rng.choice(np.flatnonzero(d < 0.005), 4, replace=False):
        assert coal_clearance(s, q[k])[0] < 0.005 + 1e-7
    for k in rng.choice(np.flatnonzero(d >= 0.005), 4, replace=False):
        assert coal_clearance(s, q[k])[0] >= 0.005 - 1e-7
    both = run_json(capsys, *args, "--clearance", 0.005, "--min-leg-distance", 0.3)
    axes = run_json(capsys, *args, "--min-leg-distance", 0.3)
    assert 0 < both["volume_m3"] <= min(axes["volume_m3"], np.sum(d >= 0.005) * grid.h**3)
    assert axes["volume_m3"] < free["volume_m3"]                # the axes-only proxy still applies
    code, out, err = run(capsys, *args, "--clearance", "nan")
    assert code == 2 and out == "" and err.count("\n") == 1 and "finite distance" in err


def test_workspace_help_names_both_interference_options(capsys):
    with pytest.raises(SystemExit):
        main(["workspace", "--help"])
    text = "".join(capsys.readouterr().out.split())           # argparse wraps at hyphens too
    assert "--clearanceM" in text and "axes-onlyproxy" in text and "--min-leg-distance" in text


def test_clearance_map_of_the_usable_workspace(long_spindle, tmp_path):
    """The report's map: the smallest clearance over the usable cells' witnesses, its pair (coal agrees), the
    projections' minima, the class shares, and a real picture."""
    import matplotlib.image as mpimg

    from upu5dof_ros.analysis import plots
    s, _, grid = long_spindle
    mask, _ = adesign.usable(s.geometry, s.limits, grid, s.limits.max_condition)
    cmap = clearance_map(s.geometry, s.bodies, grid, mask)
    q = grid.witness[mask]
    d = np.array([coal_clearance(s, x)[0] for x in q[:: max(1, len(q) // 60)]])
    assert cmap.worst.distance <= d.min() + 1e-7
    k = np.flatnonzero(mask.ravel())[np.nanargmin(cmap.distance.ravel()[mask.ravel()])]
    worst_q = grid.witness.reshape(-1, 5)[k]
    assert_clearance(cmap.worst.as_dict(), s, worst_q)
    np.testing.assert_array_equal(cmap.worst_q, worst_q)
    front, cls = cmap.projection(1)
    assert np.nanmin(front) == cmap.worst.distance and np.all((cls >= 0) == np.isfinite(front))
    assert np.all(np.isnan(front) == ~mask.any(axis=1))
    summary = cmap.summary()
    assert summary["cells"] == int(mask.sum()) and summary["pair"] == list(cmap.worst.pair)
    assert sum(summary["pair_classes"].values()) == pytest.approx(1.0)
    assert pair_class(("r1_cylinder", "spindle")) == "cylinder-spindle" == pair_class(("r3_cylinder", "spindle"))
    img = mpimg.imread(plots.clearance_map(cmap, tmp_path, "the usable workspace", s.limits_min_clearance))
    assert img.shape[0] > 200 and img.std() > 0.01


def test_design_clearance_constraint_and_min_clearance_objective(capsys, tmp_path, long_spindle):
    """A 2-design grid with the clearance constraint and the min_clearance objective on the long spindle: each
    row's volume is `upu5dof workspace --clearance` for its parameters, its min_clearance the smallest clearance
    over design.usable's cells (the other usable search) of that workspace, so >= the constraint."""
    s, cfg, _ = long_spindle
    spec = tmp_path / "spec.yaml"
    spec.write_text(json.dumps({"variables": {"geometry.base_side": [0.9, 1.1]}, "method": "grid", "grid": 2,
                                "objectives": {"volume": "max", "min_clearance": "max"},
                                "constraints": {"clearance": 0.005}, "resolution": [0.16, 0.08]}))
    r = run_json(capsys, "design", spec, "--config", cfg, "--out", tmp_path / "out", "--workers", 1)
    assert r["designs"] == 2 and r["feasible"] == 2
    import csv
    rows = list(csv.DictReader(open(tmp_path / "out" / "designs.csv", newline="")))
    assert list(rows[0]) == ["id", "geometry.base_side", "volume", "min_clearance", "clearance", "status", "reason",
                             "seconds"]
    for row in rows:
        side = float(row["geometry.base_side"])
        design_cfg = config(tmp_path, f"d{side}.yaml", bodies=LONG_SPINDLE, geometry={"base_side": side})
        w = run_json(capsys, "workspace", "--config", design_cfg, "--resolution", 0.16, 0.08, "--clearance", 0.005)
        assert float(row["volume"]) == w["volume_m3"] and float(row["clearance"]) == 0.005
        ds = load_settings(design_cfg)
        options = ws.WorkspaceOptions(min_clearance=0.005, bodies=ds.bodies)
        study, _ = workspace_summary(ds, options, [0.16, 0.08])
        g = study.grids[-1]
        mask, _ = adesign.usable(ds.geometry, ds.limits, g, ds.limits.max_condition, options)
        expected = clearance_batch(ds.geometry, ds.bodies, g.witness[mask]).distance.min()
        assert float(row["min_clearance"]) == pytest.approx(expected, abs=1e-12) and expected >= 0.005


def test_design_clearance_holds_the_task_poses_and_bad_values_are_refused(capsys, tmp_path):
    job = EvaluationJob(base={"bodies.spindle_radius": 0.35}, objectives=("peak_effort",),
                        constraints={"clearance": 0.005}, resolution=(0.16, 0.08),
                        task_poses=np.array([HOME]), task_wrench=np.zeros(6))
    r = evaluate_design({}, job)
    assert r["status"] == "infeasible" and "1 of 1 task poses unreachable" in r["reason"]
    assert re.search(r"clearance: r\d_rod and spindle interpenetrate by [\d.]+ mm, below the constraint clearance "
                     r"5 mm", r["reason"]), r["reason"]
    assert evaluate_design({}, EvaluationJob(**{**job.__dict__, "constraints": {}}))["status"] == "ok"
    for constraints, objectives, match in (({"clearance": -0.01}, {"volume": "max"}, "clearance must be >= 0 m"),
                                           ({"clearance": "x"}, {"volume": "max"}, "must be a finite number"),
                                           ({}, {"min_clearance": "up"}, "must be max or min")):
        spec = tmp_path / "bad.yaml"
        spec.write_text(json.dumps({"variables": {"geometry.base_side": [0.9, 1.1]}, "objectives": objectives,
                                    "constraints": constraints}))
        code, out, err = run(capsys, "design", spec, "--out", tmp_path / "never")
        assert code == 2 and out == "" and err.count("\n") == 1 and match in err, err
        assert not (tmp_path / "never").exists()
