"""`upu5dof machine` on a calibrated parameter file plans on the calibrated machine (it was refused while the plan
took the nominal tool IK only): the CLI's JSON report's readings put the calibrated machine's tip (its FK, the tool
in the measured frame, computed here) on the programmed move, and differ from the nominal plan's by the error
(an r2 encoder offset of 1 mm: every r2 reading 1 mm shorter, the other drives the same). The full checks are in
test/test_machining_calibrated.py."""
import json

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from upu5dof_ros.cli import main
from upu5dof_ros.cli_calibrate import calibrated_file
from upu5dof_ros.config import load_settings
from upu5dof_ros.core.calibration.model import CalibratedModel
from upu5dof_ros.core.calibration.parameters import SIZE, vector_from_values
from upu5dof_ros.core.geometry import Geometry

pytestmark = pytest.mark.core


def test_a_calibrated_config_plans_on_the_calibrated_machine(tmp_path, capsys):
    errors = vector_from_values({"offsets": [0, 1e-3, 0, 0, 0]})
    assert errors.shape == (SIZE,) and np.count_nonzero(errors) == 1
    model = CalibratedModel(Geometry(), errors)
    path = tmp_path / "calibrated.yaml"
    path.write_text(yaml.safe_dump(calibrated_file(None, model)))
    settings = load_settings(path)
    assert settings.calibration is not None
    program = tmp_path / "p.csv"
    # (not at x = 0: alpha = lambda = 0 is a singular pose of the nominal machine, r1 = r3 for every beta, Yo, Zo)
    program.write_text("x,y,z,i,j,k,feed\n0.1,0,0,0,0,1,0.01\n0.101,0,0,0,0,1,0.01\n")
    reports = []
    for config in (["--config", str(path)], []):
        assert main(["machine", str(program), "--json"] + config) == 0
        out, err = capsys.readouterr()
        reports.append(json.loads(out)["samples"])
    cal, nominal = ({k: np.asarray(v) for k, v in r.items() if k != "limit"} for r in reports)
    assert len(cal["t"]) == len(nominal["t"])             # the same motion: only the r2 readings move
    np.testing.assert_allclose(cal["actuators"][:, 1], nominal["actuators"][:, 1] - 1e-3, atol=1e-12)
    np.testing.assert_allclose(cal["actuators"][:, [0, 2, 3, 4]], nominal["actuators"][:, [0, 2, 3, 4]],
                               atol=1e-12)
    tool, part = settings.bodies.tool, settings.bodies.workpiece
    E = model.geometry.E
    for x, q, reported in zip(cal["actuators"][::10], cal["q"][::10], cal["tool_position"][::10]):
        modes = model.forward(x)
        k = modes.nearest([(E - q[3]) * np.tan(q[0]), q[3], q[4]])   # the mode nearest the equivalent pose's o
        tip = modes.position[k] + Rotation.from_quat(modes.quaternion[k]).as_matrix() @ np.asarray(tool.offset)
        tip = (tip - np.asarray(part.position)) @ part.rotation
        np.testing.assert_allclose(tip, reported, atol=1e-9)
        assert abs(tip[1]) <= 1e-9 and abs(tip[2]) <= 1e-9 and 0.1 - 1e-9 <= tip[0] <= 0.101 + 1e-9
