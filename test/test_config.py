"""Configuration: the shipped parameter file equals the built-in defaults; invalid values are refused."""
from pathlib import Path

import pytest

from upu5dof_ros.config import PARAMETERS, defaults, load_settings, read_parameter_file, settings_from_values
from upu5dof_ros.core.errors import ConfigError, GeometryError, MassModelError

SHIPPED = Path(__file__).resolve().parent.parent / "msg_config" / "upu5dof.yaml"


def test_shipped_file_equals_defaults():
    assert read_parameter_file(SHIPPED) == defaults()
    assert load_settings(SHIPPED) == load_settings(None)


def test_every_parameter_has_a_description():
    assert all(p.description for p in PARAMETERS)


@pytest.mark.parametrize("error, name, value, match", [
    (ConfigError, "geometry.base_side", -1.0, "outside its range"),
    (GeometryError, "limits.leg_min", 1.5, "leg_min < leg_max"),
    (GeometryError, "limits.alpha", [0.5, -0.5], "min < max"),
    (ConfigError, "limits.beta", [0.1], r"\[min, max\]"),
    (ConfigError, "joint_names", ["a", "a", "b", "c", "d"], "5 distinct"),
    (ConfigError, "constraint_policy", "ignore", "must be one of"),
    (ConfigError, "home", [0, 0, 0], "home must be"),
    (ConfigError, "base_frame", "", "non-empty"),
    (ConfigError, "dynamics.platform.mass", -2.0, "outside its range"),
    (MassModelError, "dynamics.legs.lower_inertia", [0.1, -0.1], r"dynamics\.legs\.lower_inertia must be >= 0"),
    (MassModelError, "dynamics.platform.inertia", [1.0, 1.0, 5.0, 0.0, 0.0, 0.0], "triangle inequality"),
])
def test_invalid_values_refused(error, name, value, match):
    """A parameter's format or range: ConfigError; geometry or limits that no machine has: GeometryError; a mass
    model no body has: MassModelError (a ConfigError)."""
    with pytest.raises(error, match=match):
        settings_from_values({name: value})


def test_node_sections_override_and_unknown_names_refused(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("/**:\n  ros__parameters:\n    geometry: {base_side: 2.0}\n"
                 "upu5dof_inverse:\n  ros__parameters:\n    geometry: {base_side: 3.0}\n")
    assert load_settings(f).geometry.base_side == 2.0
    assert load_settings(f, ["upu5dof_inverse"]).geometry.base_side == 3.0
    f.write_text("/**:\n  ros__parameters:\n    geometry: {base_sid: 2.0}\n")
    with pytest.raises(ConfigError, match="unknown parameter"):
        load_settings(f)


def test_params_file_found_through_the_ament_index(tmp_path, monkeypatch):
    """Regression: after a colcon install the launcher looked only under sys.prefix; the package's
    share folder comes from the ament index (AMENT_PREFIX_PATH of a sourced workspace)."""
    from upu5dof_ros.config import params_file_candidates
    prefix = tmp_path / "install" / "upu5dof_ros"
    (prefix / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (prefix / "share" / "ament_index" / "resource_index" / "packages" / "upu5dof_ros").write_text("")
    (prefix / "share" / "upu5dof_ros" / "msg_config").mkdir(parents=True)
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(prefix))
    assert prefix / "share" / "upu5dof_ros" / "msg_config" / "upu5dof.yaml" in params_file_candidates()


EXAMPLE = SHIPPED.parent / "upu5dof_dynamics_example.yaml"


def test_dynamics_example_is_the_steel_parts_its_comments_describe():
    """Every number of the example mass model recomputed from the sizes in its header (steel, 7850 kg/m^3)."""
    import math
    mass = load_settings(EXAMPLE).mass
    rho, side, t = 7850.0, 0.6, 0.02
    m = rho * math.sqrt(3) / 4 * side ** 2 * t                          # triangular plate
    expected = {"platform_mass": m, "platform_inertia": (m * side ** 2 / 24 + m * t ** 2 / 12,) * 2 + (
        m * side ** 2 / 12, 0.0, 0.0, 0.0), "platform_com": (0.0, 0.0, t / 2)}
    R, r, L = 0.04, 0.03, 0.75                                           # tube
    m = rho * math.pi * (R * R - r * r) * L
    expected.update(lower_mass=m, lower_com=L / 2, lower_inertia=(m * (3 * (R * R + r * r) + L * L) / 12,
                                                                  m * (R * R + r * r) / 2))
    r, L = 0.02, 0.6                                                     # bar
    m = rho * math.pi * r * r * L
    expected.update(upper_mass=m, upper_com=L / 2, upper_inertia=(m * (3 * r * r + L * L) / 12, m * r * r / 2))
    for name, value in expected.items():
        assert getattr(mass, name) == pytest.approx(value, rel=1e-4, abs=1e-9), name
    assert mass.gravity == (0.0, 0.0, -9.81)


@pytest.mark.parametrize("name, value, match", [
    ("controller.fields", ["effort"], "needs positions or velocities"),
    ("controller.fields", ["accelerations", "effort"], "needs positions or velocities"),
    ("controller.time_from_start", 0.0, "controller.time_from_start = 0.0 outside its range"),
    ("description.prefix", "robot 1", "description.prefix must be letters"),
    ("motion.online_filter", "kalman", "motion.online_filter"),
])
def test_settings_jtc_would_reject_are_refused(name, value, match):
    """Regression: controller.fields [effort] (JTC rejects every such point) and
    controller.time_from_start 0 (every set-point a step) were accepted."""
    from upu5dof_ros.config import settings_from_values
    with pytest.raises(Exception, match=match):
        settings_from_values({name: value})
