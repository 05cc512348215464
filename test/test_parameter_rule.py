"""The parameters' one table makes the Settings: every parameter is read by one typed group (config.GROUPS) or is
the plain field named after it, and every documented type, length, range and choice is enforced, for each kind of
parameter (a number, an integer, a bool, a string of choices, a list of numbers, a list of names)."""
import math
import zlib
from dataclasses import fields

import numpy as np
import pytest

from upu5dof_ros.config import GROUPS, PARAMETERS, PLAIN, SPEC_BY_NAME, Settings, group_of, plain_field, \
    settings_from_values
from upu5dof_ros.core.errors import ConfigError

pytestmark = pytest.mark.core
NUMERIC = [p for p in PARAMETERS if p.low is not None and not isinstance(p.default, bool)]


def test_settings_fields_are_the_groups_and_one_plain_field_per_other_parameter():
    plain = {plain_field(p.name) for p in PLAIN}
    assert len(plain) == len(PLAIN)                                    # no two parameters share a field
    assert {f.name for f in fields(Settings)} == set(GROUPS) | plain
    for group in GROUPS:                                               # every group reads some parameter
        assert any(group_of(p.name) == group for p in PARAMETERS), group


def test_each_plain_field_carries_its_parameter():
    """A value other than the default, chosen per type, reaches the field of the same name."""
    s0 = settings_from_values({})
    for p in PLAIN:
        d = p.default
        if isinstance(d, bool):
            value, want = (not d), (not d)
        elif isinstance(d, int) and not isinstance(d, float):
            value = want = d + 1
        elif isinstance(d, float):
            value = want = d * 0.5 if d > 0 else (p.low + p.high) / 2 if p.low is not None else 0.25
        elif isinstance(d, str) and p.choices:
            value = want = next(c for c in p.choices if c != d)
        elif isinstance(d, str):
            value = want = d + "_x"
        else:
            continue                                                   # lists: test below
        assert getattr(settings_from_values({p.name: value}), plain_field(p.name)) == want, p.name
        assert getattr(s0, plain_field(p.name)) == d, p.name
    assert settings_from_values({"home": [0.1, 0.0, 0.1, 0.0, 1.0]}).home == (0.1, 0.0, 0.1, 0.0, 1.0)


@pytest.mark.parametrize("spec", NUMERIC, ids=lambda p: p.name)
def test_every_documented_range_is_enforced(spec):
    """Just outside [low, high] (one element of a list, chosen by a seeded draw) is refused naming the parameter;
    arrays' ranges were documented but not enforced (sim.kp [-1, ...] was accepted)."""
    rng = np.random.default_rng(zlib.crc32(spec.name.encode()))
    for bad in (spec.high + max(abs(spec.high), 1.0) * 1e-3, spec.low - max(abs(spec.low), 1.0) * 1e-3, math.nan):
        value = bad
        if isinstance(spec.default, list):
            value = list(spec.default)
            value[int(rng.integers(len(value)))] = bad
        elif isinstance(spec.default, int):
            if math.isnan(bad):
                continue
            value = int(math.floor(bad)) if bad < spec.low else int(math.ceil(bad))
        with pytest.raises(ConfigError, match=spec.name.replace(".", r"\.")):
            settings_from_values({spec.name: value})


@pytest.mark.parametrize("name, value, match", [
    ("tf.publish", "false", r"tf\.publish must be true or false"),          # a bool: "false" is not False
    ("servo.enabled", 1, r"servo\.enabled must be true or false"),
    ("geometry.base_side", True, r"geometry\.base_side must be a number"),   # a number: True is not 1.0
    ("geometry.base_side", "1.0", r"geometry\.base_side must be a number"),
    ("max_trajectory_points", 10.5, r"max_trajectory_points must be an integer"),
    ("base_frame", 3, r"base_frame must be a string"),
    ("sim.command_interface", "torque", r"sim\.command_interface must be one of"),
    ("controller.fields", ["positions", "jerks"], r"controller\.fields must be distinct names among"),
    ("controller.fields", ["positions", "positions"], r"controller\.fields must be distinct names among"),
    ("controller.fields", ["positions", "positions"], r"controller\.fields must be distinct names among"),
    ("joint_names", ["a", "b", "c", "d"], r"joint_names must be 5 names"),
    ("home", [0.1, 0.0, math.inf, 0.0, 1.0], r"home = .*each value must be finite"),
    ("sim.kp", [1.0] * 4, r"sim\.kp must be 5 numbers"),
    ("sim.kd", [1.0, 1.0, "x", 1.0, 1.0], r"sim\.kd must be 5 numbers"),
    ("workpiece.orientation", 1.0, r"workpiece\.orientation must be a list"),
])
def test_each_kind_refuses_the_wrong_type_length_or_choice(name, value, match):
    assert name in SPEC_BY_NAME
    with pytest.raises(ConfigError, match=match):
        settings_from_values({name: value})


def test_an_integer_for_a_float_is_the_float_it_means():
    s = settings_from_values({"geometry.base_side": 2, "sim.kp": [1, 2, 3, 4, 5]})
    assert s.geometry.base_side == 2.0 and isinstance(s.geometry.base_side, float)
    assert s.sim.kp == (1.0, 2.0, 3.0, 4.0, 5.0) and all(isinstance(k, float) for k in s.sim.kp)
