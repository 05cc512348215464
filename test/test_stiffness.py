"""Stiffness (core.stiffness, `upu5dof stiffness`): K against finite differences of the springs' restoring
wrench, the load term against finite differences of J^T at fixed efforts, the tip figures against a direct
computation at the tip, the deflection against the springs' nonlinear equilibrium, symmetry and positive
definiteness, the refusal of singular poses and of bad input, the parameters and the command.

The oracle below is written from the geometric definitions only (Eq. 3 joints, R = Rz Rx Ry, the six joint
coordinates of docs/stiffness.md): it shares no code with core.stiffness (nor with the kernels' J).
"""
import argparse
import json
import math

import numpy as np
import pytest

from upu5dof_ros.cli import jsonable
from upu5dof_ros.cli_stiffness import add_stiffness_parser, print_stiffness_table, stiffness_command
from upu5dof_ros.config import settings_from_values
from upu5dof_ros.core.backend import compiled
from upu5dof_ros.core.errors import ConfigError, NonFiniteInputError, SingularPoseError, Upu5dofError
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.mass import MassModel
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.core.stiffness import StiffnessModel, stiffness, stiffness_batch
from upu5dof_ros.core.tool import Tool

pytestmark = pytest.mark.core

GEOM = Geometry()
MODEL = StiffnessModel(leg_axial=(1.2e8, 0.9e8, 1.1e8), rotary=(0.8e7, 1.3e7), constraint=3e8)
K = np.array([1.2e8, 0.9e8, 1.1e8, 0.8e7, 1.3e7, 3e8])
N_POSES = 20 if compiled() else 4
PAPER = np.array([-20e3, 30e3, 60e3, -300.0, -300.0, 1000.0])     # the paper's example load (Sec. 4)
OFFSET = np.array([0.05, -0.03, 0.12])                             # a tool tip off the platform's axes

# ---- the oracle: joint coordinates of any platform pose (o, R), and finite differences ----------------------
SE, SP = 1.0 / math.sqrt(3.0), 0.6 / math.sqrt(3.0)                # circumradii E, e
BASE = SE * np.array([[math.sqrt(3) / 2, -0.5, 0.0], [0.0, 1.0, 0.0], [-math.sqrt(3) / 2, -0.5, 0.0]])
PLAT = SP * np.array([[math.sqrt(3) / 2, -0.5, 0.0], [0.0, 1.0, 0.0], [-math.sqrt(3) / 2, -0.5, 0.0]])


def rot(al, be, la):
    ca, sa, cb, sb, cl, sl = math.cos(al), math.sin(al), math.cos(be), math.sin(be), math.cos(la), math.sin(la)
    Rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
    Rx = np.array([[1, 0, 0], [0, cb, -sb], [0, sb, cb]])
    Ry = np.array([[cl, 0, sl], [0, 1, 0], [-sl, 0, cl]])
    return Rz @ Rx @ Ry


def pose(q):
    return np.array([(SE - q[3]) * math.tan(q[0]), q[3], q[4]]), rot(q[0], q[1], q[2])


def expm(w):
    th = np.linalg.norm(w)
    if th == 0.0:
        return np.eye(3)
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    return np.eye(3) + math.sin(th) / th * W + (1 - math.cos(th)) / th ** 2 * W @ W


def theta(o, R):
    """r1, r2 (the UPU stroke beside the lateral shift u), r3, alpha, lambda (Z-X-Y angles of R), u."""
    rho = o + PLAT @ R.T - BASE
    al, la = math.atan2(-R[0, 1], R[1, 1]), math.atan2(-R[2, 0], R[2, 2])
    u = math.cos(al) * rho[1, 0] + math.sin(al) * rho[1, 1]        # a2's offset from the leg's plane through A2
    return np.array([np.linalg.norm(rho[0]), math.sqrt(rho[1] @ rho[1] - u * u), np.linalg.norm(rho[2]), al, la, u])


def moved(o, R, x, d=None):
    """The pose displaced by the twist x = [dv; dw] taken at o (d None) or at the tip o + R d."""
    R2 = expm(x[3:]) @ R
    return (o + x[:3], R2) if d is None else (o + R @ d + x[:3] - R2 @ d, R2)


def jac(o, R, d=None, h=1e-5):
    """d theta / d twist (4th-order central differences)."""
    J = np.empty((6, 6))
    for j in range(6):
        x = np.zeros(6)
        x[j] = h
        t = [theta(*moved(o, R, s * x, d)) for s in (2, 1, -1, -2)]
        J[:, j] = (-t[0] + 8 * t[1] - 8 * t[2] + t[3]) / (12 * h)
    return J


def restoring(o, R, th0, d, x):
    """The springs' wrench on the platform (at o or at the tip) at the displaced pose: -J^T k (theta - theta_0)."""
    o2, R2 = moved(o, R, x, d)
    return -jac(o2, R2, d).T @ (K * (theta(o2, R2) - th0))


def stiffness_fd(q, wrench_at_point, d=None, h=1e-5):
    """-d(restoring wrench)/dx with the springs preloaded to balance the load (efforts from the oracle's J)."""
    o, R = pose(q)
    f = -np.linalg.solve(jac(o, R, d).T, wrench_at_point)          # J^T f + W = 0: the preload
    th0 = theta(o, R) + f / K                                      # f = -k (theta - theta_0)
    out = np.empty((6, 6))
    for j in range(6):
        x = np.zeros(6)
        x[j] = h
        out[:, j] = -(restoring(o, R, th0, d, x) - restoring(o, R, th0, d, -x)) / (2 * h)
    return out, f


def regular_poses(n, seed):
    rng, out = np.random.default_rng(seed), []
    while len(out) < n:
        q = np.r_[rng.uniform(-0.5, 0.5, 3), rng.uniform(-0.2, 0.2), rng.uniform(0.95, 1.3)]
        s = solve_inverse(GEOM, q)
        if s.regular and s.condition < 200.0:
            out.append(q)
    return out


def rel(a, b, scale=None):
    return float(np.abs(a - b).max() / (np.abs(b).max() if scale is None else scale))


# ---- the core ----------------------------------------------------------------------------------------------
def test_the_oracle_coordinates_have_the_rows_of_J():
    """The six coordinates' gradient is J of Eq. 12a (kernel), row 6 the reciprocal wrench [c; d x c]."""
    for q in regular_poses(3, 1):
        assert rel(jac(*pose(q)), solve_inverse(GEOM, q).J) < 1e-8


@pytest.mark.parametrize("seed", [2, 3])
def test_K_matches_the_springs_restoring_wrench(seed):
    tool = Tool(offset=(0.0, 0.0, 0.0))
    for q in regular_poses(2, seed):
        K_fd, _ = stiffness_fd(q, np.zeros(6))
        assert rel(stiffness(GEOM, MODEL, tool, q).K_o, K_fd) < 1e-7


def test_load_term_matches_finite_differences_of_JT_at_fixed_efforts():
    """Paper's load at o (tool at o, so no lever term): G = -d(J^T f)/dx, and K_o = J^T k J + G as the loaded springs'
    restoring wrench says."""
    tool = Tool(offset=(0.0, 0.0, 0.0))
    for q in [np.array([0.31, -0.22, 0.27, 0.08, 1.12]), *regular_poses(1, 4)]:
        o, R = pose(q)
        res = stiffness(GEOM, MODEL, tool, q, PAPER)
        f = -np.linalg.solve(jac(o, R).T, PAPER)
        assert rel(res.efforts, f) < 1e-8
        G_fd = np.empty((6, 6))
        for j in range(6):
            x = np.zeros(6)
            x[j] = 1e-5
            G_fd[:, j] = -(jac(*moved(o, R, x)).T @ f - jac(*moved(o, R, -x)).T @ f) / 2e-5
        assert rel(res.load_term, G_fd) < 1e-4
        assert np.abs(G_fd).max() > 1e-4 * np.abs(res.K_o).max()     # the term is resolved, not noise
        K_fd, _ = stiffness_fd(q, PAPER)
        assert rel(res.K_o, K_fd, scale=np.abs(G_fd).max()) < 1e-4


@pytest.mark.parametrize("load", ["none", "force", "force+torque"])
def test_tip_figures_match_a_direct_computation_at_the_tip(load):
    """K_tool against the springs' restoring wrench for twists and a dead load at the tip (no adjoint used)."""
    tool = Tool(offset=tuple(OFFSET))
    W = {"none": np.zeros(6), "force": np.r_[PAPER[:3], 0, 0, 0], "force+torque": PAPER}[load]
    for q in regular_poses(2, 5):
        res = stiffness(GEOM, MODEL, tool, q, None if load == "none" else W)
        K_fd, _ = stiffness_fd(q, W, d=OFFSET)
        assert rel(res.K_tool, K_fd) < 1e-7
        assert rel(res.C_tool @ res.K_tool, np.eye(6), 1.0) < 1e-8
        o, R = pose(q)
        assert np.allclose(res.tip, o + R @ OFFSET, atol=1e-12)
        if load != "none":
            assert np.allclose(res.deflection, res.C_tool @ W, rtol=1e-12, atol=0.0)


def test_a_torque_makes_K_non_symmetric_by_its_skew():
    """A dead torque is not conservative: K_tool - K_tool^T = -[T]x in the rotation block, 0 elsewhere."""
    T = np.array([-300.0, -300.0, 1000.0])
    res = stiffness(GEOM, MODEL, Tool(offset=tuple(OFFSET)), [0.31, -0.22, 0.27, 0.08, 1.12], np.r_[0, 0, 0, T])
    skew = np.array([[0, -T[2], T[1]], [T[2], 0, -T[0]], [-T[1], T[0], 0]])
    A = res.K_tool - res.K_tool.T
    assert np.allclose(A[3:, 3:], -skew, atol=1e-6 * np.abs(res.K_tool).max())
    assert np.abs(A[:3]).max() < 1e-6 * np.abs(res.K_tool).max()


def test_deflection_matches_the_springs_equilibrium():
    """A small load at the tip: the platform's equilibrium with relaxed springs at q (Newton on the oracle) moves the
    tip by C_tool W to first order."""
    tool, q = Tool(offset=tuple(OFFSET)), np.array([0.3, 0.1, -0.25, 0.05, 1.15])
    W = np.array([150.0, -400.0, 250.0, 20.0, -10.0, 15.0])
    o, R = pose(q)
    th0, K0 = theta(o, R), jac(o, R, OFFSET).T @ (K[:, None] * jac(o, R, OFFSET))
    x = np.zeros(6)
    for _ in range(30):                      # quasi-Newton: restoring(x) + W = 0
        step = np.linalg.solve(K0, restoring(o, R, th0, OFFSET, x) + W)
        x += step
        if np.abs(step).max() < 1e-13:
            break
    d = stiffness(GEOM, MODEL, tool, q, W).deflection
    assert np.abs(x - d).max() < 2e-3 * np.abs(x).max()
    assert np.abs(x).max() > 1e-6                                    # the load is felt


def test_symmetric_positive_definite_at_regular_poses():
    tool = Tool()
    for q in regular_poses(N_POSES, 6):
        for W in (None, np.r_[PAPER[:3] / 10, 0, 0, 0]):          # no load; a pure force at the tip: conservative
            res = stiffness(GEOM, MODEL, tool, q, W)
            for M in (res.K_o, res.K_tool):
                assert rel(M, M.T) < 1e-9
                assert np.linalg.eigvalsh(0.5 * (M + M.T)).min() > 0.0
            lam = np.linalg.eigvalsh(0.5 * (res.C_tool[:3, :3] + res.C_tool[:3, :3].T))
            assert res.under_force_stiffness == pytest.approx(1.0 / lam.max(), rel=1e-9)
            Kt = np.linalg.eigvalsh(res.K_tool[:3, :3])
            assert res.min_translational_stiffness == pytest.approx(Kt.min(), rel=1e-9)
            assert np.linalg.norm(res.K_tool[:3, :3] @ res.weakest_direction) == pytest.approx(Kt.min(), rel=1e-9)
            assert np.linalg.norm(res.C_tool[:3, :3] @ res.under_force_direction) == pytest.approx(lam.max(),
                                                                                                  rel=1e-9)
            assert np.linalg.norm(res.weakest_direction) == pytest.approx(1.0)
            assert res.under_force_stiffness <= res.min_translational_stiffness * (1 + 1e-12)


def test_closed_form_eigen_of_one_pose_matches_numpy():
    """The 3x3 eigen-solution every figure uses (the kernel's Jacobi rotations) against numpy's eigh, with (near)
    double roots."""
    from upu5dof_ros.core.stiffness import _eig3
    rng = np.random.default_rng(8)
    cases = [np.diag([1.0, 1.0, 2.0]), np.eye(3) * 3e8, np.diag([5.0, 7.0, 7.0 * (1 + 1e-9)])]
    for _ in range(200):
        Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        cases.append(Q @ np.diag(10.0 ** rng.uniform(-3, 3, 3)) @ Q.T * 1e8)
    for M in cases:
        (lo, _, u_lo), (_, hi, u_hi) = _eig3(M.tolist()), _eig3(M.tolist(), want_low=False)
        lam, vec = np.linalg.eigh(M)
        assert lo == pytest.approx(lam[0], rel=1e-9, abs=1e-12 * lam[2]) and hi == pytest.approx(lam[2], rel=1e-12)
        for u, lam_u in ((u_lo, lo), (u_hi, hi)):
            assert np.linalg.norm(u) == pytest.approx(1.0)
            assert np.linalg.norm(M @ u - lam_u * np.asarray(u)) < 1e-8 * lam[2]


def test_singular_pose_refused_and_flagged_in_a_batch():
    q = [0.0, 0.1, 0.0, 0.02, 1.1]                                  # the alpha = lambda = 0 slice
    with pytest.raises(SingularPoseError, match=r"singular slice.*C = K\^-1 does not exist"):
        stiffness(GEOM, MODEL, Tool(), q)
    with pytest.raises(SingularPoseError, match="J is singular"):
        stiffness(GEOM, MODEL, Tool(), q, PAPER)
    b = stiffness_batch(GEOM, MODEL, Tool(), np.array([[0.15, 0, 0.2, 0, 1.1], q]), PAPER)
    assert b.regular.tolist() == [True, False]
    assert np.isnan(b.K_tool[1]).all() and np.isnan(b.min_translational_stiffness[1])
    assert np.isfinite(b.K_tool[0]).all() and np.isfinite(b.deflection[0]).all()


@pytest.mark.parametrize("mass", [None, MassModel(platform_mass=24.0, platform_com=(0, 0, 0.01), lower_mass=13.0,
                                                   lower_com=0.375, upper_mass=6.0, upper_com=0.3)])
def test_batch_equals_single_poses(mass):
    Q = np.array(regular_poses(4, 7))
    tool = Tool(offset=tuple(OFFSET))
    for W in (None, PAPER):
        b = stiffness_batch(GEOM, MODEL, tool, Q, W, mass=mass)
        for n, q in enumerate(Q):
            s = stiffness(GEOM, MODEL, tool, q, W, mass=mass)
            assert rel(b.K_tool[n], s.K_tool) < 1e-10 and rel(b.C_tool[n], s.C_tool) < 1e-10
            assert b.min_translational_stiffness[n] == pytest.approx(s.min_translational_stiffness, rel=1e-10)
            assert np.allclose(b.weakest_direction[n], s.weakest_direction, atol=1e-9)
            assert b.under_force_stiffness[n] == pytest.approx(s.under_force_stiffness, rel=1e-10)
            assert np.allclose(b.under_force_direction[n], s.under_force_direction, atol=1e-9)
            assert (W is None and mass is None) == (s.load_term is None)


def test_weights_preload_the_springs():
    """With a mass model and no wrench, the efforts are the weights' (solve_inverse with the mass model)."""
    mass = MassModel(platform_mass=500.0, platform_com=(0, 0, 0.01))
    q = [0.3, 0.1, -0.25, 0.05, 1.15]
    res = stiffness(GEOM, MODEL, Tool(), q, mass=mass)
    assert np.allclose(res.efforts, solve_inverse(GEOM, q, mass=mass).efforts, rtol=1e-12)
    assert res.deflection is None and res.load_term is not None


@pytest.mark.parametrize("q, wrench, error, match", [
    ([float("nan"), 0, 0.2, 0, 1.1], None, NonFiniteInputError, "NaN or Inf"),
    ([0.15, 0, 0.2, 0, 1.1], [0, 0, math.inf, 0, 0, 0], NonFiniteInputError, "wrench contains NaN or Inf"),
    ([0.15, 0, 0.2, 0, 1.1], [0, 0, 1], Upu5dofError, "wrench"),
])
def test_bad_input_refused(q, wrench, error, match):
    with pytest.raises(error, match=match):
        stiffness(GEOM, MODEL, Tool(), q, wrench)


@pytest.mark.parametrize("values, match", [
    ({"stiffness.constraint": 0.0}, "stiffness.constraint = 0.0 outside its range"),
    ({"stiffness.constraint": math.inf}, "outside its range"),
    ({"stiffness.leg_axial": [1e8, -1.0, 1e8]}, r"stiffness.leg_axial must be 3 finite stiffness\(es\) > 0"),
    ({"stiffness.rotary": [1e7, 0.0]}, r"stiffness.rotary must be 2 finite stiffness\(es\) > 0"),
    ({"stiffness.rotary": [1e7, math.inf]}, "stiffness.rotary"),
    ({"stiffness.leg_axial": [1e8, 1e8]}, "stiffness.leg_axial must be 3"),
    ({"stiffness.leg_axial": [1e8, "a", 1e8]}, "stiffness.leg_axial must be 3 number"),
])
def test_parameters_refuse_zero_inf_and_bad_shapes(values, match):
    with pytest.raises(ConfigError, match=match):
        settings_from_values(values)
    assert settings_from_values({}).stiffness == StiffnessModel()


@pytest.mark.parametrize("kwargs", [{"constraint": 0.0}, {"constraint": math.inf}, {"rotary": (1e7, math.nan)},
                                    {"leg_axial": 1e8}, {"constraint": True}])
def test_the_model_refuses_zero_inf_nan_and_bad_shapes(kwargs):
    with pytest.raises(ConfigError, match=r"stiffness\.(constraint|rotary|leg_axial) must be"):
        StiffnessModel(**kwargs)


# ---- the command -------------------------------------------------------------------------------------------
def _args(*argv):
    p = argparse.ArgumentParser()
    add_stiffness_parser(p.add_subparsers(dest="command"))
    return p.parse_args(["stiffness", *argv])


def test_command_json_and_units(capsys):
    settings = settings_from_values({})
    r = stiffness_command(_args("--q", "0.15", "0", "0.2", "0", "1.1", "--wrench", *map(str, PAPER)), settings)
    text = json.dumps(jsonable(r), allow_nan=False)
    out = json.loads(text)
    assert np.shape(out["K_o"]) == (6, 6) and np.shape(out["K_tool"]) == (6, 6)
    assert len(out["weakest_direction"]) == 3 and len(out["deflection"]) == 6
    direct = stiffness(GEOM, settings.stiffness, settings.bodies.tool, [0.15, 0, 0.2, 0, 1.1], PAPER)
    assert out["min_translational_stiffness"] == pytest.approx(direct.min_translational_stiffness, rel=1e-12)
    print_stiffness_table(r)
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("weakest tip stiffness"))
    value = float(line.split(":")[1].split("N/um")[0])
    assert value == pytest.approx(direct.min_translational_stiffness / 1e6, rel=1e-3)
    plain = stiffness_command(_args("--q", "0.15", "0", "0.2", "0", "1.1"), settings)
    assert plain["deflection"] is None and plain["load_term"] is None


def test_command_refuses_a_singular_pose_with_one_line():
    with pytest.raises(SingularPoseError) as err:
        stiffness_command(_args("--q", "0", "0.1", "0", "0", "1.1"), settings_from_values({}))
    assert "\n" not in str(err.value)
