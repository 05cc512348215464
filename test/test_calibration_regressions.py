"""Regression tests for what a review of the calibration code found (2026-12-23), one per bug."""
import pickle

import numpy as np
import pytest
import yaml
from helpers import GEOM, Rx

from upu5dof_ros.cli import main
from upu5dof_ros.cli_calibrate import calibrated_file
from upu5dof_ros.config import read_parameter_file
from upu5dof_ros.core.calibration import parameters as table
from upu5dof_ros.core.calibration.model import CalibratedModel
from upu5dof_ros.core.kernels.calibrated_ik import rotation_error

pytestmark = pytest.mark.core


@pytest.mark.parametrize("quat", [[0, 0, 0, 0], [0, 0, 0, 3], [0.02, 0.06, 0.03, 0.997]])
def test_inverse_pose_refuses_a_quaternion_that_is_not_unit(capsys, quat):
    """`upu5dof inverse --pose` on the nominal machine solved a zero quaternion as the identity."""
    assert main(["inverse", "--pose", "0", "0", "1.1", *map(str, quat)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unit quaternion" in err[0]


def test_calibrated_file_drops_dotted_calibration_keys_of_the_base_file(tmp_path):
    """A base file's `calibration.offsets: [...]` in a node's section overrode the identified values."""
    base = tmp_path / "base.yaml"
    base.write_text(yaml.safe_dump({"/**": {"ros__parameters": {"calibration.frame.position": [1e-3, 0, 0]}},
                                    "upu5dof_inverse": {"ros__parameters": {"calibration.offsets": [0.1, 0, 0, 0, 0],
                                                                            "input_timeout": 0.25}}}))
    p = np.zeros(table.SIZE)
    p[table.SLICES["offsets"]] = [2e-3, 0, 0, 0, 0]
    out = tmp_path / "out.yaml"
    out.write_text(yaml.safe_dump(calibrated_file(str(base), CalibratedModel(GEOM, p))))
    values = read_parameter_file(out, ("upu5dof_inverse",))
    assert values["calibration.offsets"] == [2e-3, 0, 0, 0, 0] and values["input_timeout"] == 0.25
    assert values["calibration.frame.position"] == [0.0, 0.0, 0.0]


def test_rotation_error_of_a_half_turn_is_pi():
    """The turn between two rotations half a turn apart read as zero (and passed the 'reject' policy)."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        RB = Rx(rng.uniform(-1, 1)) @ np.linalg.qr(rng.standard_normal((3, 3)))[0]
        RB *= np.sign(np.linalg.det(RB))
        axis = rng.standard_normal(3)
        axis /= np.linalg.norm(axis)
        K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
        RA = (np.eye(3) + 2 * K @ K) @ RB                    # a turn of pi about axis
        out = np.empty(3)
        rotation_error(RA, RB, out)
        assert np.linalg.norm(out) == pytest.approx(np.pi, abs=1e-6)
        assert abs(abs(out @ axis) - np.pi) < 1e-6


def test_a_pickled_calibrated_model_has_a_read_only_packed_model():
    """Like Geometry and Limits: a writable copy would be another numba type (a recompile mid-run)."""
    model = CalibratedModel(GEOM, np.full(table.SIZE, 1e-4))
    copy = pickle.loads(pickle.dumps(model))
    assert not copy.packed.flags.writeable and np.array_equal(copy.packed, model.packed)


@pytest.mark.parametrize("policy, code", [("reject", 2), ("project", 0)])
def test_constraint_policy_in_the_config_decides_like_project(tmp_path, capsys, policy, code):
    """A pose 0.1 mm off the calibrated pose set: refused under 'reject', projected under 'project' in --config
    (the issue: 'with constraint_policy: project (or --project)'); --project alone projects too."""
    rng = np.random.default_rng(5)
    model = CalibratedModel(GEOM, 1e-3 * rng.standard_normal(table.SIZE))
    doc = calibrated_file(None, model)
    doc["/**"]["ros__parameters"]["constraint_policy"] = policy
    path = tmp_path / "cal.yaml"
    path.write_text(yaml.safe_dump(doc))
    home = np.array([0.15, 0.0, 0.2, 0.0, 1.1])
    from upu5dof_ros.core.solve import solve_inverse
    modes = model.forward(solve_inverse(GEOM, home).actuators)
    k = modes.nearest(solve_inverse(GEOM, home).ik.o)
    pose = [*(modes.position[k] + [1e-4, 0, 0]), *modes.quaternion[k]]
    assert main(["inverse", "--pose", *map(str, pose), "--config", str(path), "--json"]) == code
    err = capsys.readouterr().err
    assert (code == 2) == ("off the calibrated machine's 5-D pose set" in err)
    assert main(["inverse", "--pose", *map(str, pose), "--config", str(path), "--project", "--json"]) == 0
