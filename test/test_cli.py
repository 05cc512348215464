"""The `upu5dof` CLI: JSON content against independent checks, exit codes and messages for bad input."""
import json

import numpy as np
import pytest
from helpers import (GEOM, PAPER_WRENCH, QD_STAR, QDD_STAR, Q_STAR, Trajectory, derivative, independent_actuators,
                     pose_elementary)

from upu5dof_ros.cli import main


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *args):
    code, out, err = run(capsys, *args, "--json")
    assert code == 0, err
    return json.loads(out)


def test_inverse_json_fields_and_values(capsys):
    tr = Trajectory(GEOM, Q_STAR, QD_STAR, QDD_STAR)
    r = run_json(capsys, "inverse", "--q", *Q_STAR, "--twist", *tr.twist(), "--accel", *tr.accel(),
                 "--wrench", *PAPER_WRENCH)
    o, R = pose_elementary(GEOM, Q_STAR)
    np.testing.assert_allclose(r["pose"]["position"], o, atol=1e-12)
    qx = np.array(r["pose"]["quaternion_xyzw"])
    assert abs(np.linalg.norm(qx) - 1) < 1e-12
    a = r["actuators"]
    assert a["names"] == ["r1", "r2", "r3", "alpha", "lambda"]
    np.testing.assert_allclose(a["velocity"], tr.actuator_rates(), atol=1e-7)
    np.testing.assert_allclose(a["acceleration"], tr.actuator_accels(), atol=1e-6)
    np.testing.assert_allclose(a["effort"], [-162796.43, -26991.13, 132204.08, -7114.36, -86095.56], atol=0.01)
    c = r["constraint"]
    assert c["force"] == pytest.approx(-24183.43, abs=0.01)
    assert c["rod_torsion"] == pytest.approx(12805.27, abs=0.01)
    assert c["Tc"] == pytest.approx(2792.745866, abs=1e-5)
    assert np.array(r["jacobian"]).shape == (6, 6)
    assert r["condition_number"] > 1
    assert any("r3" in w for w in r["warnings"])           # q* has r3 = 1.3157 m > leg_max = 1.3 m


def test_singular_pose_gives_null_efforts_and_a_warning(capsys):
    r = run_json(capsys, "inverse", "--q", 0, 0.1, 0, 0, 1.1, "--wrench", *PAPER_WRENCH)
    assert r["actuators"]["effort"] is None and r["constraint"]["force"] is None
    assert any("singular" in w for w in r["warnings"])


def test_inadmissible_twist_refused_then_projected(capsys):
    code, out, err = run(capsys, "inverse", "--q", *Q_STAR, "--twist", 0.1, 0, 0, 0, 0, 0)
    assert code == 2 and "off the 5-DoF constraint" in err and err.count("\n") == 1
    r = run_json(capsys, "inverse", "--q", *Q_STAR, "--twist", 0.1, 0, 0, 0, 0, 0, "--project")
    assert r["twist"][0] == pytest.approx(0.0, abs=1e-15)    # v_x recomputed: zero for a twist with omega = v_y = 0
    assert any("projected" in w for w in r["warnings"])


@pytest.mark.parametrize("args, match", [
    (["inverse", "--q", "nan", 0, 0, 0, 1], "NaN or Inf"),
    (["inverse", "--q", 0, 1.6, 0, 0, 1], "below 90 deg"),
    (["forward", "--actuators", 1, -1, 1, 0, 0], "must be positive"),
    (["inverse", "--q", 0, 0, 0, 0, 1, "--config", "/nonexistent.yaml"], "No such file"),
])
def test_bad_input_exit_2_with_one_line(capsys, args, match):
    code, out, err = run(capsys, *args)
    assert code == 2 and match in err and err.count("\n") == 1 and out == ""


def test_forward_json_contains_the_original_pose(capsys):
    tr = Trajectory(GEOM, Q_STAR, QD_STAR, QDD_STAR)
    inv = run_json(capsys, "inverse", "--q", *Q_STAR)
    r = run_json(capsys, "forward", "--actuators", *inv["actuators"]["position"],
                 "--rates", *tr.actuator_rates(), "--accels", *tr.actuator_accels())
    assert r["status"] == "ok"
    match = [s for s in r["solutions"] if np.max(np.abs(np.array(s["q"]) - Q_STAR)) < 1e-9]
    assert len(match) == 1
    np.testing.assert_allclose(match[0]["twist"], tr.twist(), atol=1e-7)
    np.testing.assert_allclose(match[0]["accel"], tr.accel(), atol=1e-6)


def test_forward_statuses(capsys):
    assert run_json(capsys, "forward", "--actuators", 1.2, 1.1, 1.2, 0, 0)["status"] == "continuum"
    r = run_json(capsys, "forward", "--actuators", 0.1, 0.1, 3, 0.2, 0.1)
    assert r["status"] == "no_solution" and r["solutions"] == []


def test_forward_reports_flipped_modes(capsys):
    """Regression: modes with |beta| >= 90 deg were counted but not reported; they are real assembly modes."""
    q = np.array([0.2, 2.0, 0.3, -0.1, 1.0])                        # the platform flipped through R1 || R4
    r = run_json(capsys, "forward", "--actuators", *independent_actuators(GEOM, q))
    flipped = [s for s in r["solutions"] if not s["upright"]]
    assert any(np.max(np.abs(np.array(s["q"]) - q)) < 1e-9 for s in flipped)
    assert all(s["upright"] == (abs(s["q"][1]) < np.pi / 2) for s in r["solutions"])


def test_table_output_shows_units(capsys):
    code, out, _ = run(capsys, "inverse", "--q", *Q_STAR, "--wrench", *PAPER_WRENCH)
    assert code == 0 and "rad/s" in out and " N m" in out and "condition number" in out


def test_inverse_with_the_example_mass_model_gives_dynamic_efforts(capsys):
    """--config with a mass model: a `dynamics` block whose total is actuators.effort, and the power balance
    efforts . rates = dE/dt - P_ext of the independent body-energy model; no block without masses."""
    from pathlib import Path

    from energy_oracle import energy

    from upu5dof_ros.config import load_settings
    example = Path(__file__).resolve().parent.parent / "msg_config" / "upu5dof_dynamics_example.yaml"
    tr = Trajectory(GEOM, Q_STAR, QD_STAR, QDD_STAR)
    wrench = np.array([30.0, -20.0, 50.0, 4.0, -3.0, 2.0])
    args = ("inverse", "--q", *Q_STAR, "--twist", *tr.twist(), "--accel", *tr.accel(), "--wrench", *wrench,
            "--project")
    r = run_json(capsys, *args, "--config", example)
    d = r["dynamics"]
    np.testing.assert_array_equal(r["actuators"]["effort"], d["efforts"])
    assert r["constraint"]["force"] == d["constraint_force"]["total"]
    np.testing.assert_allclose(np.sum([d[p] for p in ("static", "gravity", "inertial")], axis=0), d["efforts"],
                               rtol=1e-12, atol=1e-9)
    mass = load_settings(example).mass
    p_act = np.dot(d["efforts"], tr.actuator_rates())
    dEdt = derivative(lambda t: energy(GEOM, mass, tr.q, t), 0.0, h=1e-3)
    assert abs(p_act - (dEdt - wrench @ tr.twist())) <= 1e-6 * (abs(p_act) + abs(dEdt))
    assert "dynamics" not in run_json(capsys, *args)
