"""Configuration: the shipped parameter file equals the built-in defaults; invalid values are refused."""
from pathlib import Path

import pytest

from upu5dof_ros.config import PARAMETERS, defaults, load_settings, read_parameter_file, settings_from_values
from upu5dof_ros.core.errors import GeometryError

SHIPPED = Path(__file__).resolve().parent.parent / "msg_config" / "upu5dof.yaml"


def test_shipped_file_equals_defaults():
    assert read_parameter_file(SHIPPED) == defaults()
    assert load_settings(SHIPPED) == load_settings(None)


def test_every_parameter_has_a_description():
    assert all(p.description for p in PARAMETERS)


@pytest.mark.parametrize("name, value, match", [
    ("geometry.base_side", -1.0, "outside its range"),
    ("limits.leg_min", 1.5, "leg_min < leg_max"),
    ("limits.alpha", [0.5, -0.5], "min < max"),
    ("limits.beta", [0.1], r"\[min, max\]"),
    ("joint_names", ["a", "a", "b", "c", "d"], "5 distinct"),
    ("constraint_policy", "ignore", "must be one of"),
    ("home", [0, 0, 0], "home must be"),
    ("base_frame", "", "non-empty"),
])
def test_invalid_values_refused(name, value, match):
    with pytest.raises(GeometryError, match=match):
        settings_from_values({name: value})


def test_node_sections_override_and_unknown_names_refused(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    geometry: {base_side: 2.0}\n"
                 "upu5dof_inverse:\n  ros__parameters:\n    geometry: {base_side: 3.0}\n")
    assert load_settings(f).geometry.base_side == 2.0
    assert load_settings(f, ["upu5dof_inverse"]).geometry.base_side == 3.0
    f.write_text("/**:\n  ros__parameters:\n    geometry: {base_sid: 2.0}\n")
    with pytest.raises(GeometryError, match="unknown parameter"):
        load_settings(f)


def test_params_file_found_through_the_ament_index(tmp_path, monkeypatch):
    """Regression (issue 9 item 7): after a colcon install the launcher looked only under sys.prefix; the package's
    share folder comes from the ament index (AMENT_PREFIX_PATH of a sourced workspace)."""
    from upu5dof_ros.config import params_file_candidates
    prefix = tmp_path / "install" / "upu5dof_ros"
    (prefix / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (prefix / "share" / "ament_index" / "resource_index" / "packages" / "upu5dof_ros").write_text("")
    (prefix / "share" / "upu5dof_ros" / "msg_config").mkdir(parents=True)
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    assert prefix / "share" / "upu5dof_ros" / "msg_config" / "upu5dof.yaml" in params_file_candidates()
