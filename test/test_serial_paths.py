"""Regression (2026-12-20): a few poses never launch a parallel kernel, and get the batch kernels' numbers.

The closed-loop test tracked 7-18 mm against its 5 mm bound because every 100 Hz message woke numba's worker threads
(a one-point target/trajectory through PoseSolver.solve_rows, pose conversions), which starved the real-time
simulator on 2 cores. Batch functions given at most SERIAL_MAX poses now loop the single-pose kernel."""
import numpy as np
import pytest
from helpers import GEOM, random_poses

from upu5dof_ros.core import pose as core_pose
from upu5dof_ros.core import solve as core_solve
from upu5dof_ros.core.constants import SERIAL_MAX
from upu5dof_ros.core.geometry import Limits
from upu5dof_ros.core.pose import pose_from_q, q_to_position_quaternion, rotation_matrix
from upu5dof_ros.core.solve import PoseSolver

pytestmark = pytest.mark.core

LIMITS = Limits(leg_min=0.5, leg_max=2.0, alpha=(-1.0, 1.0), beta=(-1.0, 1.0), lambda_=(-1.0, 1.0))


class NoParallel:
    """Stands in for core.kernels.batch: any call fails the test."""

    def __getattr__(self, name):
        raise AssertionError(f"parallel kernel batch.{name} launched for a few poses")


def test_pose_conversions_of_a_few_poses_use_no_parallel_kernel_and_match_the_batch(monkeypatch):
    rng = np.random.default_rng(17)
    q = random_poses(rng, SERIAL_MAX + 1)
    many_pos, many_quat = q_to_position_quaternion(GEOM, q)                       # the parallel kernels
    many_o, many_R = pose_from_q(GEOM, q)
    monkeypatch.setattr(core_pose, "batch", NoParallel())
    for n in (1, 2, SERIAL_MAX):
        pos, quat = q_to_position_quaternion(GEOM, q[:n])
        np.testing.assert_array_equal(pos, many_pos[:n])
        np.testing.assert_array_equal(quat, many_quat[:n])
        o, R = pose_from_q(GEOM, q[:n])
        np.testing.assert_array_equal(o, many_o[:n])
        np.testing.assert_array_equal(R, many_R[:n])
    one_pos, one_quat = q_to_position_quaternion(GEOM, q[0])                      # one pose, no leading axis
    assert one_pos.shape == (3,) and one_quat.shape == (4,)
    np.testing.assert_array_equal(rotation_matrix(*q[0, :3]), many_R[0])
    with pytest.raises(AssertionError, match="parallel kernel"):                  # the stand-in can fail
        q_to_position_quaternion(GEOM, q)


def test_a_one_point_plan_uses_no_parallel_kernel_and_matches_the_batch(monkeypatch):
    rng = np.random.default_rng(18)
    q = random_poses(rng, SERIAL_MAX + 1)
    pos, quat = q_to_position_quaternion(GEOM, q)
    solver = PoseSolver(GEOM, limits=LIMITS)
    want = solver.solve_batch(pos, quat)                                          # n > SERIAL_MAX: parallel
    monkeypatch.setattr(core_solve, "kb", NoParallel())
    for n in (1, SERIAL_MAX):
        got = solver.solve_batch(pos[:n], quat[:n])
        np.testing.assert_array_equal(got.buffer, want.buffer[:n])
        assert got.notes == [note for note in want.notes if int(note.split()[1].rstrip(":")) < n]
    with pytest.raises(AssertionError, match="parallel kernel"):
        solver.solve_batch(pos, quat)


@pytest.mark.parametrize("value", [GEOM, LIMITS, Limits()])
def test_a_pickled_copy_has_read_only_packed_arrays_like_the_original(value):
    """Regression (CI, 2026-12-20): the planner's worker process receives Geometry and Limits pickled; the copies had
    writable packed arrays, a numba type of their own, so the worker compiled the planner's kernels again (30 s on 2
    cores: 'no plan within 30 s' in test_launch). A copy is now built by its constructor: equal, read-only."""
    import pickle
    copy = pickle.loads(pickle.dumps(value))
    assert copy == value and copy is not value
    assert not copy.packed.flags.writeable and np.array_equal(copy.packed, value.packed)
