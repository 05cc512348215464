"""The independent machine model (machine_truth.py: the UPU chain as a product of exponentials, the SPS legs as
distances, scipy's solvers) against the package's closed forms, and against itself with errors.

With zero errors the two must agree on every pose: FK of the package's actuator values finds the package's pose
among the chain's solutions (and every solution it finds is one of the package's assembly modes), IK of the
package's pose gives the package's actuator values. With errors of about 1 mm and 0.1 deg (the calibration tests'
machine) the model's FK and IK round-trip, a pose off its 5-D pose set has a non-zero residual, and the nominal model is
millimetres off: what calibration has to remove."""
import numpy as np
import pytest
from helpers import GEOM, random_poses
from machine_truth import TrueMachine

from upu5dof_ros.core.motion import forward_modes
from upu5dof_ros.core.solve import solve_inverse

pytestmark = pytest.mark.core

NOMINAL = TrueMachine.nominal(GEOM.base_side, GEOM.platform_side)


def frame(o, R) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, o
    return T


def same_pose(A, B, tol=1e-9) -> bool:
    return np.abs(A[:3, 3] - B[:3, 3]).max() < tol and np.abs(A[:3, :3] - B[:3, :3]).max() < tol


def test_nominal_chain_forward_matches_every_upright_mode_of_the_package():
    rng = np.random.default_rng(190)
    for q in random_poses(rng, 12):
        sol = solve_inverse(GEOM, q)
        truth = NOMINAL.forward(sol.actuators)
        assert any(same_pose(T, frame(sol.ik.o, sol.ik.R)) for T in truth), q
        _, modes, _ = forward_modes(GEOM, sol.actuators)
        package = [frame(m.position, solve_inverse(GEOM, m.q).ik.R) for m in modes if m.upright]
        for T in truth:                                   # the chain's solutions are the package's modes
            assert any(same_pose(T, P, 1e-8) for P in package)


def test_nominal_chain_inverse_gives_the_package_actuators():
    rng = np.random.default_rng(191)
    for q in random_poses(rng, 12):
        sol = solve_inverse(GEOM, q)
        readings, residual = NOMINAL.inverse(frame(sol.ik.o, sol.ik.R), guess=(q[0], 0.0, 1.1, q[1], q[2]))
        assert residual < 1e-10
        np.testing.assert_allclose(readings, sol.actuators, atol=1e-9)


def test_a_machine_with_errors_round_trips_and_knows_its_pose_set():
    rng = np.random.default_rng(192)
    machine = NOMINAL.perturbed(rng, position=1e-3, angle=np.radians(0.1))
    errors = []
    for q in random_poses(rng, 8):
        readings = solve_inverse(GEOM, q).actuators           # nominal readings: some pose of the real machine
        poses = machine.forward(readings)
        assert poses, q
        T = min(poses, key=lambda P: np.linalg.norm(P[:3, 3] - solve_inverse(GEOM, q).ik.o))
        back, residual = machine.inverse(T, guess=(q[0], 0.0, readings[1], q[1], q[2]))
        assert residual < 1e-10
        np.testing.assert_allclose(back, readings, atol=1e-9)
        off = T.copy()
        off[0, 3] += 1e-3                                      # 1 mm off along x: off the 5-D pose set
        assert machine.inverse(off, guess=(q[0], 0.0, readings[1], q[1], q[2]))[1] > 1e-5
        errors.append(np.linalg.norm(T[:3, 3] - solve_inverse(GEOM, q).ik.o))
    assert 1e-4 < np.sqrt(np.mean(np.square(errors))) < 0.1    # the nominal model is mm off such a machine
