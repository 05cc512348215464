"""Workspace analysis: inside verified by IK, outside by a dense independent search, a volume with a known answer,
symmetry, options, and headless figures and report."""
import json
from dataclasses import replace

import numpy as np
import pytest
from helpers import GEOM, independent_actuators, pose_elementary

from upu5dof_ros.analysis import design, plots
from upu5dof_ros.analysis import workspace as ws
from upu5dof_ros.analysis.report import write_report
from upu5dof_ros.config import load_settings
from upu5dof_ros.core.geometry import Geometry, Limits
from upu5dof_ros.core.inverse import actuator_positions, inverse_displacement
from upu5dof_ros.core.stiffness import stiffness

SETTINGS = load_settings()
LIM = SETTINGS.limits


@pytest.fixture(scope="module")
def coarse():
    return ws.compute_grid(GEOM, LIM, ws.bounding_box(GEOM, LIM), 0.06)


def dense_search(point, n=161, cone=None, lim=LIM):
    """Independent membership: every (beta, lambda) on an n x n grid, legs from elementary rotations (helpers),
    and with `cone` the angle of each leg from the base normal from the joint positions."""
    K = GEOM.E - point[1]
    alpha = np.arctan(point[0] / K)                 # Eq. 4c, |alpha| < pi/2 (K may be negative)
    if not lim.alpha[0] <= alpha <= lim.alpha[1]:
        return False
    B, L = np.meshgrid(np.linspace(*lim.beta, n), np.linspace(*lim.lambda_, n), indexing="ij")
    q = np.stack([np.full(B.size, alpha), B.ravel(), L.ravel(), np.full(B.size, point[1]),
                  np.full(B.size, point[2])], -1)
    legs = independent_actuators(GEOM, q)[:, :3]
    ok = np.all((legs >= lim.leg_min) & (legs <= lim.leg_max), axis=1)
    if cone is not None:
        ok &= np.all(leg_vectors(q)[..., 2] >= np.cos(cone) * legs, axis=1)
    return bool(np.any(ok))


def leg_vectors(q):
    """a_i - A_i (..., 3, 3) from elementary rotations (independent of the package's kernels)."""
    o_R = [pose_elementary(GEOM, x) for x in q]
    return np.array([[o + R @ GEOM.platform_joints[i] - GEOM.base_joints[i] for i in range(3)] for o, R in o_R])


def test_inside_points_have_valid_witnesses(coarse):
    q = coarse.witness[coarse.inside]
    pts = coarse.points()[coarse.inside]
    legs = actuator_positions(GEOM, q)[:, :3]
    assert len(q) > 500
    assert np.all(LIM.inside(q, legs))
    np.testing.assert_allclose(q[:, 3:], pts[:, 1:], atol=1e-12)
    np.testing.assert_allclose((GEOM.E - q[:, 3]) * np.tan(q[:, 0]), pts[:, 0], atol=1e-12)


def test_certified_outside_points_confirmed_by_dense_search(coarse):
    near = ws.dilate(coarse.inside) & ~coarse.inside
    pts = coarse.points()[near]
    status, wit = ws.certify(GEOM, LIM, pts)
    assert np.mean(status == 0) > 0.8
    rng = np.random.default_rng(90)
    out = pts[status == 0]
    for p in out[rng.choice(len(out), 60, replace=False)]:
        assert not dense_search(p), p
    q = wit[status == 1]
    assert np.all(LIM.inside(q, actuator_positions(GEOM, q)[:, :3]))


def test_regression_thin_feasible_set_missed_by_a_plain_grid(coarse):
    """Boundary positions whose feasible (beta, lambda) set is thinner than a 61 x 61 grid: a grid search says
    outside, a 961 x 961 one and the branch and bound say inside (the old membership needed a second pass)."""
    g = coarse
    inner = g.inside & ~np.logical_and.reduce([np.roll(g.inside, s, a) for a in range(3) for s in (-1, 1)])
    pts = g.points()[inner]
    thin = [p for p in pts[:400] if not dense_search(p, n=61)]
    assert len(thin) >= 1
    for p in thin[:3]:
        assert ws.classify(GEOM, LIM, p[None])[0][0] and dense_search(p, n=961)


def test_dense_search_agrees_on_inside_boundary_points(coarse):
    inner = coarse.inside & ~np.logical_and.reduce([np.roll(coarse.inside, s, a) for a in range(3) for s in (-1, 1)])
    pts = coarse.points()[inner]
    rng = np.random.default_rng(91)
    found = [dense_search(p, n=241) for p in pts[rng.choice(len(pts), 40, replace=False)]]
    assert np.mean(found) > 0.9          # a grid search can miss thin feasible sets; ours never needs luck


def test_volume_with_a_known_answer():
    """A point-like platform (l -> 0): W = {p : r_min <= |p - A_i| <= r_max, E - Yo > 0, z > 0}, whose volume an
    independent Monte Carlo estimate gives from distances alone."""
    geom = Geometry(1.0, 1e-6)
    lim = Limits(leg_min=1.0, leg_max=1.3, alpha=(-1.55, 1.55), beta=(-0.6, 0.6), lambda_=(-0.6, 0.6))
    grid = ws.compute_grid(geom, lim, ws.bounding_box(geom, lim), 0.02, ws.WorkspaceOptions(n_beta=5))
    rng = np.random.default_rng(92)
    box = np.array(ws.bounding_box(geom, lim))
    n = 2_000_000
    p = box[:, 0] + rng.random((n, 3)) * (box[:, 1] - box[:, 0])
    d = np.linalg.norm(p[:, None, :] - geom.base_joints, axis=-1)
    ok = np.all((d >= 1.0) & (d <= 1.3), axis=1) & (np.abs(np.arctan(p[:, 0] / (geom.E - p[:, 1]))) <= 1.55)
    v_mc = ok.mean() * np.prod(box[:, 1] - box[:, 0])
    sigma = np.sqrt(ok.mean() * (1 - ok.mean()) / n) * np.prod(box[:, 1] - box[:, 0])
    assert grid.volume == pytest.approx(v_mc, abs=0.02 * v_mc + 3 * sigma)


def test_symmetry_about_oyz(coarse):
    assert coarse.symmetry_mismatch() == 0.0
    lopsided = replace(LIM, lambda_=(-0.6, 0.1))
    g = ws.compute_grid(GEOM, lopsided, ws.bounding_box(GEOM, LIM), 0.06)
    assert g.symmetry_mismatch() > 0.01           # the mirror maps lambda to -lambda


def test_tilt_and_cone_limits_shrink_w_and_hold_at_the_witness(coarse):
    opts = ws.WorkspaceOptions(max_tilt=np.radians(10), cone_limit=np.radians(30))
    g = ws.compute_grid(GEOM, LIM, ws.bounding_box(GEOM, LIM), 0.09, opts)
    assert 0 < g.volume < 0.8 * coarse.volume
    q = g.witness[g.inside]
    assert np.all(np.cos(q[:, 1]) * np.cos(q[:, 2]) >= np.cos(np.radians(10)) - 1e-12)
    legs = independent_actuators(GEOM, q)[:, :3]
    assert np.all(leg_vectors(q)[..., 2] >= np.cos(np.radians(30)) * legs - 1e-12)


def test_cone_limit_outside_is_proved_and_confirmed_by_dense_search(coarse):
    """The cone limit is certified like the leg limits: positions proved outside under a 40 deg cone have no
    feasible (beta, lambda) in an independent dense search either, and inside ones have a witness."""
    cone = np.radians(40)
    near = ws.dilate(coarse.inside) & coarse.inside
    pts = coarse.points()[near]
    status, wit = ws.certify(GEOM, LIM, pts, ws.WorkspaceOptions(cone_limit=cone))
    assert np.sum(status == 0) > 20 and np.sum(status == 1) > 20
    rng = np.random.default_rng(94)
    out = pts[status == 0]
    for p in out[rng.choice(len(out), 25, replace=False)]:
        assert not dense_search(p, n=121, cone=cone), p


def test_usable_workspace_is_inside_and_conditioned(coarse):
    mask, cond = design.usable(GEOM, LIM, coarse, 100.0)
    assert mask.sum() > 0 and np.all(coarse.inside[mask]) and np.all(cond[mask] <= 100.0)


def test_plots_headless(coarse, tmp_path):
    import matplotlib.image as mpimg
    for path in (plots.workspace_3d(coarse, tmp_path), plots.workspace_views(coarse, tmp_path)):
        img = mpimg.imread(path)
        assert img.shape[0] > 200 and img.std() > 0.01      # a real picture, not a blank canvas


def test_regression_trajectory_xo_uses_the_geometry():
    """Regression: the trajectory plot's Xo used E = 1/sqrt(3) (the prototype) for any geometry."""
    from upu5dof_ros.analysis.trajectory import trajectory_study
    geom = Geometry(2.0, 0.5)
    study = trajectory_study(geom, n=21)
    q = study["q"]
    np.testing.assert_allclose(study["o"][:, 0], (geom.E - q[:, 3]) * np.tan(q[:, 0]), atol=1e-12)
    assert np.max(np.abs(study["o"][:, 0] - (1 / np.sqrt(3) - q[:, 3]) * np.tan(q[:, 0]))) > 1e-3


def test_report_small(tmp_path):
    summary = write_report(SETTINGS, tmp_path, resolutions=(0.08, 0.06), workers=1)
    text = (tmp_path / "report.md").read_text()
    assert "Reachable workspace" in text and "trajectory.png" in text
    data = json.loads((tmp_path / "report.json").read_text())
    assert data["volume_m3"] == pytest.approx(summary["volume_m3"]) and data["volume_m3"] > 0.3
    assert data["trajectory_extremes"]["forward_velocity_round_trip_error"] < 1e-9
    for name in ("workspace_3d", "workspace_views", "maps_top", "maps_front", "trajectory", "dynamics",
                 "clearance_map", "stiffness_map"):
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000
    c = data["clearance_usable"]                              # test_clearance_cli checks the map's values
    assert "Clearance over the usable workspace" in text and c["cells"] > 0 and len(c["pair"]) == 2
    assert np.isfinite(c["min_m"]) and f"{c['min_m'] * 1e3:.1f} mm between {c['pair'][0]}" in text
    k = data["stiffness_usable"]                              # test_stiffness_map checks the map's values
    assert "Tool-tip stiffness over the usable workspace" in text and k["cells"] == c["cells"]
    one = stiffness(SETTINGS.geometry, SETTINGS.stiffness, SETTINGS.bodies.tool, k["q"])  # its witness, one pose
    assert k["min_N_per_um"] == pytest.approx(one.min_translational_stiffness * 1e-6, rel=1e-9)
    assert k["median_N_per_um"] > k["min_N_per_um"] and f"**{k['min_N_per_um']:.3g} N/um**" in text
    d = data["dynamics"]                                      # no masses configured: the shipped example is used
    assert "EXAMPLE" in d["mass_model"] and "Inverse dynamics along the example trajectory" in text
    # without the mass model the efforts are the statics of the trajectory study (another path: core.statics)
    assert d["static"] == pytest.approx(data["trajectory_extremes"]["max_abs_Fa_N"]
                                        + [data["trajectory_extremes"]["max_abs_T_alpha_Nm"],
                                           data["trajectory_extremes"]["max_abs_T_lambda_Nm"],
                                           data["trajectory_extremes"]["max_abs_Fc_N"]], rel=1e-9)
    assert min(d["gravity"][:3]) > 50.0 and max(d["inertial"]) > 0.0   # the legs carry the machine's weight


def test_cli_workspace_json(capsys):
    from upu5dof_ros.cli import main
    assert main(["workspace", "--resolution", "0.12", "0.09", "--leg-max", "1.25", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    for key in ("volume_m3", "volume_error_m3", "extents", "symmetry_mismatch"):
        assert key in r
    assert r["volume_m3"] > 0


def test_paper_construction_poses_are_exact(coarse):
    from upu5dof_ros.analysis.construction import solve_points
    theta = np.radians(90.0)
    q = np.vstack([solve_points(GEOM, LIM, a, 1.0, 1.3, r3, theta) for a in (-0.3, 0.0, 0.2) for r3 in (1.05, 1.2)])
    assert len(q) >= 4
    ik = inverse_displacement(GEOM, q)
    for k in range(len(q)):
        r3 = ik.legs[k, 2]
        assert ik.legs[k, 0] == pytest.approx(1.0, abs=1e-9) and ik.legs[k, 1] == pytest.approx(1.3, abs=1e-9)
        assert min(abs(r3 - 1.05), abs(r3 - 1.2)) < 1e-9
        cos_theta = ik.delta[k, 1] @ ik.R[k][:, 1]                 # angle between r2 and the platform y axis
        assert np.degrees(np.arccos(cos_theta)) == pytest.approx(90.0, abs=1e-6)
    assert np.all((ik.legs >= LIM.leg_min - 1e-9) & (ik.legs <= LIM.leg_max + 1e-9))     # legs at the limits
    assert np.all((q[:, 1] >= LIM.beta[0]) & (q[:, 1] <= LIM.beta[1]) & (q[:, 2] >= LIM.lambda_[0])
                  & (q[:, 2] <= LIM.lambda_[1]))


def test_regression_positions_beyond_the_r1_axis_belong_to_w():
    """Regression: membership first required E - Yo > 0 and dropped valid poses with o beyond the R1 axis (found
    through the paper's construction). Every construction pose must be a member (legs on their limits: 1e-9 m)."""
    from upu5dof_ros.analysis.construction import solve_points
    q = np.vstack([solve_points(GEOM, LIM, a, 1.3, 1.0, r3, np.radians(60.0)) for a in (-0.5, -0.2, 0.3)
                   for r3 in (1.0, 1.1, 1.2)])
    assert np.any(q[:, 3] > GEOM.E)                   # some lie beyond the R1 axis
    pts = np.column_stack([(GEOM.E - q[:, 3]) * np.tan(q[:, 0]), q[:, 3], q[:, 4]])
    loose = replace(LIM, leg_min=LIM.leg_min - 1e-9, leg_max=LIM.leg_max + 1e-9)
    status, _ = ws.certify(GEOM, loose, pts)
    assert np.all(status != 0)                        # never proved outside
    assert np.mean(status == 1) > 0.9                 # and found (legs exactly on limits make thin sets)


def test_min_leg_distance_shrinks_w_and_holds_at_the_witness(coarse):
    opts = ws.WorkspaceOptions(min_leg_distance=0.5, n_beta=21)
    g = ws.compute_grid(GEOM, LIM, ws.bounding_box(GEOM, LIM), 0.12, opts)
    free = ws.compute_grid(GEOM, LIM, ws.bounding_box(GEOM, LIM), 0.12, ws.WorkspaceOptions(n_beta=21))
    assert 0 < g.volume < 0.95 * free.volume
    q = g.witness[g.inside]
    ik = inverse_displacement(GEOM, q)
    # independent distance: dense samples along both leg axes
    t = np.linspace(0, 1, 201)
    for i, j in ((0, 1), (0, 2), (1, 2)):
        P = GEOM.base_joints[i] + t[:, None, None] * (ik.a[:, i] - GEOM.base_joints[i])      # (201, n, 3)
        Q = GEOM.base_joints[j] + t[:, None, None] * (ik.a[:, j] - GEOM.base_joints[j])
        d = np.linalg.norm(P[:, None] - Q[None], axis=-1).min(axis=(0, 1))
        assert np.all(d >= 0.5 - 1e-3)


def test_segment_distance_against_brute_force():
    rng = np.random.default_rng(93)
    p0, p1, q0, q1 = (rng.normal(size=(300, 3)) for _ in range(4))
    t = np.linspace(0, 1, 401)
    P = p0 + t[:, None, None] * (p1 - p0)
    Q = q0 + t[:, None, None] * (q1 - q0)
    brute = np.linalg.norm(P[:, None] - Q[None], axis=-1).min(axis=(0, 1))
    d = ws.segment_distance(p0, p1, q0, q1)
    assert np.all(d <= brute + 1e-12) and np.all(brute - d < 2e-2)
