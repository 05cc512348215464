"""Calibration: identification, MEASUREMENTS.yaml and `upu5dof calibrate`, against oracles that do not come from them
(sections 5-8; sections 1-4, the calibrated kinematics, are in test_calibration.py).

5. The reported covariance is honest: with a truth inside the identifiable subspace and Gaussian noise of the
   stated sigmas, the errors of the identified parameters are chi-square distributed with `rank` degrees of freedom.
6. On an independent built machine (calibration_campaign.Campaign: machine_truth.TrueMachine with ~1 mm / 0.1 deg
   errors) the calibration predicts held-out poses to the noise, from full poses, from positions only and with
   gross outliers (which are reported).
7. MEASUREMENTS.yaml: every bad document is one MeasurementError naming the field; the CLI says it in one line.
8. The CLI end to end (subprocesses): calibrate, then forward and inverse on the written configuration; --suggest.
"""
import json
import math
import re
import subprocess
import sys
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from calibration_campaign import SIGMA_O, SIGMA_P, Campaign, errors_against, pose_matrix
from calibration_oracles import (LIMITS, RANK_FULL, RANK_POSITION, ROOT, ZERO, calibrated_passive, conditioned_poses,
                                 nominal_measurements, random_errors, readings_of, true_mode)
from helpers import GEOM
from scipy.spatial.transform import Rotation

from upu5dof_ros.cli import main
from upu5dof_ros.config import load_settings
from upu5dof_ros.core.calibration import parameters as table
from upu5dof_ros.core.calibration.identify import (Measurements, identifiable_subspace, identify, predict,
                                                   residual_jacobian)
from upu5dof_ros.core.calibration.measurements import MeasurementError, parse_measurements, read_measurements
from upu5dof_ros.core.calibration.model import CalibratedModel

TIMEOUT = 120.0


def cli(*args) -> subprocess.Popen:
    """`python -m upu5dof_ros.cli ARGS` started in the repository root (finish() collects it)."""
    return subprocess.Popen([sys.executable, "-m", "upu5dof_ros.cli", *map(str, args)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(proc: subprocess.Popen) -> tuple:
    """(exit code, stdout, stderr) of a started CLI, waiting at most TIMEOUT seconds."""
    try:
        out, err = proc.communicate(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise
    return proc.returncode, out, err


def finish_all(*procs: subprocess.Popen) -> list:
    """finish() of every started CLI; none is left running if one times out."""
    try:
        return [finish(p) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.communicate()


def rms(x) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


@pytest.fixture(scope="module")
def suggestion(tmp_path_factory):
    """`calibrate --suggest 12` (several seconds) started early, so that it runs beside the identifications."""
    plan = tmp_path_factory.mktemp("suggest") / "plan.yaml"
    proc = cli("calibrate", "--suggest", 12, "--out", plan, "--json")
    yield proc, plan
    if proc.poll() is None:
        proc.kill()
        proc.communicate()


# -- 5. the covariance the identification reports ------------------------------------------------------------
def simulated(truth: CalibratedModel, nominal: Measurements, rng: np.random.Generator) -> Measurements:
    """A tracker's measurements of the machine `truth` at the readings of `nominal`: its mode nearest the nominal
    pose, plus Gaussian noise (SIGMA_P per coordinate; a turn of rotation vector SIGMA_O per component)."""
    pos, quat = [], []
    for act, o in zip(nominal.readings, nominal.position):
        modes = truth.forward(act)
        k = modes.nearest(o)
        assert np.linalg.norm(modes.position[k] - o) < 0.05, ("the built machine lost the nominal mode", act)
        pos.append(modes.position[k] + SIGMA_P * rng.standard_normal(3))
        noise = Rotation.from_rotvec(SIGMA_O * rng.standard_normal(3))
        quat.append((noise * Rotation.from_quat(modes.quaternion[k])).as_quat())
    return Measurements(nominal.readings, np.array(pos), np.array(quat), SIGMA_P, SIGMA_O)


def test_identified_errors_agree_with_the_reported_covariance(suggestion):
    """Truth in the identifiable subspace, noise of the stated sigmas, a plain fit: the parameter errors, in the
    subspace's coordinates, have chi2 = dz^T cov_z^+ dz near `rank` on average (a covariance too small or too large
    by a factor of 2 in sigma fails), every parameter is within 5 reported std, and the fit stays in the subspace
    (the unidentifiable combinations are held). (`suggestion` only starts the --suggest subprocess beside this.)"""
    chi2 = []
    nominal = CalibratedModel(GEOM, ZERO)
    for seed in (5001, 5002, 5003, 5004):
        rng = np.random.default_rng(seed)
        # condition at most 50: at 250 a few mm of error can fold a pose's mode away (the machine does not assemble)
        data0 = nominal_measurements(conditioned_poses(rng, 40, max_condition=50.0), orientation=True)
        basis, _, rank = identifiable_subspace(residual_jacobian(nominal, data0, predict(nominal, data0)))
        assert rank == RANK_FULL
        p_true = basis @ np.linalg.lstsq(basis, random_errors(rng), rcond=None)[0]     # ~1 mm / 2 mrad
        fit = identify(GEOM, simulated(CalibratedModel(GEOM, p_true), data0, rng), robust=False)
        assert fit.rank == rank and not fit.warnings
        error = fit.model.errors - p_true
        dz = np.linalg.lstsq(basis, error, rcond=None)[0]
        assert np.abs(basis @ dz - error).max() < 1e-7, seed            # no error along the held directions
        to_z = np.linalg.pinv(basis)
        chi2.append(float(dz @ np.linalg.pinv(to_z @ fit.covariance @ to_z.T) @ dz))
        outside = np.abs(error) > 5 * fit.std + 1e-12
        assert not outside.any(), (seed, [table.NAMES[i] for i in np.flatnonzero(outside)])
    assert 0.5 < np.mean(chi2) / RANK_FULL < 2.0, chi2


# -- 6. accuracy on an independent built machine -------------------------------------------------------------
def assembled(campaign: Campaign, q: np.ndarray) -> np.ndarray:
    """The poses at whose nominal readings the built machine assembles near the nominal pose."""
    return np.array([x for x, act in zip(q, readings_of(q)) if campaign.true_pose(act, x) is not None])


@pytest.fixture(scope="module")
def campaign():
    """The built machine, 60 noisy full poses (identified once) and 30 held-out poses with their true frames."""
    c = Campaign.new(1906)
    rng = np.random.default_rng(1906)
    q = assembled(c, conditioned_poses(rng, 64))[:60]
    held = assembled(c, conditioned_poses(rng, 30))
    doc, _, _ = c.measure(q)
    assert len(doc["measurements"]) == len(q) == 60
    acts = readings_of(held)
    return SimpleNamespace(campaign=c, q=q, doc=doc, full=identify(GEOM, parse_measurements(doc, LIMITS)),
                           readings=acts, truth=[c.true_pose(a, x) for a, x in zip(acts, held)])


def held_out(model: CalibratedModel, setup) -> tuple:
    """RMS over the held-out poses of the 3-D position error (m) and the turn (rad) of the model's forward mode
    nearest the true frame."""
    predicted = []
    for act, T in zip(setup.readings, setup.truth):
        modes = model.forward(act)
        k = modes.nearest(T[:3, 3])
        predicted.append(pose_matrix(modes.position[k], modes.quaternion[k]))
    dp, do = errors_against(predicted, setup.truth)
    return rms(dp), rms(do)


def test_full_pose_calibration_reaches_the_noise_on_held_out_poses(campaign):
    """60 full poses: held-out poses are predicted to the noise (3-D RMS < 3 sigma_p, > 100x better than the
    nominal model; turns < 3 sigma_o), the fit leaves the noise (RMS < 2.5 sigma_p), rank 35."""
    fit = campaign.full
    assert fit.rank == RANK_FULL and len(fit.unidentifiable) == table.SIZE - RANK_FULL and fit.outliers == []
    position, orientation = held_out(fit.model, campaign)
    nominal_position, _ = held_out(CalibratedModel(GEOM, ZERO), campaign)
    assert position < 3 * SIGMA_P and position < nominal_position / 100, (position, nominal_position)
    assert orientation < 3 * SIGMA_O, orientation
    assert fit.rms_after["position"] < 2.5 * SIGMA_P, fit.rms_after
    assert fit.rms_before["position"] > 100 * fit.rms_after["position"], (fit.rms_before, fit.rms_after)


def test_position_only_calibration_reaches_the_noise_on_held_out_poses(campaign):
    """80 positions without orientation: rank 32, held-out positions to the noise (3-D RMS < 3 sigma_p)."""
    c = replace(campaign.campaign, rng=np.random.default_rng(1907))
    q = assembled(c, conditioned_poses(np.random.default_rng(1907), 84))[:80]
    doc, _, _ = c.measure(q, orientation=False)
    assert len(doc["measurements"]) == 80 and "orientation" not in doc["measurements"][0]
    fit = identify(GEOM, parse_measurements(doc, LIMITS))
    assert fit.rank == RANK_POSITION and "orientation" not in fit.rms_after
    position, _ = held_out(fit.model, campaign)
    assert position < 3 * SIGMA_P, position


def test_gross_outliers_are_reported_and_do_not_pull_the_calibration(campaign):
    """5 % of the 60 poses moved by 1 mm: exactly those are reported, and held-out poses stay at the noise."""
    c = replace(campaign.campaign, rng=np.random.default_rng(1908))
    doc, _, bad = c.measure(campaign.q, outliers=0.05)
    assert len(doc["measurements"]) == 60 and len(bad) == 3
    fit = identify(GEOM, parse_measurements(doc, LIMITS))
    assert fit.outliers == bad
    position, orientation = held_out(fit.model, campaign)
    assert position < 3 * SIGMA_P and orientation < 3 * SIGMA_O, (position, orientation)
    assert fit.rms_after["position"] < 2.5 * SIGMA_P < fit.rms_after["position_all_poses"], fit.rms_after


# -- 7. MEASUREMENTS.yaml ---------------------------------------------------------------------------------------
def document() -> dict:
    """A valid two-pose MEASUREMENTS document (nominal poses, readings inside LIMITS)."""
    data = nominal_measurements(np.array([[0.1, 0.05, -0.1, 0.0, 1.1], [-0.1, 0.1, 0.05, 0.05, 1.0]]), True)
    rows = [{"actuators": a.tolist(), "position": p.tolist(), "orientation": o.tolist()}
            for a, p, o in zip(data.readings, data.position, data.orientation)]
    return {"measurements": rows, "noise": {"position": 1e-5, "orientation": 2e-5}}


def _set(path, value):
    def change(doc):
        *where, last = path
        node = doc
        for key in where:
            node = node[key]
        if value is KeyError:
            del node[last]
        else:
            node[last] = value
    return change


BAD_DOCUMENTS = {
    "nan position": (_set(("measurements", 1, "position", 0), math.nan),
                     r"measurements\[1\]\.position\[0\] is not finite"),
    "not a number": (_set(("measurements", 0, "actuators", 2), "one"),
                     r"measurements\[0\]\.actuators\[2\] is not a number"),
    "wrong length": (_set(("measurements", 1, "orientation"), [0.0, 0.0, 1.0]),
                     r"measurements\[1\]\.orientation must be a list of 4 numbers"),
    "missing field": (_set(("measurements", 1, "position"), KeyError), r"measurements\[1\]\.position is missing"),
    "orientation on some poses": (_set(("measurements", 0, "orientation"), KeyError),
                                  r"orientation is given for 1 of 2 poses"),
    "leg outside the limits": (_set(("measurements", 1, "actuators", 0), 1.5),
                               r"measurements\[1\]\.actuators outside the limits: r1 = 1\.5 m"),
    "angle outside the limits": (_set(("measurements", 0, "actuators", 4), -0.7),
                                 r"measurements\[0\]\.actuators outside the limits: lambda = -0\.7 rad"),
    "infinite noise": (_set(("noise", "position"), math.inf), r"noise\.position.* is not finite"),
    "zero noise": (_set(("noise", "orientation"), 0.0), r"noise\.orientation must be a positive standard deviation"),
}


@pytest.mark.core
@pytest.mark.parametrize("case", list(BAD_DOCUMENTS))
def test_a_bad_measurement_document_names_the_field(case):
    """Each defect of an otherwise valid document is one MeasurementError that names the field."""
    good = parse_measurements(document(), LIMITS)
    assert good.count == 2 and good.orientation is not None
    change, message = BAD_DOCUMENTS[case]
    doc = document()
    change(doc)
    with pytest.raises(MeasurementError, match=message):
        parse_measurements(doc, LIMITS)


@pytest.mark.core
@pytest.mark.parametrize("case", ["nan position", "angle outside the limits"])
def test_the_cli_refuses_a_bad_measurement_file_in_one_line(case, tmp_path, capsys):
    """`upu5dof calibrate BAD.yaml --out OUT.yaml`: exit 2, one stderr line naming the field, no OUT.yaml."""
    change, message = BAD_DOCUMENTS[case]
    doc = document()
    change(doc)
    path, out = tmp_path / "measurements.yaml", tmp_path / "calibrated.yaml"
    path.write_text(yaml.safe_dump(doc))
    code = main(["calibrate", str(path), "--out", str(out)])
    stdout, stderr = capsys.readouterr()
    lines = stderr.splitlines()
    assert code == 2 and stdout == "" and len(lines) == 1, stderr
    assert lines[0].startswith("upu5dof: error: ") and re.search(message, lines[0]), lines
    assert not out.exists()


@pytest.mark.core
@pytest.mark.parametrize("content, message", [
    (b"measurements: [{actuators: [1.1, 1.1", r"not a YAML file"),
    (b"measurements:\n  - actuators: \xff\xfe\n", r"YAML.*not UTF-8"),
    (b"- actuators: [1.1, 1.1, 1.1, 0.0, 0.0]\n", r"expected a mapping with 'measurements'"),
], ids=["broken YAML", "not UTF-8", "a list"])
def test_a_file_that_is_not_yaml_is_refused(content, message, tmp_path):
    """A file that is not YAML, not UTF-8 text, or a YAML list: MeasurementError starting with the path."""
    path = tmp_path / "measurements.yaml"
    path.write_bytes(content)
    with pytest.raises(MeasurementError, match=message) as info:
        read_measurements(path, LIMITS)
    assert str(info.value).startswith(str(path))


@pytest.mark.core
def test_exponents_without_a_dot_are_numbers(tmp_path):
    """`1e-05` and `2E-5` (strings to YAML 1.1) are numbers in MEASUREMENTS.yaml and in a parameter file."""
    path = tmp_path / "measurements.yaml"
    path.write_text("measurements:\n"
                    "  - actuators: [1.1, 1.1, 1.1, 1e-05, -2E-5]\n"
                    "    position: [1e-05, 2E-5, 1.0]\n"
                    "noise: {position: 1e-05, orientation: 2E-5}\n")
    data = read_measurements(path, LIMITS)
    assert data.sigma_position == 1e-5 and data.sigma_orientation == 2e-5
    assert data.readings[0].tolist() == [1.1, 1.1, 1.1, 1e-5, -2e-5] and data.position[0].tolist() == [1e-5, 2e-5, 1.0]
    params = tmp_path / "calibrated.yaml"
    params.write_text("/**:\n  ros__parameters:\n    calibration:\n      offsets: [0.0, 0.0, 0.0, 1e-05, 0.0]\n"
                      "      frame:\n        position: [2E-5, 0.0, 0.0]\n")
    model = load_settings(params).calibration
    assert model is not None
    assert model.errors[table.SLICES["offsets"].start + 3] == 1e-5
    assert model.errors[table.SLICES["frame.position"].start] == 2e-5


# -- 8. the CLI end to end ---------------------------------------------------------------------------------------
def turn_angle(quaternion, R) -> float:
    return float(np.linalg.norm((Rotation.from_quat(quaternion) * Rotation.from_matrix(R).inv()).as_rotvec()))


def test_cli_calibrates_then_forward_and_inverse_use_the_calibrated_machine(campaign, tmp_path):
    """calibrate the campaign's measurements; the written file is a parameter file whose calibrated forward
    predicts a held-out true pose, and whose calibrated inverse drives the built machine to a true pose, both to a
    few sigma; three poses are refused in one line ("too few")."""
    meas, out = tmp_path / "measurements.yaml", tmp_path / "calibrated.yaml"
    meas.write_text(yaml.safe_dump(campaign.doc))
    few = tmp_path / "few.yaml"
    few.write_text(yaml.safe_dump({**campaign.doc, "measurements": campaign.doc["measurements"][:3]}))
    running = cli("calibrate", meas, "--out", out, "--json"), cli("calibrate", few, "--out", tmp_path / "x.yaml")
    (code, stdout, stderr), (few_code, _, few_err) = finish_all(*running)
    assert code == 0, stderr
    report = json.loads(stdout)
    assert {"rms_before", "rms_after", "rank", "unidentifiable", "parameters", "std"} <= set(report)
    assert report["rank"] == RANK_FULL and len(report["unidentifiable"]) == table.SIZE - RANK_FULL
    assert report["rms_after"]["position"] < 2.5 * SIGMA_P < report["rms_before"]["position"]
    assert few_code == 2 and len(few_err.splitlines()) == 1 and "too few" in few_err, few_err
    assert not (tmp_path / "x.yaml").exists()

    model = load_settings(out).calibration
    assert model is not None
    np.testing.assert_allclose(model.errors, table.vector_from_values(report["parameters"]), rtol=0, atol=1e-15)
    T_fwd, T_inv = campaign.truth[0], campaign.truth[1]
    target = [*T_inv[:3, 3], *Rotation.from_matrix(T_inv[:3, :3]).as_quat()]
    running = (cli("forward", "--actuators", *campaign.readings[0], "--config", out, "--json"),
               cli("inverse", "--pose", *target, "--config", out, "--project", "--json"))
    (fc, fwd, ferr), (ic, inv, ierr) = finish_all(*running)
    assert fc == 0 and ic == 0, (ferr, ierr)
    solutions = json.loads(fwd)["solutions"]
    best = min(solutions, key=lambda s: np.linalg.norm(np.array(s["position"]) - T_fwd[:3, 3]))
    assert np.linalg.norm(np.array(best["position"]) - T_fwd[:3, 3]) < 5 * SIGMA_P, best
    assert turn_angle(best["quaternion_xyzw"], T_fwd[:3, :3]) < 5 * SIGMA_O, best
    readings = np.array(json.loads(inv)["actuators"]["position"])
    reached = true_mode(campaign.campaign.truth, readings, calibrated_passive(model, readings, T_inv[:3, 3]))
    assert np.linalg.norm(reached[:3, 3] - T_inv[:3, 3]) < 5 * SIGMA_P, (reached, T_inv)
    assert turn_angle(Rotation.from_matrix(reached[:3, :3]).as_quat(), T_inv[:3, :3]) < 5 * SIGMA_O


def test_cli_suggests_poses_to_measure_inside_the_limits(suggestion):
    """`calibrate --suggest 12 --out plan.yaml --json`: 12 poses, readings only, inside LIMITS, and they are the
    nominal IK (computed here independently) of the poses the JSON reports."""
    proc, plan = suggestion
    code, stdout, stderr = finish(proc)
    assert code == 0, stderr
    report = json.loads(stdout)
    rows = yaml.safe_load(plan.read_text())["measurements"]
    assert len(rows) == 12 and all(set(row) == {"actuators"} for row in rows)
    act = np.array([row["actuators"] for row in rows])
    assert np.all((LIMITS.leg_min <= act[:, :3]) & (act[:, :3] <= LIMITS.leg_max))
    for k, (lo, hi) in ((3, LIMITS.alpha), (4, LIMITS.lambda_)):
        assert np.all((lo <= act[:, k]) & (act[:, k] <= hi))
    np.testing.assert_allclose(act, readings_of(np.array(report["poses"]["q"])), rtol=0, atol=1e-9)
    np.testing.assert_allclose(act, report["poses"]["actuators"], rtol=0, atol=1e-12)
