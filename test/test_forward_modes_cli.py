"""`upu5dof forward`: the modes upright and above the base first, which of them a floor-standing
machine can reach (upright, the platform above the base: Zo > 0), and the same warnings on the calibrated machine
(limits, condition and clearance at each mode's equivalent nominal pose) as on the nominal one."""
import json

import numpy as np
import pytest
import yaml
from helpers import GEOM, Q_STAR, independent_actuators, pose_elementary, random_poses

from upu5dof_ros import cli_calibrate
from upu5dof_ros.cli import forward_report, main
from upu5dof_ros.cli_calibrate import calibrated_file
from upu5dof_ros.cli_modes import NO_EQUIVALENT
from upu5dof_ros.config import load_settings
from upu5dof_ros.core.calibration import parameters as table
from upu5dof_ros.core.calibration.model import CalibratedModel
from upu5dof_ros.core.clearance import ClearanceModel

ISSUE = [1.15, 1.2, 1.1, 0.1, 0.2]              # the issue's example: one mode inside the limits, 1.04 m below
LONG = [float(x) for x in independent_actuators(GEOM, Q_STAR)]     # r3 = 1.3157 m > leg_max 1.3 m


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    assert code == 0, err
    return out


def inside(q, act, limits=load_settings().limits) -> bool:
    """Within the limits, from the numbers (legs are the actuators, beta from q), condition aside."""
    return bool(all(limits.leg_min <= r <= limits.leg_max for r in act[:3]) and
                limits.alpha[0] <= act[3] <= limits.alpha[1] and limits.lambda_[0] <= act[4] <= limits.lambda_[1]
                and limits.beta[0] <= q[1] <= limits.beta[1])


def check_order(sols, zo):
    """Upright above the base, upright below, flipped; floor-standing = the first group."""
    group = [0 if s["upright"] and z > 0 else 1 if s["upright"] else 2 for s, z in zip(sols, zo)]
    assert group == sorted(group), group
    return [k for k, g in enumerate(group) if g == 0]


def test_the_issue_example_lists_the_reachable_mode_first_and_notes_the_one_below(capsys):
    r = json.loads(run(capsys, "forward", "--actuators", *ISSUE, "--json"))
    sols = r["solutions"]
    zo = [pose_elementary(GEOM, np.array(s["q"]))[0][2] for s in sols]
    assert r["floor_standing"] == check_order(sols, zo) == [0]
    assert [s["above_base"] for s in sols] == [z > 0 for z in zo]
    assert [s["within_limits"] for s in sols] == [inside(s["q"], ISSUE) for s in sols]
    (low,) = [k for k, s in enumerate(sols) if s["within_limits"]]         # the issue's mode, 1.04 m down
    assert zo[low] == pytest.approx(-1.0407, abs=1e-4) and low not in r["floor_standing"]
    assert f"solution {low}: the platform is 1.04 m below the base (Zo = -1.04067 m): a floor-standing machine " \
           "cannot reach it" in r["warnings"]
    assert not any("below the base" in w for w in r["warnings"] if w.startswith("solution 0:"))
    for s in sols:                                  # the keys of before, extended
        assert {"q", "upright", "position", "quaternion_xyzw", "condition_number", "within_limits",
                "clearance", "above_base"} <= set(s)
    out = run(capsys, "forward", "--actuators", *ISSUE)
    assert "upright above the base first" in out and out.count("(below the base)") == 2
    assert f"floor-standing (upright, platform above the base: Zo > 0): 0; within the limits: {low}" in out


def test_random_poses_are_found_and_ordered():
    settings = load_settings()
    rng = np.random.default_rng(29)
    for q in random_poses(rng, 20):
        act = independent_actuators(GEOM, q)
        r = forward_report(settings, act)
        sols = r["solutions"]
        zo = [pose_elementary(GEOM, np.array(s["q"]))[0][2] if s["upright"] else s["position"][2] for s in sols]
        assert r["floor_standing"] == check_order(sols, zo)
        hit = [k for k, s in enumerate(sols) if np.max(np.abs(np.array(s["q"]) - q)) < 1e-9]
        assert len(hit) == 1 and hit[0] in r["floor_standing"]          # random_poses have Zo >= 0.9 m
        for k, s in enumerate(sols):
            note = any(w.startswith(f"solution {k}: the platform is") for w in r["warnings"])
            assert note == (s["upright"] and not s["above_base"])
            assert s["within_limits"] == (inside(s["q"], act) and s["condition_number"] <= 1000.0)


@pytest.fixture()
def calibrated(tmp_path):
    model = CalibratedModel(GEOM, 3e-4 * np.random.default_rng(7).standard_normal(table.SIZE))
    path = tmp_path / "cal.yaml"
    path.write_text(yaml.safe_dump(calibrated_file(None, model)))
    return path


def per_mode(r):
    """{mode index: set of its warnings without the 'solution k: ' prefix}."""
    out = {k: set() for k in range(len(r["solutions"]))}
    for w in r["warnings"]:
        if w.startswith("solution "):
            k, _, text = w[len("solution "):].partition(": ")
            out[int(k)].add(text)
    return out


@pytest.mark.parametrize("act", [ISSUE, LONG, [1.0572, 1.1253, 1.2058, 0.15, 0.2]])
def test_the_calibrated_machine_warns_the_same_way(capsys, calibrated, act):
    nominal = json.loads(run(capsys, "forward", "--actuators", *act, "--json"))
    cal = json.loads(run(capsys, "forward", "--actuators", *act, "--config", calibrated, "--json"))
    assert cal["calibrated"] and len(cal["solutions"]) == len(nominal["solutions"])
    zo = [s["equivalent_q"][4] for s in cal["solutions"]]
    assert cal["floor_standing"] == check_order(cal["solutions"], zo) == nominal["floor_standing"]
    nominal_warnings, cal_warnings = per_mode(nominal), per_mode(cal)
    model = ClearanceModel(GEOM, load_settings().bodies)
    for k, s in enumerate(cal["solutions"]):
        (n,) = [i for i, m in enumerate(nominal["solutions"]) if np.allclose(m["q"], s["equivalent_q"], atol=1e-9)]
        m = nominal["solutions"][n]
        assert n == k and cal_warnings[k] == nominal_warnings[n]                  # the same order, the same words
        assert (s["within_limits"], s["above_base"], s["upright"]) == (m["within_limits"], m["above_base"],
                                                                       m["upright"])
        assert np.linalg.norm(np.array(s["position"]) - m["position"]) < 0.05     # errors of ~0.3 mm, 0.02 deg
        if s["upright"]:
            assert s["clearance"]["distance"] == pytest.approx(model.distance(np.array(s["equivalent_q"])), abs=1e-12)
        else:
            assert s["clearance"] is None
    assert cal["solutions"]
    if act is LONG:
        assert all(f"outside limits: leg r3 = {act[2]:.6f} m outside [1.0, 1.3] m" in w for w in cal_warnings.values())
    out = run(capsys, "forward", "--actuators", *act, "--config", calibrated)
    assert out.count("clearance (at the equivalent nominal pose):") == len(cal["solutions"])
    assert "floor-standing (upright, platform above the base: Zo > 0):" in out


@pytest.mark.parametrize("act, readings", [(LONG, {f"outside limits: r3 = {LONG[2]:.6g} m outside [1.0, 1.3] m"}),
                                           (ISSUE, set())])
def test_a_calibrated_mode_without_an_equivalent_is_judged_on_its_readings(capsys, calibrated, monkeypatch, act,
                                                                             readings):
    monkeypatch.setattr(cli_calibrate, "equivalent_modes", lambda settings, act, passive: [None] * len(passive))
    r = json.loads(run(capsys, "forward", "--actuators", *act, "--config", calibrated, "--json"))
    assert r["solutions"]
    for k, s in enumerate(r["solutions"]):
        assert s["equivalent_q"] is None and s["clearance"] is None and s["within_limits"] == (not readings)
        assert s["above_base"] == (s["position"][2] > 0)
        below = {f"the platform is {-s['position'][2]:.3g} m below the base (Zo = {s['position'][2]:.6g} m): a "
                 "floor-standing machine cannot reach it"} if s["upright"] and not s["above_base"] else set()
        assert per_mode(r)[k] == readings | {NO_EQUIVALENT} | below
    assert r["floor_standing"] == check_order(r["solutions"], [s["position"][2] for s in r["solutions"]])


def test_the_calibration_docs_example_is_a_pose_on_the_calibrated_set():
    """docs/calibration.md's `inverse --pose` is the measured pose of a mode that its `forward` prints (on the
    calibrated set, inside the limits, above the base), and the inverse it prints gives back those readings (the
    issue: the example was 42 mm and 12 degrees off the set). The outputs are those of the seeded workflow."""
    import re
    from pathlib import Path
    text = (Path(__file__).resolve().parent.parent / "docs" / "calibration.md").read_text().replace("\\\n", " ")
    readings = [float(x) for x in re.search(r"upu5dof forward --actuators ([\d. ]+) --config calibrated", text)
                .group(1).split()]
    pose = [float(x) for x in re.search(r"upu5dof inverse --pose ([-\d. ]+) --config calibrated", text)
            .group(1).split()]
    mode = re.search(r"\[(\d)\] measured frame position \[m\]: ([-\d. ]+?)   quaternion xyzw: ([-\d. ]+)\n(?:.*\n)*?"
                     r"floor-standing \(upright, platform above the base: Zo > 0\): ([\d, ]+); within the limits: "
                     r"([\d, ]+)\n", text)
    assert mode, "the forward output is not in the docs"
    found = {int(m.group(1)): [float(x) for x in (m.group(2) + " " + m.group(3)).split()] for m in re.finditer(
        r"\[(\d)\] measured frame position \[m\]: ([-\d. ]+?)   quaternion xyzw: ([-\d. ]+)", text)}
    k = next(i for i, p in found.items() if p == pose)
    assert str(k) in mode.group(4).split(", ") and str(k) in mode.group(5).split(", ")
    assert abs(np.linalg.norm(pose[3:]) - 1.0) < 1e-6
    back = dict(re.findall(r"^\s+(r1|r2|r3|alpha|lambda) ([-\d.]+)$", text, re.M))
    assert [float(back[n]) for n in ("r1", "r2", "r3", "alpha", "lambda")] == readings
    assert "--project" not in re.search(r"upu5dof inverse --pose [^\n]*", text).group(0)
