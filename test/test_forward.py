"""Forward displacement: round trips, completeness against an independent multistart search, special cases."""
import numpy as np
import pytest
from helpers import GEOM, Q_STAR, independent_actuators, random_poses

from upu5dof_ros.core.errors import LegLengthError, NonFiniteInputError, PoseDomainError
from upu5dof_ros.core.forward import MAX_SOLUTIONS, eliminant_values, forward_displacement
from upu5dof_ros.core.motion import track_motion
from upu5dof_ros.core.inverse import actuator_positions
from upu5dof_ros.core.geometry import Geometry
from upu5dof_ros.core.kernels import JIT

pytestmark = pytest.mark.core


def test_round_trip_thousands_of_poses():
    rng = np.random.default_rng(50)
    q = random_poses(rng, 5000)
    sols = forward_displacement(GEOM, actuator_positions(GEOM, q))
    assert np.all(sols.status == "ok")
    err = np.where(sols.valid, np.max(np.abs(sols.q - q[:, None, :]), axis=-1), np.inf).min(axis=-1)
    assert np.max(err) < 1e-9                      # the original pose is always among the solutions


def test_every_solution_reproduces_the_actuators():
    rng = np.random.default_rng(51)
    act = actuator_positions(GEOM, random_poses(rng, 2000))
    sols = forward_displacement(GEOM, act)
    back = actuator_positions(GEOM, np.where(sols.valid[..., None], sols.q, [0, 0, 0, 0, 1.0]))
    assert np.max(np.abs(back - act[:, None, :])[sols.valid]) < 1e-9
    assert np.all(sols.count <= MAX_SOLUTIONS)


def multistart(act, seeds=12):
    """Independent FK: Newton on (beta, Yo, Zo) with the inverse displacement and a finite-difference Jacobian,
    from a grid of seeds; returns the distinct converged solutions with |beta| < pi/2."""
    grid = np.array([[b, y, z] for b in np.linspace(-1.45, 1.45, seeds) for y in np.linspace(-1.2, 1.2, 6)
                     for z in np.linspace(-1.6, 1.6, 8)])
    x = grid.copy()

    def legs(x):
        q = np.column_stack([np.full(len(x), act[3]), x[:, 0], np.full(len(x), act[4]), x[:, 1], x[:, 2]])
        return independent_actuators(GEOM, q)[:, :3] - act[:3]

    h = 1e-7
    for _ in range(60):
        f = legs(x)
        Jfd = np.stack([(legs(x + h * np.eye(3)[k]) - legs(x - h * np.eye(3)[k])) / (2 * h) for k in range(3)], -1)
        ok = np.abs(np.linalg.det(Jfd)) > 1e-12
        step = np.zeros_like(x)
        step[ok] = np.linalg.solve(Jfd[ok], f[ok][..., None])[..., 0]
        x -= np.clip(step, -0.2, 0.2)
        x[:, 0] = np.clip(x[:, 0], -1.5, 1.5)
    good = (np.max(np.abs(legs(x)), axis=1) < 1e-11) & (np.abs(x[:, 0]) < 1.5)
    found = []
    for s in x[good]:
        if not any(np.max(np.abs(s - f)) < 1e-6 for f in found):
            found.append(s)
    return np.array(found).reshape(-1, 3)


def test_finds_every_solution_that_an_independent_multistart_finds():
    rng = np.random.default_rng(52)
    act_all = actuator_positions(GEOM, random_poses(rng, 12))
    extra = np.column_stack([rng.uniform(1.0, 1.3, (12, 3)), rng.uniform(-0.5, 0.5, (12, 2))])
    for act in np.vstack([act_all, extra]):
        ours = forward_displacement(GEOM, act).solutions()[:, [1, 3, 4]]
        other = multistart(act)
        assert len(other) <= len(ours)
        for s in other:
            assert np.min(np.max(np.abs(ours - s), axis=1)) < 1e-8, (act, s, ours)


def test_eliminant_has_degree_three():
    """The e^{4 i beta} Fourier coefficient of g vanishes identically: at most 6 assembly modes (errata says 8)."""
    rng = np.random.default_rng(53)
    act = np.column_stack([rng.uniform(0.5, 2.0, (500, 3)), rng.uniform(-1.2, 1.2, (500, 2))])
    g, terms = eliminant_values(GEOM, act, 2 * np.pi * np.arange(16) / 16)
    F, scale = np.fft.fft(g, axis=-1) / 16, terms.max(-1)         # 16 samples: exact up to degree 7
    assert np.max(np.abs(F[:, 4:13]) / scale[:, None]) < 1e-12
    assert np.min(np.abs(F[:, 3]) / scale) > 0      # while degree 3 is generic


def test_mirror_pairs_at_lambda_zero():
    """lambda = 0: (beta, Yo, Zo) and (-beta, Yo, -Zo) are both solutions (mirror through the base plane)."""
    rng = np.random.default_rng(54)
    for q in random_poses(rng, 50):
        q[2] = 0.0
        sols = forward_displacement(GEOM, actuator_positions(GEOM, q)).solutions()
        mirror = q * [1, -1, 1, 1, -1]
        assert np.min(np.max(np.abs(sols - mirror), axis=1)) < 1e-9


def test_self_motion_slice_is_a_continuum():
    """alpha = lambda = 0: r1 = r3 at every (beta, Yo, Zo), and poses with different beta share the actuators."""
    rng = np.random.default_rng(55)
    q = random_poses(rng, 100)
    q[:, [0, 2]] = 0.0
    act = actuator_positions(GEOM, q)
    np.testing.assert_allclose(act[:, 0], act[:, 2], rtol=1e-15)
    assert np.all(forward_displacement(GEOM, act).status == "continuum")


def test_slice_with_unequal_side_legs_has_no_solution():
    sols = forward_displacement(GEOM, [1.1, 1.15, 1.2, 0.0, 0.0])
    assert sols.status == "no_solution" and sols.count == 0


def test_unreachable_actuators_have_no_solution():
    assert forward_displacement(GEOM, [0.1, 0.1, 3.0, 0.2, 0.1]).status == "no_solution"


def test_tracking_follows_the_branch_along_a_trajectory():
    t = np.linspace(0, 1, 200)
    q = np.column_stack([0.3 * np.sin(2 * t) + 0.1, 0.2 * np.cos(3 * t), 0.25 * np.sin(t) + 0.1,
                         0.1 * np.sin(4 * t), 1.1 + 0.1 * t])
    act = actuator_positions(GEOM, q)
    prev = q[0]
    for k in range(len(t)):
        tr = track_motion(GEOM, act[k], prev)
        assert tr.status == "ok"
        np.testing.assert_allclose(tr.q, q[k], atol=1e-9)
        prev = tr.q


@pytest.mark.parametrize("act, err, match", [
    ([np.nan, 1, 1, 0, 0], NonFiniteInputError, "NaN or Inf"),
    ([1.0, 0.0, 1, 0, 0], LegLengthError, "must be positive"),
    ([1.0, 1.0, 1, 1.6, 0], PoseDomainError, r"\|alpha\| must be below 90 deg"),
])
def test_bad_actuators_rejected(act, err, match):
    with pytest.raises(err, match=match):
        forward_displacement(GEOM, act)


def test_batch_equals_scalar():
    rng = np.random.default_rng(56)
    act = actuator_positions(GEOM, random_poses(rng, 50))
    batch = forward_displacement(GEOM, act)
    for k in range(len(act)):
        np.testing.assert_allclose(batch.solutions(k), forward_displacement(GEOM, act[k]).solutions(), atol=1e-12)
    assert forward_displacement(GEOM, actuator_positions(GEOM, Q_STAR)).count == 2


def test_regression_beta_and_lambda_at_zero_keep_the_upright_mode():
    """Regression (found by the machining work): at beta = lambda = 0 the mode and its mirror through the base share
    beta, legs 1 and 3 are dependent in theta there and Cramer's rule gave no theta: FK returned only the mirror
    (Zo < 0), or nothing upright. Every pose q must be among the modes of its own actuators."""
    rng = np.random.default_rng(29)
    geom = Geometry()
    small = [0.0, 1e-12, 1e-10, 1e-8, 1e-6, 1e-5]
    cases = [np.array([0.13768733, 0.0, 0.0, 0.0, 1.1])]
    for _ in range(300 if JIT else 30):
        q = np.array([rng.uniform(-0.55, 0.55), rng.choice(small), rng.choice(small), rng.uniform(-0.3, 0.3),
                      rng.uniform(0.9, 1.3)])
        if abs(q[0]) > 1e-3:                                   # off the singular slice alpha = lambda = 0
            cases.append(q)
    for q in cases:
        modes = forward_displacement(geom, actuator_positions(geom, q)).solutions()
        assert len(modes) and np.abs(modes - q).max(axis=1).min() < 1e-7, q.tolist()


def test_the_kernel_cache_key_covers_the_constants_the_kernels_read():
    """Regression: a changed constant (FK_DEPENDENT) kept its old value in the compiled cache, whose key hashed only
    the kernels' own files."""
    from upu5dof_ros.core.kernels import jit
    assert any(p.name == "constants.py" and p.parent.name == "core" for p in jit.KERNEL_SOURCES)
