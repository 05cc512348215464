"""Every path against the others: single-pose calls vs batch calls on three geometries (random, near-singular and
projected inputs, FK statuses and solution sets), compiled kernels vs the same source interpreted (UPU5DOF_JIT=0),
the kernels' small linear algebra vs LAPACK, and bad input giving the same error on every path."""
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from helpers import GEOM, independent_actuators
from path_cases import GEOMETRIES, N, evaluate, evaluate_all, inputs, poses

from upu5dof_ros.core.errors import InputShapeError, LegLengthError, NonFiniteInputError, PoseDomainError
from upu5dof_ros.core.forward import forward_displacement
from upu5dof_ros.core.motion import track_motion
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.inverse import inverse_displacement
from upu5dof_ros.core.jacobian import jacobian
from upu5dof_ros.core.kernels import JIT
from upu5dof_ros.core.linalg import solve_batch
from upu5dof_ros.core.pose import position_quaternion_to_q, q_to_position_quaternion
from upu5dof_ros.core.singularity import condition_number, normalized_jacobian
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.core.motion import forward_modes

pytestmark = pytest.mark.core


@pytest.fixture(scope="module", params=GEOMETRIES, ids=lambda g: f"L{g[0]}-l{g[1]}")
def case(request):
    geom = Geometry(*request.param)
    return geom, evaluate(geom)


def test_single_pose_chain_equals_batch_calls(case):
    geom, c = case
    for key, tol in (("legs", 1e-14), ("a", 1e-14), ("R", 1e-15), ("Q", 1e-12), ("J", 1e-12), ("V", 1e-12),
                     ("A", 1e-11), ("ain", 1e-11)):
        scale = max(1.0, np.max(np.abs(c["b_" + key])))
        np.testing.assert_allclose(c["s_" + key], c["b_" + key], atol=tol * scale, err_msg=key)
    regular = np.isfinite(c["s_f"]).all(-1)
    assert regular.sum() >= 3 * N // 4                 # the near-singular quarter may be singular; the rest is not
    f_scale = np.max(np.abs(c["b_f"][regular]), axis=1, keepdims=True)
    np.testing.assert_allclose(c["s_f"][regular] / f_scale, c["b_f"][regular] / f_scale, atol=1e-10)
    np.testing.assert_allclose(c["s_cond"], c["b_cond"], rtol=1e-12)
    assert np.all(c["s_notes"] >= 2)                   # random twists and accelerations were projected, and said so


def test_fused_batch_chain_equals_single_pose_chain(case):
    geom, c = case
    np.testing.assert_allclose(c["z_act"][:, :3], c["s_legs"], rtol=1e-14)
    np.testing.assert_allclose(c["z_J"], c["s_J"], atol=1e-12 * np.abs(c["s_J"]).max())
    np.testing.assert_allclose(c["z_ain"], c["s_ain"], atol=1e-10 * max(1.0, np.abs(c["s_ain"]).max()))
    np.testing.assert_allclose(c["z_rates"], np.einsum("nij,nj->ni", c["b_J"], c["s_V"])[:, :5], atol=1e-12)
    np.testing.assert_array_equal(np.isnan(c["z_f"]), np.isnan(c["s_f"]))          # the same poses are singular
    regular = np.isfinite(c["s_f"]).all(-1)
    scale = np.abs(c["s_f"][regular]).max(1, keepdims=True)
    np.testing.assert_allclose(c["z_f"][regular] / scale, c["s_f"][regular] / scale, atol=1e-10)


def test_projection_makes_the_motion_admissible(case):
    geom, c = case
    residual = np.einsum("nj,nj->n", c["b_J"][:, 5, :], c["s_V"])
    assert np.max(np.abs(residual)) < 1e-12 * np.max(np.abs(c["s_V"]))
    np.testing.assert_allclose(c["s_V"][:, 1:], inputs(geom)[1][:, 1:], rtol=0, atol=0)   # only v_x changes
    assert np.max(np.abs(c["s_ain"][:, 5])) < 1e-10


def test_forward_one_call_equals_batch(case):
    geom, c = case
    np.testing.assert_array_equal(c["f1_status"], c["fb_status"])
    np.testing.assert_array_equal(c["f1_real"], c["fb_real"])
    np.testing.assert_array_equal(c["f1_upright"], c["fb_upright"])
    np.testing.assert_allclose(c["f1_q"], c["fb_q"], atol=1e-12)
    assert np.array_equal(c["fm_count"], c["fb_real"].sum(-1))      # forward_modes lists every real mode


def test_forward_round_trip_and_tracking(case):
    geom, c = case
    generic = slice(0, 3 * N // 4)                                  # away from the self-motion slice
    q = c["q"][generic]
    assert np.all(c["fb_status"][generic] == "ok")
    err = np.where(c["fb_upright"][generic], np.abs(c["fb_q"][generic] - q[:, None, :]).max(-1), np.inf).min(-1)
    assert np.max(err) < 1e-9
    np.testing.assert_allclose(c["t_q"][generic], q, atol=1e-9)
    real = c["fb_real"]
    back = independent_actuators(geom, c["fb_q"][real])
    act = np.repeat(np.arange(len(real)), real.sum(-1))
    ik_act = inverse_displacement(geom, c["q"]).actuators
    ref = np.vstack([ik_act, [[1.1, 1.15, 1.2, 0.0, 0.0], [0.1, 0.1, 3.0, 0.2, 0.1]]])[:len(real)]
    assert np.max(np.abs(back - ref[act])) < 1e-9                  # every mode, flipped ones too, gives the legs


def test_forward_motion_inverts_the_inverse_chain(case):
    geom, c = case
    generic = slice(0, 3 * N // 4)
    np.testing.assert_allclose(c["m_V"][generic], c["b_V"][generic], atol=1e-9)
    np.testing.assert_allclose(c["m_A"][generic], c["b_A"][generic], atol=1e-7)
    np.testing.assert_allclose(c["m_pos"], inverse_displacement(geom, c["q"]).o, atol=1e-15)


@pytest.mark.skipif(not JIT, reason="numba not active in this process: nothing compiled to compare against")
def test_compiled_kernels_equal_the_interpreted_source(tmp_path):
    """The same inputs through numba and through the interpreter (a subprocess with UPU5DOF_JIT=0)."""
    out = tmp_path / "interpreted.npz"
    here = Path(__file__).resolve().parent
    env = {**os.environ, "UPU5DOF_JIT": "0",
           "PYTHONPATH": os.pathsep.join([str(here), os.environ.get("PYTHONPATH", "")])}
    subprocess.run([sys.executable, str(here / "path_cases.py"), str(out)], check=True, env=env, timeout=600)
    interpreted = dict(np.load(out))
    compiled = evaluate_all()
    assert interpreted.keys() == compiled.keys()
    for key, value in compiled.items():
        if value.dtype.kind in "fc":
            # FK solutions stop at the Newton tolerance: near the singular slice they agree to its accuracy only
            # (the round-trip tolerance), everything else to rounding.
            tol = 1e-9 if key.split("_")[2] in ("fb", "f1", "t", "m") else 1e-12
            np.testing.assert_allclose(value, interpreted[key], rtol=tol, atol=tol * max(1.0, np.nanmax(
                np.abs(value), initial=0.0)), err_msg=key)
        else:
            np.testing.assert_array_equal(value, interpreted[key], err_msg=key)


def test_condition_number_equals_lapack_svd():
    rng = np.random.default_rng(90)
    for L, l in GEOMETRIES:
        geom = Geometry(L, l)
        J = jacobian(inverse_displacement(geom, np.vstack([poses(geom, rng, 400)])))
        s = np.linalg.svd(normalized_jacobian(geom, J), compute_uv=False)
        want = s[:, 0] / s[:, -1]
        # LAPACK's smallest singular value is accurate to eps * sigma_max, so its condition number to eps * cond
        rel = np.abs(condition_number(geom, J) - want) / want
        assert np.all(rel <= np.maximum(1e-11, 100 * np.finfo(float).eps * want)), rel.max()
        assert want.max() > 1e6                                     # the near-singular poses were exercised


def test_small_solver_equals_lapack():
    rng = np.random.default_rng(91)
    M = rng.normal(size=(500, 6, 6)) * 10 ** rng.uniform(-3, 3, (500, 6, 1))    # badly scaled rows
    b = rng.normal(size=(500, 6))
    for transpose in (False, True):
        x, det, ratio = solve_batch(M, b, transpose)
        Mt = np.swapaxes(M, 1, 2) if transpose else M
        np.testing.assert_allclose(det, np.linalg.det(M), rtol=1e-10)
        norms = np.prod(np.linalg.norm(Mt, axis=-1), axis=-1)
        np.testing.assert_allclose(ratio, np.abs(np.linalg.det(M)) / norms, rtol=1e-10)
        ok = ratio >= 1e-12                            # below: refused as singular, x = 0
        assert ok.sum() > 250 and np.all(x[~ok] == 0.0)
        want = np.linalg.solve(Mt[ok], b[ok][..., None])[..., 0]
        np.testing.assert_allclose(x[ok], want, rtol=1e-6, atol=1e-9 * np.abs(want).max())
    singular = np.ones((1, 6, 6))
    assert solve_batch(singular, np.ones((1, 6)))[2][0] < 1e-12


def test_flipped_assembly_modes_are_reported_not_tracked():
    """A pose with beta beyond 90 deg is a real mode: reported with upright False, never chosen by the tracking."""
    q = np.array([0.2, 2.0, 0.3, -0.1, 1.0])                        # platform flipped through R1 || R4
    act = independent_actuators(GEOM, q)
    sols = forward_displacement(GEOM, act)
    flipped = sols.q[sols.real & ~sols.upright]
    assert sols.status == "ok" and len(flipped) >= 1
    assert np.min(np.abs(flipped - q).max(-1)) < 1e-9
    status, modes, n_flipped = forward_modes(GEOM, act)
    assert n_flipped == len(flipped) and sum(not m.upright for m in modes) == n_flipped
    tr = track_motion(GEOM, act, q * [1, 0, 1, 1, 1])
    assert tr.q is None or abs(tr.q[1]) < np.pi / 2


BAD_Q = [([0, 0, np.nan, 0, 1], NonFiniteInputError, "pose parameters q contains NaN or Inf"),
         ([0, 1.5708, 0, 0, 1], PoseDomainError, r"\|beta\| must be below 90 deg"),
         ([1.5708, 0, 0, 0, 1], PoseDomainError, r"\|alpha\| must be below 90 deg"),
         ([0, 0, 0, 1], InputShapeError, "must have 5 values")]


@pytest.mark.parametrize("q, err, match", BAD_Q)
def test_bad_pose_same_error_on_every_path(q, err, match):
    messages = []
    for call in (lambda: solve_inverse(GEOM, q), lambda: inverse_displacement(GEOM, q),
                 lambda: q_to_position_quaternion(GEOM, q), lambda: inverse_displacement(GEOM, [q, q])):
        with pytest.raises(err, match=match) as info:
            call()
        messages.append(str(info.value))
    assert messages[0] == messages[1] == messages[2]
    assert messages[3].startswith(messages[0].split(" (first")[0]) or err is InputShapeError


BAD_ACT = [([np.nan, 1, 1, 0, 0], NonFiniteInputError, "NaN or Inf"),
           ([1.0, 0.0, 1, 0, 0], LegLengthError, "must be positive"),
           ([1.0, 1.0, 1, 1.6, 0], PoseDomainError, r"\|alpha\| must be below 90 deg")]


@pytest.mark.parametrize("act, err, match", BAD_ACT)
def test_bad_actuators_same_error_on_every_path(act, err, match):
    messages = []
    for call in (lambda: forward_displacement(GEOM, act), lambda: track_motion(GEOM, act, np.zeros(5)),
                 lambda: forward_modes(GEOM, act), lambda: forward_displacement(GEOM, [act, act])):
        with pytest.raises(err, match=match) as info:
            call()
        messages.append(str(info.value))
    assert messages[0] == messages[1] == messages[2]
    assert messages[3] == messages[0] + " (first at index 0)"


def test_single_pose_decomposition_equals_batch():
    """The Z-X-Y decomposition inside the single-pose chain (solve_pose) against the batch one."""
    from upu5dof_ros.core.solve import solve_pose
    rng = np.random.default_rng(92)
    q = poses(GEOM, rng, 300)[:225]                                  # generic poses (off the singular slice)
    pos, quat = q_to_position_quaternion(GEOM, q)
    qb, resb = position_quaternion_to_q(GEOM, pos + [[0.01, 0, 0]], quat)
    for k in range(len(q)):
        sol = solve_pose(GEOM, pos[k] + [0.01, 0, 0], quat[k], policy="project", tolerance=1e-6)
        np.testing.assert_allclose(sol.q, qb[k], atol=1e-15)
        assert sol.notes[0].startswith("pose position (Xo) projected") and "0.01 m" in sol.notes[0]
    np.testing.assert_allclose(resb, 0.01, atol=1e-12)
    np.testing.assert_allclose(qb, q, atol=1e-12)
    with pytest.raises(PoseDomainError, match=r"\|alpha\| must be below 90 deg"):
        solve_pose(GEOM, [0, 0, 1], [np.sin(0.8), 0, 0, np.cos(0.8)])   # Rx(1.6): the decomposition gives alpha = pi


@pytest.mark.parametrize("policy", ["reject", "project"])
def test_stream_solver_equals_solve_pose(policy):
    """PoseSolver (the nodes' prepared buffer) against solve_pose: same numbers, notes and errors."""
    from upu5dof_ros.core.geometry import Limits
    from upu5dof_ros.core.solve import PoseSolver, solve_pose
    q, V, A, W = inputs(GEOM, seed=11)
    pos, quat = q_to_position_quaternion(GEOM, q)
    pos[::3, 0] += 1e-3                                              # every third pose off the constraint (Xo)
    lim = Limits()
    solver = PoseSolver(GEOM, policy, 1e-6, lim)
    for k in range(len(q)):
        args = (pos[k], quat[k], V[k] if k % 2 else None, A[k] if k % 4 == 1 else None, W[k])
        try:
            want = solve_pose(GEOM, *args, policy=policy, tolerance=1e-6, limits=lim)
        except Exception as exc:                                     # noqa: BLE001 - compared below
            with pytest.raises(type(exc), match=f"^{re.escape(str(exc))}$"):
                solver.solve(*args)
            continue
        got = solver.solve(*args)
        np.testing.assert_array_equal(got.buffer, want.buffer)
        assert got.notes == want.notes and got.inside_limits == want.inside_limits
    with pytest.raises(NonFiniteInputError, match="^position contains NaN or Inf$"):
        solver.solve([np.nan, 0, 1], quat[0])
    with pytest.raises(InputShapeError, match="position must have 3 values"):
        solver.solve([0.0, 1.0], quat[0])


def test_finite_inputs_too_large_give_an_error_not_nan():
    """Regression: finite but huge inputs overflowed to NaN efforts and accelerations."""
    from upu5dof_ros.core.errors import NonFiniteResultError
    q = np.array([0.15, 0.0, 0.2, 0.0, 1.1])
    with np.errstate(over="ignore", invalid="ignore"):               # interpreted kernels overflow on purpose
        with pytest.raises(NonFiniteResultError, match="too large for double precision"):
            solve_inverse(GEOM, q, wrench=[-1.7e308] * 6)
        with pytest.raises(NonFiniteResultError, match="too large for double precision"):
            solve_inverse(GEOM, q, twist=[0.0, 0.0, 1e160, 0.0, 0.0, 0.0], policy="project")
    assert np.all(np.isfinite(solve_inverse(GEOM, q, wrench=[1e6] * 6).efforts))
