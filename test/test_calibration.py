"""The calibrated kinematics (core/calibration) against oracles that do not come from it.

- All zero is the nominal machine: the calibrated FK and IK equal the package's closed forms; a configuration
  without calibration.* takes the nominal code path (no model at all).
- The calibrated kinematics against an independent product-of-exponentials machine (machine_truth.TrueMachine)
  built from the same packed model: every mode, IK round trips, the projection of a pose off the 5-D pose set.
- The actuator Jacobian and the identification Jacobian against central finite differences of FK.
- The unidentifiable directions do not move the predictions (first order), the identifiable ones do; the ranks
  (35 of 41 with a full-pose tracker, 32 with a position-only one).
Identification, MEASUREMENTS.yaml and the CLI: test_calibration_identify.py.
"""

import numpy as np
import pytest
from calibration_oracles import (LIMITS, RANK_FULL, RANK_POSITION, ZERO, calibrated_passive, conditioned_poses,
                                 machines, nominal_measurements, pose_error, readings_of, rotation, true_mode, turn)
from helpers import GEOM
from scipy.spatial.transform import Rotation

from upu5dof_ros.config import load_settings, settings_from_values
from upu5dof_ros.core.calibration import parameters as table
from upu5dof_ros.core.calibration.identify import (identifiable_subspace, predict,
                                                   residual_jacobian)
from upu5dof_ros.core.calibration.jacobian import joint_values, pose_jacobian
from upu5dof_ros.core.calibration.model import CalibratedModel, CalibrationError
from upu5dof_ros.core.forward import forward_displacement
from upu5dof_ros.core.pose import q_to_position_quaternion
from upu5dof_ros.core.solve import solve_inverse



# -- 1. all zero: the nominal machine, bit for bit where it matters ----------------------------------------------
@pytest.mark.core
def test_zero_calibration_forward_gives_the_nominal_upright_modes():
    model = CalibratedModel(GEOM, ZERO)
    assert model.is_nominal
    rng = np.random.default_rng(1901)
    for q in conditioned_poses(rng, 12, max_condition=LIMITS.max_condition):
        act = solve_inverse(GEOM, q).actuators
        modes = model.forward(act)
        nominal_q = forward_displacement(GEOM, act).solutions()
        pos, quat = q_to_position_quaternion(GEOM, nominal_q)
        up = np.flatnonzero(modes.upright)
        assert len(up) == len(nominal_q) >= 1, q
        for k in up:
            i = int(np.argmin(np.linalg.norm(pos - modes.position[k], axis=1)))
            np.testing.assert_allclose(modes.position[k], pos[i], rtol=0, atol=1e-12)
            sign = np.sign(quat[i] @ modes.quaternion[k])           # q and -q are one orientation
            np.testing.assert_allclose(sign * modes.quaternion[k], quat[i], rtol=0, atol=1e-12)


@pytest.mark.core
def test_zero_calibration_inverse_gives_the_nominal_actuators():
    model = CalibratedModel(GEOM, ZERO)
    rng = np.random.default_rng(1902)
    for q in conditioned_poses(rng, 12, max_condition=LIMITS.max_condition):
        pos, quat = q_to_position_quaternion(GEOM, q)
        sol = model.inverse(pos, quat)
        np.testing.assert_allclose(sol.actuators, solve_inverse(GEOM, q).actuators, rtol=0, atol=1e-12)
        assert sol.position_residual < 1e-12 and sol.orientation_residual < 1e-12


@pytest.mark.core
def test_no_calibration_parameters_take_the_nominal_code_path(tmp_path):
    assert settings_from_values({}).calibration is None
    assert load_settings(None).calibration is None
    zeros = {f"calibration.{g.name}": [0.0] * g.size for g in table.GROUPS}
    assert settings_from_values(zeros).calibration is None                # explicit zeros: still nominal
    one = settings_from_values({"calibration.offsets": [0.0, 0.0, 0.0, 1e-6, 0.0]}).calibration
    assert one is not None and one.errors[table.SLICES["offsets"].start + 3] == 1e-6


# -- 2. the calibrated kinematics against the independent machine of the same parameters ------------------------
@pytest.mark.core
def test_calibrated_forward_finds_every_mode_of_the_true_machine():
    for rng, model, truth in machines((11, 12, 13)):
        for act in readings_of(conditioned_poses(rng, 4)):
            modes = model.forward(act)
            found = truth.forward(act)
            assert found, act
            for T in found:                       # every true mode is one of the calibrated machine's
                assert min(pose_error(T, modes.position[k], modes.quaternion[k]) for k in range(modes.count)) < 1e-9
            for k in range(modes.count):          # and every calibrated mode solves the true closures
                if np.abs(modes.passive[k]).max() < 1.4:
                    again = true_mode(truth, act, modes.passive[k])
                    assert pose_error(again, modes.position[k], modes.quaternion[k]) < 1e-9


@pytest.mark.core
def test_calibrated_inverse_round_trips_through_the_true_machine():
    for rng, model, truth in machines((21, 22, 23)):
        q = conditioned_poses(rng, 4)
        for act, x in zip(readings_of(q), q):
            guess = calibrated_passive(model, act, solve_inverse(GEOM, x).ik.o)
            T = true_mode(truth, act, guess)
            sol = model.inverse(T[:3, 3], Rotation.from_matrix(T[:3, :3]).as_quat())
            assert sol.position_residual < 1e-9 and sol.orientation_residual < 1e-9
            np.testing.assert_allclose(sol.actuators, act, rtol=0, atol=1e-9)
            assert pose_error(true_mode(truth, sol.actuators, guess), T[:3, 3],
                              Rotation.from_matrix(T[:3, :3]).as_quat()) < 1e-9


@pytest.mark.core
def test_a_target_off_the_pose_set_is_projected_onto_it():
    """The IK of a 6-D pose off the calibrated 5-D pose set: a non-zero residual, the pose returned is the true
    machine's pose at the returned readings, and it is locally the nearest (position, e x rotation)."""
    e = GEOM.e
    for rng, model, truth in machines((31, 32)):
        q = conditioned_poses(rng, 3)
        for act, x in zip(readings_of(q), q):
            T = true_mode(truth, act, calibrated_passive(model, act, solve_inverse(GEOM, x).ik.o))
            target_p = T[:3, 3] + np.array([1e-3, 0.0, 0.0])
            target_R = Rotation.from_rotvec([0.0, 1e-3, 0.0]).as_matrix() @ T[:3, :3]
            sol = model.inverse(target_p, Rotation.from_matrix(target_R).as_quat())
            assert sol.position_residual + e * sol.orientation_residual > 1e-5
            assert sol.position_residual == pytest.approx(np.linalg.norm(sol.position - target_p), abs=1e-12)
            assert sol.orientation_residual == pytest.approx(
                np.linalg.norm(turn(rotation(sol.quaternion), target_R)), abs=1e-10)
            guess = calibrated_passive(model, sol.actuators, sol.position)
            reached = true_mode(truth, sol.actuators, guess)
            assert pose_error(reached, sol.position, sol.quaternion) < 1e-9

            def cost(Tm):
                return np.sum((Tm[:3, 3] - target_p) ** 2) + e * e * np.sum(turn(Tm[:3, :3], target_R) ** 2)

            c0 = cost(reached)
            for i in range(5):
                for sign in (1.0, -1.0):
                    assert cost(true_mode(truth, sol.actuators + sign * 1e-5 * np.eye(5)[i], guess)) > c0, (i, sign)


# -- 3. Jacobians against finite differences ----------------------------------------------------------------
def measured_frame(model: CalibratedModel, act, passive):
    """(origin, rotation matrix) of the mode Newton reaches from these passive angles."""
    m = model.track(act, passive)
    assert m is not None
    return m.position[0], rotation(m.quaternion[0])


def central_twist(f, h: float) -> np.ndarray:
    """[d origin; base-frame angular rate] of t -> f(t) = (origin, R) at 0, central differences of step h."""
    (p1, R1), (p0, R0) = f(h), f(-h)
    return np.concatenate([(p1 - p0) / (2 * h), turn(R1, R0) / (2 * h)])


@pytest.mark.core
def test_actuator_jacobian_matches_finite_differences_of_the_forward_kinematics():
    for rng, model, _ in machines((41, 42, 43)):
        q = conditioned_poses(rng, 3)
        for act, x in zip(readings_of(q), q):
            modes = model.forward(act)
            passive = modes.passive[modes.nearest(solve_inverse(GEOM, x).ik.o)]
            J = model.actuator_jacobian(act, passive)
            assert J.shape == (6, 5)
            for i in range(5):
                fd = central_twist(lambda t: measured_frame(model, act + t * np.eye(5)[i], passive), 1e-6)
                np.testing.assert_allclose(J[:, i], fd, rtol=0, atol=1e-6 * np.abs(fd).max())


@pytest.mark.core
def test_pose_jacobian_matches_finite_differences_in_every_parameter():
    h = 1e-6
    for rng, model, _ in machines((51, 52)):
        q = conditioned_poses(rng, 3)
        acts = readings_of(q)
        passive = []
        for act, x in zip(acts, q):
            modes = model.forward(act)
            passive.append(modes.passive[modes.nearest(solve_inverse(GEOM, x).ik.o)])
        passive = np.array(passive)
        J = pose_jacobian(GEOM, model.errors, model.packed, joint_values(model.packed, acts, passive))
        assert J.shape == (len(acts), 6, table.SIZE)
        shifted = {}
        for c in range(table.SIZE):
            for sign in (1, -1):
                shifted[c, sign] = CalibratedModel(GEOM, model.errors + sign * h * np.eye(table.SIZE)[c])
        for n, (act, th) in enumerate(zip(acts, passive)):
            fd = np.column_stack([central_twist(lambda t: measured_frame(shifted[c, int(np.sign(t))], act, th), h)
                                  for c in range(table.SIZE)])
            scale = np.abs(fd).max(axis=0)
            for c in range(table.SIZE):
                np.testing.assert_allclose(J[n, :, c], fd[:, c], rtol=0, atol=1e-6 * max(scale[c], 1e-3),
                                           err_msg=table.NAMES[c])


# -- 4. what a measurement set cannot identify ----------------------------------------------------------------
@pytest.mark.core
@pytest.mark.parametrize("orientation, rank", [(True, RANK_FULL), (False, RANK_POSITION)])
def test_unidentifiable_directions_do_not_move_the_predictions(orientation, rank):
    rng = np.random.default_rng(61 if orientation else 62)
    q_meas, q_held = conditioned_poses(rng, 30), conditioned_poses(rng, 10)
    data = nominal_measurements(q_meas, orientation)
    nominal = CalibratedModel(GEOM, ZERO)
    J = residual_jacobian(nominal, data, predict(nominal, data))
    basis, null, found = identifiable_subspace(J)
    assert found == rank and basis.shape == (table.SIZE, rank) and null.shape == (table.SIZE, table.SIZE - rank)
    np.testing.assert_allclose(null.T @ null, np.eye(table.SIZE - rank), atol=1e-12)
    q_all = np.concatenate([q_meas, q_held])
    acts = readings_of(q_all)
    o_nominal = q_to_position_quaternion(GEOM, q_all)[0]
    passive = []
    for act, o in zip(acts, o_nominal):
        modes = nominal.forward(act)
        passive.append(modes.passive[modes.nearest(o)])

    def predictions(p):
        m = CalibratedModel(GEOM, p)
        frames = [measured_frame(m, act, th) for act, th in zip(acts, passive)]
        pos = np.array([f[0] for f in frames])
        rot = np.array([f[1] for f in frames])
        return pos, (rot if orientation else np.zeros_like(rot))

    def change(a, b):
        return max(np.abs(a[0] - b[0]).max(), np.abs(a[1] - b[1]).max())

    t = 1e-4
    base = predictions(ZERO)
    for c in range(null.shape[1]):
        plus, minus = predictions(t * null[:, c]), predictions(-t * null[:, c])
        assert change(plus, minus) / 2 < 1e-9, c          # no first-order change (m, and rad per entry)
        assert change(plus, base) < 10 * t * t, c          # only the curvature: second order
    # the orthogonal complement of the null space: every direction moves some prediction, by far more
    complement = np.linalg.svd(np.eye(table.SIZE) - null @ null.T)[0][:, :rank]
    for c in range(rank):
        assert change(predictions(t * complement[:, c]), base) > 1e-2 * t, c


# -- 3. the fast paths of the calibrated IK (the node's per-target kernel) against the general ones ----------------
@pytest.mark.core
def test_calibrated_inverse_gives_the_actuator_jacobian_at_its_solution():
    """The Jacobian the IK leaves with its solution (what the inverse node's statics use) is the one
    actuator_jacobian evaluates afresh there (that one is checked against finite differences above)."""
    for rng, model, _ in machines((24, 25)):
        q = conditioned_poses(rng, 4)
        for act, x in zip(readings_of(q), q):
            modes = model.forward(act)
            k = modes.nearest(solve_inverse(GEOM, x).ik.o)
            sol = model.inverse(modes.position[k], modes.quaternion[k])
            fresh = model.actuator_jacobian(sol.actuators, sol.passive)
            assert sol.jacobian is not None
            np.testing.assert_allclose(sol.jacobian, fresh, rtol=0, atol=1e-9 * np.abs(fresh).max())


@pytest.mark.core
def test_the_last_newton_step_moves_the_chain_to_second_order():
    """kernels.calibrated.nudge_chain (FK's and IK's last Newton step, taken without evaluating the chain again)
    against the chain evaluated at the moved joints: the error falls ~100x per 10x smaller step (first order would
    give 10x), and at a step of CAL_NEWTON_STEP it is at rounding."""
    from upu5dof_ros.core.kernels.calibrated import chain, nudge_chain
    for rng, model, _ in machines((61, 62)):
        q = conditioned_poses(rng, 3)
        for act, x in zip(readings_of(q), q):
            j = model.joints(act, calibrated_passive(model, act, solve_inverse(GEOM, x).ik.o))
            direction = rng.standard_normal(5)
            errors = []
            for h in (1e-3, 1e-4, 1e-5, 1e-9):
                dj = h * direction / np.abs(direction).sum()
                R0, t0, W, P = np.empty((3, 3)), np.empty(3), np.empty((5, 3)), np.empty((5, 3))
                chain(model.packed, j, R0, t0, W, P)
                nudge_chain(R0, t0, W, P, dj)
                R1, t1 = np.empty((3, 3)), np.empty(3)
                chain(model.packed, j + dj, R1, t1, np.empty((5, 3)), np.empty((5, 3)))
                errors.append(max(np.abs(R0 - R1).max(), np.abs(t0 - t1).max()))
            assert errors[1] < 0.02 * errors[0] and errors[2] < 0.02 * errors[1], errors
            assert errors[3] < 1e-15, errors


@pytest.mark.core
def test_the_solvers_one_call_target_equals_its_general_path():
    """CalibratedPoseSolver.solve without a twist (one kernel call: calibrated IK, equivalent pose, nominal chain,
    calibrated statics, and the policy's tolerance judged in the kernel) against its general path (equivalent, the
    nominal solver, the statics in numpy): same readings and efforts; a target off the pose set is refused under
    'reject' and projected with the same note under 'project'."""
    from upu5dof_ros.core.calibration.solver import CalibratedPoseSolver
    wrench = np.array([30.0, -20.0, -400.0, 5.0, -3.0, 2.0])
    for rng, model, _ in machines((71, 72)):
        strict = CalibratedPoseSolver(model, "reject", 1e-9)
        loose = CalibratedPoseSolver(model, "project", 1e-9)
        q = conditioned_poses(rng, 3)
        for act, x in zip(readings_of(q), q):
            modes = model.forward(act)
            k = modes.nearest(solve_inverse(GEOM, x).ik.o)
            pos, quat = modes.position[k], modes.quaternion[k]
            fast = strict.solve(pos, quat, wrench=wrench)
            general = strict.solve_equivalent(strict.equivalent(pos, quat), None, wrench)
            assert fast.notes == general.notes == []
            np.testing.assert_allclose(fast.actuators, act, rtol=0, atol=1e-9)
            np.testing.assert_allclose(fast.actuators, general.actuators, rtol=0, atol=1e-12)
            np.testing.assert_allclose(fast.efforts, general.efforts, rtol=0, atol=1e-9 * np.abs(general.efforts).max())
            off = pos + np.array([0.0, 1e-4, 0.0])
            with pytest.raises(CalibrationError, match="off the calibrated machine's 5-D pose set"):
                strict.solve(off, quat)
            moved = loose.solve(off, quat, wrench=wrench)
            again = loose.solve_equivalent(loose.equivalent(off, quat), None, wrench)
            assert len(moved.notes) == 1 and "projected onto the calibrated 5-D pose set" in moved.notes[0]
            assert moved.notes == again.notes
            np.testing.assert_allclose(moved.actuators, again.actuators, rtol=0, atol=1e-12)
