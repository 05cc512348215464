"""`upu5dof machine` on a calibrated parameter file: refused with the reason (it plans with the nominal tool IK, so
the built machine's tip would miss the program by its calibration errors), never planned silently wrong."""
import numpy as np
import pytest
import yaml

from upu5dof_ros.cli import main
from upu5dof_ros.cli_calibrate import calibrated_file
from upu5dof_ros.config import load_settings
from upu5dof_ros.core.calibration.model import CalibratedModel
from upu5dof_ros.core.calibration.parameters import SIZE
from upu5dof_ros.core.geometry import Geometry

pytestmark = pytest.mark.core


def test_a_calibrated_config_is_refused_with_its_reason(tmp_path, capsys):
    errors = np.zeros(SIZE)
    errors[0] = 1e-3
    path = tmp_path / "calibrated.yaml"
    path.write_text(yaml.safe_dump(calibrated_file(None, CalibratedModel(Geometry(), errors))))
    assert load_settings(path).calibration is not None
    program = tmp_path / "p.csv"
    program.write_text("x,y,z,i,j,k,feed\n0,0,0,0,0,1,0.01\n0.001,0,0,0,0,1,0.01\n")
    code = main(["machine", str(program), "--config", str(path)])
    out, err = capsys.readouterr()
    assert code != 0 and out == ""
    assert len(err.strip().splitlines()) == 1
    assert "calibration.* is set" in err and "nominal tool IK" in err
