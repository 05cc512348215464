"""The stiffness kernel (core.kernels.stiffness behind core.stiffness) against the previous numpy implementation
(test/stiffness_numpy.py: the same formulas on arrays with numpy's inv, solve and eigh, and the closed-form 3x3
eigen-solution), at seeded random poses with and without a wrench at an off-axis tool tip, one pose at a time, in
a batch and with a mass model; the kernel's two entries (from q, from a solved chain) against each other; the
public figures()/load_term() wrappers; the force figure of an unstable (load-made negative) compliance; and the
refusals, which must be the numpy path's (same exception, same message)."""
import math

import numpy as np
import pytest

from stiffness_numpy import (lever_term as numpy_lever_term, load_term as numpy_load_term, numpy_stiffness,
                             numpy_stiffness_batch, reference_under_force, tip_map as numpy_tip_map)
from upu5dof_ros.core.backend import compiled
from upu5dof_ros.core.errors import Upu5dofError
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.mass import MassModel
from upu5dof_ros.core.solve import solve_inverse
from upu5dof_ros.core.stiffness import (StiffnessModel, _under_force, figures, lever_term, load_term, stiffness,
                                        stiffness_at, stiffness_batch, tip_map)
from upu5dof_ros.core.tool import Tool

pytestmark = pytest.mark.core

GEOM = Geometry()
MODEL = StiffnessModel(leg_axial=(1.2e8, 0.9e8, 1.1e8), rotary=(0.8e7, 1.3e7), constraint=3e8)
TOOL = Tool(offset=(0.05, -0.03, 0.12))
N = 200 if compiled() else 20                     # interpreted kernels (UPU5DOF_JIT=0) are ~1000x slower
RTOL = 1e-9
MASS = MassModel(platform_mass=24.0, platform_com=(0, 0, 0.01), lower_mass=13.0, lower_com=0.375, upper_mass=6.0,
                 upper_com=0.3)


def random_cases(n, seed):
    """n regular poses over the workspace (condition number up to 1e3) with a random wrench at the tip each."""
    rng, out = np.random.default_rng(seed), []
    while len(out) < n:
        q = np.r_[rng.uniform(-0.6, 0.6, 3), rng.uniform(-0.25, 0.25), rng.uniform(0.9, 1.35)]
        s = solve_inverse(GEOM, q)
        if s.regular and s.condition < 1e3:
            W = np.r_[rng.normal(0.0, 2e4, 3), rng.normal(0.0, 500.0, 3)]
            out.append((q, W))
    return out


def rel(a, b):
    """Largest difference over the largest entry (the matrices mix units: entries near 0 are not resolved)."""
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / np.abs(np.asarray(b)).max())


def assert_same(res, ref, with_load, with_wrench):
    for name in ("K_o", "K_tool", "C_tool", "tip"):
        assert rel(getattr(res, name), getattr(ref, name)) < RTOL, name
    assert res.min_translational_stiffness == pytest.approx(ref.min_translational_stiffness, rel=RTOL)
    assert np.allclose(res.weakest_direction, ref.weakest_direction, rtol=0.0, atol=1e-8)
    k, u = reference_under_force(ref.C_tool)
    assert res.under_force_stiffness == pytest.approx(k, rel=RTOL)
    assert np.allclose(res.under_force_direction, u, rtol=0.0, atol=1e-8)
    for name in ("load_term", "efforts"):
        assert (getattr(res, name) is None) == (not with_load), name
        if with_load:
            assert rel(getattr(res, name), getattr(ref, name)) < RTOL, name
    assert (res.deflection is None) == (not with_wrench)
    if with_wrench:
        assert rel(res.deflection, ref.deflection) < RTOL


@pytest.mark.parametrize("loaded", [False, True])
def test_the_kernel_equals_the_numpy_implementation_at_random_poses(loaded):
    for q, W in random_cases(N, 11):
        W = W if loaded else None
        assert_same(stiffness(GEOM, MODEL, TOOL, q, W), numpy_stiffness(GEOM, MODEL, TOOL, q, W), loaded, loaded)


def test_a_solved_pose_gives_the_same_figures_as_its_q():
    """stiffness_at reads the chain's buffer, stiffness() recomputes the pose terms: the same numbers."""
    for q, W in random_cases(max(N // 10, 4), 12):
        sol = solve_inverse(GEOM, q)
        for w in (None, W):
            a, b = stiffness_at(sol, MODEL, TOOL, w), stiffness(GEOM, MODEL, TOOL, q, w)
            for name in ("K_o", "K_tool", "C_tool", "tip", "weakest_direction"):
                np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=1e-14, atol=0.0)
            if w is not None:
                np.testing.assert_allclose(a.deflection, b.deflection, rtol=1e-14, atol=0.0)


@pytest.mark.parametrize("mass", [None, MASS])
def test_the_batch_kernel_equals_the_numpy_batch(mass):
    cases = random_cases(max(N // 4, 2 * 9), 13)      # more than SERIAL_MAX poses: the parallel kernel
    Q, Ws = np.array([c[0] for c in cases]), np.array([c[1] for c in cases])
    for W in (None, Ws):
        a, b = stiffness_batch(GEOM, MODEL, TOOL, Q, W, mass), numpy_stiffness_batch(GEOM, MODEL, TOOL, Q, W, mass)
        assert a.regular.all() and b.regular.all()
        for name in ("K_o", "K_tool", "C_tool", "tip", "deflection", "load_term"):
            x, y = getattr(a, name), getattr(b, name)
            assert (x is None) == (y is None), name
            for n in range(len(Q) if x is not None else 0):
                assert rel(x[n], y[n]) < RTOL, (name, n)
        for name in ("min_translational_stiffness", "under_force_stiffness"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=RTOL, atol=0.0)
        for name in ("weakest_direction", "under_force_direction"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0.0, atol=1e-8)


def test_singular_poses_are_flagged_like_the_numpy_batch():
    Q = np.array([[0.15, 0, 0.2, 0, 1.1], [0.0, 0.1, 0.0, 0.02, 1.1], *[c[0] for c in random_cases(9, 14)]])
    a, b = stiffness_batch(GEOM, MODEL, TOOL, Q), numpy_stiffness_batch(GEOM, MODEL, TOOL, Q)
    assert a.regular.tolist() == b.regular.tolist() == [True, False] + [True] * 9
    for name in ("K_o", "K_tool", "C_tool", "min_translational_stiffness", "weakest_direction",
                 "under_force_stiffness", "under_force_direction"):
        x = getattr(a, name)
        assert np.isnan(x[1]).all() and np.isfinite(np.delete(x, 1, axis=0)).all(), name
    np.testing.assert_allclose(a.tip, b.tip, rtol=1e-14, atol=1e-15)       # the tip exists at a singular pose


def test_the_public_formula_wrappers_equal_the_numpy_formulas():
    cases = random_cases(6, 15)
    sols = [solve_inverse(GEOM, q) for q, _ in cases]
    q, J = np.array([s.ik.q for s in sols]), np.array([s.J for s in sols])
    R, e, legs = np.array([s.ik.R for s in sols]), np.array([s.ik.e for s in sols]), np.array([s.ik.legs for s in sols])
    W = np.array([c[1] for c in cases])
    f = np.array([-np.linalg.solve(s.J.T, np.r_[w[:3], w[3:] + np.cross(s.ik.R @ TOOL.offset, w[:3])])
                  for s, w in zip(sols, W)])
    G = load_term(GEOM, q.reshape(2, 3, 5), J.reshape(2, 3, 6, 6), e.reshape(2, 3, 3, 3), legs.reshape(2, 3, 3),
                  f.reshape(2, 3, 6))
    assert G.shape == (2, 3, 6, 6)
    assert rel(G.reshape(-1, 6, 6), numpy_load_term(GEOM, q, J, e, legs, f)) < RTOL
    K_o, K_tool, C_tool, defl, L, eff, r = figures(GEOM, MODEL, TOOL, q, J, R, e, legs, W)
    np.testing.assert_allclose(r, R @ TOOL.offset, rtol=0.0, atol=1e-15)
    for n, (qn, wn) in enumerate(cases):
        ref = numpy_stiffness(GEOM, MODEL, TOOL, qn, wn)
        for x, y in ((K_o, ref.K_o), (K_tool, ref.K_tool), (C_tool, ref.C_tool), (defl, ref.deflection),
                     (L, ref.load_term), (eff, ref.efforts)):
            assert rel(x[n], y) < RTOL
    r = R @ TOOL.offset
    np.testing.assert_array_equal(tip_map(r), numpy_tip_map(r))
    np.testing.assert_allclose(lever_term(W[:, :3], r), numpy_lever_term(W[:, :3], r), rtol=1e-15, atol=0.0)
    plain = figures(GEOM, MODEL, TOOL, None, J, R, None, None)
    assert plain[3] is None and plain[4] is None and plain[5] is None
    assert rel(plain[2][0], numpy_stiffness(GEOM, MODEL, TOOL, cases[0][0]).C_tool) < RTOL


def test_the_force_figure_of_an_unstable_compliance_is_its_negative_eigenvalue():
    """A load can make C_tool's translational block indefinite: the figure is then 1 / its smallest (negative)
    eigenvalue, along its eigenvector (the old closed form's rule), and 1 / the largest where it is definite."""
    rng = np.random.default_rng(16)
    for k in range(100):
        U, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        lam = 10.0 ** rng.uniform(-9, -5, 3) * (np.array([-1.0, 1.0, 1.0]) if k % 2 else 1.0)
        C = np.eye(6)
        C[:3, :3] = U @ np.diag(lam) @ U.T
        S = rng.normal(0.0, abs(lam).max(), (3, 3))
        C[:3, :3] += S - S.T                                              # a skew part: not seen
        out = _under_force(C)
        ref_k, ref_u = reference_under_force(C)
        expected = 1.0 / (lam.max() if k % 2 == 0 else lam.min())
        assert out[0] == pytest.approx(ref_k, rel=1e-9) and (out[0] < 0.0) == bool(k % 2)
        assert out[0] == pytest.approx(expected, rel=1e-9)
        assert np.allclose(out[1:4], ref_u, atol=1e-6) and np.linalg.norm(out[1:4]) == pytest.approx(1.0)


@pytest.mark.parametrize("q, wrench", [
    ([float("nan"), 0, 0.2, 0, 1.1], None), ([0.15, math.inf, 0.2, 0, 1.1], [1, 2, 3, 4, 5, 6]),
    ([1.6, 0, 0.2, 0, 1.1], None), ([0.15, 0, 0.2, 0, 1.1, 0], None), ([0.15, 0, 0.2], None),
    ([0.15, 0, 0.2, 0, 1.1], [0, 0, math.nan, 0, 0, 0]), ([0.15, 0, 0.2, 0, 1.1], [0, 0, 1]),
    ([0.0, 0.1, 0.0, 0.02, 1.1], None), ([0.0, 0.1, 0.0, 0.02, 1.1], [1e3, 0, 0, 0, 0, 0]),
    (np.array([[0.15, 0, 0.2, 0, 1.1]]), None), ("abc", None),
])
def test_refusals_are_the_numpy_paths(q, wrench):
    with pytest.raises((Upu5dofError, ValueError)) as ours:
        stiffness(GEOM, MODEL, TOOL, q, wrench)
    with pytest.raises((Upu5dofError, ValueError)) as theirs:
        numpy_stiffness(GEOM, MODEL, TOOL, q, wrench)
    assert type(ours.value) is type(theirs.value) and str(ours.value) == str(theirs.value)
