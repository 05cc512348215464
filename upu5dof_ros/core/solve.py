"""One-call solvers of the inverse side: IK, J, rates and accelerations, efforts and rod loads for a pose q
(solve_inverse), for a position and a quaternion (solve_pose, PoseSolver for a stream of them, solve_batch for n
in one parallel call), and the policy-free batch form (solve_inverse_batch). The constraint policy is core.policy's;
the results are core.solution's typed views. The forward side is core.motion.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .constants import MIN_LEG, POLICIES, POLICY_PROJECT, POLICY_REJECT, SERIAL_MAX, SINGULAR_RATIO
from .errors import InputShapeError, LegLengthError, NonFiniteInputError, NonFiniteResultError, Upu5dofError
from .geometry import Geometry, Limits
from .kernels import batch as kb
from .kernels import chains as k
from .kernels import layout
from .mass import MassModel
from .policy import NONFINITE_RESULT, POSE_WHAT, apply_policy, check_policy
from .pose import validate_q
from .solution import InverseSolution, PoseBatch
from .validation import as_array
from .validation import one_vector as _one


def with_mass(inp: NDArray[np.float64], mass: Optional[MassModel]) -> NDArray[np.float64]:
    """The chain input with the mass model's block filled in (left at zero, statics, for None)."""
    if mass is not None:
        inp[..., layout.CI_MASS:layout.CI_MASS + mass.packed.size] = mass.packed
    return inp


_INPUT_NAMES = {layout.CHAIN_NONFINITE_Q: "pose parameters q", layout.CHAIN_NONFINITE_V: "twist",
                layout.CHAIN_NONFINITE_A: "acceleration", layout.CHAIN_NONFINITE_W: "wrench",
                layout.CHAIN_NONFINITE_POS: "position", layout.CHAIN_NONFINITE_QUAT: "quaternion"}


def _motion_inputs(inp: NDArray[np.float64], twist, accel, wrench, policy: str, twist_tolerance: float,
                   accel_tolerance: float) -> None:
    if policy not in POLICIES:
        check_policy(policy)
    if twist is not None:
        inp[layout.CI_V:layout.CI_V + 6] = _one(twist, 6, "twist")
    if accel is not None:
        inp[layout.CI_A:layout.CI_A + 6] = _one(accel, 6, "acceleration")
    if wrench is not None:
        inp[layout.CI_W:layout.CI_W + 6] = _one(wrench, 6, "wrench")
    inp[layout.CI_PROJECT] = policy == POLICY_PROJECT
    inp[layout.CI_ACCEL_GIVEN] = accel is not None
    inp[layout.CI_TWIST_TOL], inp[layout.CI_ACCEL_TOL] = twist_tolerance, accel_tolerance


def _run_chain(geom: Geometry, inp: NDArray[np.float64], policy: str, pose_tolerance: float,
               twist_tolerance: float, accel_tolerance: float) -> InverseSolution:
    """One inverse_chain call; its status turned into the core's exceptions and notes."""
    out = np.empty(layout.CX_SIZE)
    k.inverse_chain(geom.packed, inp, out)
    return _chain_result(geom, out, inp, policy, pose_tolerance, twist_tolerance, accel_tolerance)


def _chain_result(geom: Geometry, out: NDArray[np.float64], inp: NDArray[np.float64], policy: str,
                  pose_tolerance: float, twist_tolerance: float, accel_tolerance: float) -> InverseSolution:
    """An inverse_chain buffer as an InverseSolution, or the core's exception for its status."""
    status = out[layout.CX_STATUS]
    notes: list[str] = []
    if status != layout.CHAIN_OK:
        if status in _INPUT_NAMES:
            raise NonFiniteInputError(f"{_INPUT_NAMES[status]} contains NaN or Inf")
        if status == layout.CHAIN_DOMAIN:
            validate_q(out[layout.CX_Q:layout.CX_Q + 5])             # raises the domain error with its message
        if status == layout.CHAIN_LEG:
            raise LegLengthError(f"a platform joint coincides with its base joint (leg length <= {MIN_LEG:g} m)")
        if status == layout.CHAIN_NONFINITE_RESULT:
            raise NonFiniteResultError(NONFINITE_RESULT)
        if status == layout.CHAIN_POSE:
            apply_policy(out[layout.CX_POSE_RES], pose_tolerance, policy, POSE_WHAT, "m", notes)
        if status == layout.CHAIN_TWIST:
            apply_policy(out[layout.CX_TWIST_RES], twist_tolerance, policy, "twist", "m/s", notes)
        apply_policy(out[layout.CX_ACCEL_RES], accel_tolerance, policy, "acceleration", "m/s^2", notes)
    if out[layout.CX_POSE_PROJECTED]:
        apply_policy(out[layout.CX_POSE_RES], pose_tolerance, policy, POSE_WHAT, "m", notes)
    if out[layout.CX_TWIST_PROJECTED]:
        apply_policy(out[layout.CX_TWIST_RES], twist_tolerance, policy, "twist", "m/s", notes)
    if out[layout.CX_ACCEL_PROJECTED]:
        apply_policy(out[layout.CX_ACCEL_RES], accel_tolerance, policy, "acceleration", "m/s^2", notes)
    return InverseSolution(geom, out, inp, notes)


class PoseSolver:
    """solve_pose with fixed geometry, policy, tolerance and limits, for a stream of targets (a node's
    set-points): the kernel's input buffer is prepared once, so a target costs one copy and one kernel call."""

    def __init__(self, geom: Geometry, policy: str = POLICY_REJECT, tolerance: float = 1e-9,
                 limits: Limits | None = None, mass: MassModel | None = None) -> None:
        check_policy(policy)
        self.geom, self.policy, self.tolerance, self.mass = geom, policy, tolerance, mass
        t = with_mass(np.zeros(layout.CI_SIZE), mass)
        t[layout.CI_FROM_POSE] = 1.0
        t[layout.CI_POSE_TOL] = t[layout.CI_TWIST_TOL] = t[layout.CI_ACCEL_TOL] = tolerance
        t[layout.CI_PROJECT] = policy == POLICY_PROJECT
        if limits is not None:
            t[layout.CI_LIMITS:layout.CI_LIMITS + 8] = limits.packed
            t[layout.CI_CHECK_LIMITS] = 1.0
        self._template = t

    def input_for(self, position, quaternion, twist=None, accel=None, wrench=None) -> NDArray[np.float64]:
        """The chain's input buffer (CI_*) for one target: the template with the target's values (ValueError or
        TypeError when a value has the wrong shape)."""
        inp = self._template.copy()
        inp[layout.CI_POS:layout.CI_POS + 3] = position
        inp[layout.CI_QUAT:layout.CI_QUAT + 4] = quaternion
        if twist is not None:
            inp[layout.CI_V:layout.CI_V + 6] = twist
        if accel is not None:
            inp[layout.CI_A:layout.CI_A + 6] = accel
            inp[layout.CI_ACCEL_GIVEN] = 1.0
        if wrench is not None:
            inp[layout.CI_W:layout.CI_W + 6] = wrench
        return inp

    def solve(self, position, quaternion, twist=None, accel=None, wrench=None) -> InverseSolution:
        """As solve_pose(geom, position, quaternion, twist, accel, wrench, policy, tolerance, limits, mass)."""
        try:
            inp = self.input_for(position, quaternion, twist, accel, wrench)
        except (ValueError, TypeError):                   # the shape errors of solve_pose
            return solve_pose(self.geom, position, quaternion, twist, accel, wrench, self.policy, self.tolerance,
                              mass=self.mass)
        out = np.empty(layout.CX_SIZE)
        k.inverse_chain(self.geom.packed, inp, out)
        return self.solution_of(out, inp)

    def solution_of(self, out: NDArray[np.float64], inp: NDArray[np.float64]) -> InverseSolution:
        """The InverseSolution of one solved chain: `out` the chain's output (CX_*) for the input `inp` (CI_*, from
        input_for): its policy notes, or the refusal solve() raises for it."""
        if (out[layout.CX_STATUS] or out[layout.CX_POSE_PROJECTED] or out[layout.CX_TWIST_PROJECTED]
                or out[layout.CX_ACCEL_PROJECTED]):
            tol = self.tolerance
            return _chain_result(self.geom, out, inp, self.policy, tol, tol, tol)
        return InverseSolution(self.geom, out, inp, [])

    def solve_batch(self, positions: ArrayLike, quaternions: ArrayLike, twists: ArrayLike | None = None,
                    accels: ArrayLike | None = None, wrench: ArrayLike | None = None,
                    first: int = 0) -> "PoseBatch":
        """solve() for n targets in one parallel kernel call (kernels.batch.inverse_chains): positions (n, 3),
        quaternions (n, 4), twists and accels (n, 6) with NaN rows for "not given", one wrench (6,) for all.
        The first point that solve() would refuse raises the same exception, its message prefixed by "point k: "
        (k counted from `first`: the index of row 0 in a longer trajectory); notes are prefixed the same way."""
        pos, quat = np.asarray(positions, dtype=np.float64), np.asarray(quaternions, dtype=np.float64)
        n = len(pos)
        if pos.shape != (n, 3) or quat.shape != (n, 4):
            raise InputShapeError(f"solve_batch takes positions (n, 3) and quaternions (n, 4), got shapes "
                                  f"{pos.shape} and {quat.shape}")
        inp = np.repeat(self._template[None, :], n, axis=0)
        inp[:, layout.CI_POS:layout.CI_POS + 3], inp[:, layout.CI_QUAT:layout.CI_QUAT + 4] = pos, quat
        for rows, at, name in ((twists, layout.CI_V, "twists"), (accels, layout.CI_A, "accels")):
            if rows is None:
                continue
            rows = np.asarray(rows, dtype=np.float64)
            if rows.shape != (n, 6):
                raise InputShapeError(f"solve_batch: {name} must have shape ({n}, 6), got {rows.shape}")
            given = ~np.isnan(rows).all(axis=1)
            inp[given, at:at + 6] = rows[given]
            if at == layout.CI_A:
                inp[:, layout.CI_ACCEL_GIVEN] = given
        if wrench is not None:
            inp[:, layout.CI_W:layout.CI_W + 6] = _one(wrench, 6, "wrench")
        return self.solve_rows(inp, first)

    def solve_rows(self, inp: NDArray[np.float64], first: int = 0) -> "PoseBatch":
        """Chain inputs (n, CI_SIZE), built from this solver's template, solved in one parallel kernel call: the
        errors and notes of solve_batch."""
        out = np.empty((len(inp), layout.CX_SIZE))
        if len(inp) <= SERIAL_MAX:                     # a one-point plan: no parallel launch (constants.SERIAL_MAX)
            for i in range(len(inp)):
                k.inverse_chain(self.geom.packed, inp[i], out[i])
        else:
            kb.inverse_chains(self.geom.packed, inp, out)
        flagged = np.flatnonzero(out[:, layout.CX_STATUS] + out[:, layout.CX_POSE_PROJECTED]
                                 + out[:, layout.CX_TWIST_PROJECTED] + out[:, layout.CX_ACCEL_PROJECTED])
        notes: list[str] = []
        for i in flagged:                                  # errors and projections: the single-target reasons
            try:
                notes.extend(f"point {i + first}: {note}" for note in self.solution_of(out[i], inp[i]).notes)
            except Upu5dofError as exc:
                raise type(exc)(f"point {i + first}: {exc}") from None
        return PoseBatch(self.geom, out, inp, notes)


def solve_inverse(geom: Geometry, q: ArrayLike, twist: ArrayLike | None = None, accel: ArrayLike | None = None,
                  wrench: ArrayLike | None = None, policy: str = POLICY_REJECT, twist_tolerance: float = 1e-9,
                  accel_tolerance: float = 1e-9, mass: MassModel | None = None) -> InverseSolution:
    """IK, J, actuator rates and accelerations, efforts and rod loads for one pose q (5,): one kernel call
    (core.kernels.chains.inverse_chain), which also checks the input (finite, pose domain).

    A missing twist is zero. A missing acceleration is the admissible one with epsilon = a_y = a_z = 0 (a_x follows
    from the constraint): with V != 0 a plain zero acceleration would leave the 5-DoF motion. With a mass model the
    efforts are the dynamic ones (core.kernels.dynamics).
    """
    inp = with_mass(np.zeros(layout.CI_SIZE), mass)
    inp[layout.CI_Q:layout.CI_Q + 5] = _one(q, 5, "pose parameters q")
    _motion_inputs(inp, twist, accel, wrench, policy, twist_tolerance, accel_tolerance)
    return _run_chain(geom, inp, policy, 0.0, twist_tolerance, accel_tolerance)


def solve_pose(geom: Geometry, position: ArrayLike, quaternion: ArrayLike, twist: ArrayLike | None = None,
               accel: ArrayLike | None = None, wrench: ArrayLike | None = None, policy: str = POLICY_REJECT,
               tolerance: float = 1e-9, limits: Limits | None = None, mass: MassModel | None = None
               ) -> InverseSolution:
    """solve_inverse for a pose given as a position and a unit quaternion xyzw (a node's target): the Z-X-Y
    decomposition and the Xo residual under the policy (Eq. 4c) happen in the same kernel call, and with `limits`
    the result says whether it is inside them (`inside_limits`). One tolerance serves pose, twist and acceleration."""
    inp = with_mass(np.zeros(layout.CI_SIZE), mass)
    inp[layout.CI_POS:layout.CI_POS + 3] = _one(position, 3, "position")
    inp[layout.CI_QUAT:layout.CI_QUAT + 4] = _one(quaternion, 4, "quaternion")
    inp[layout.CI_FROM_POSE], inp[layout.CI_POSE_TOL] = 1.0, tolerance
    if limits is not None:
        inp[layout.CI_LIMITS:layout.CI_LIMITS + 8] = limits.packed
        inp[layout.CI_CHECK_LIMITS] = 1.0
    _motion_inputs(inp, twist, accel, wrench, policy, tolerance, tolerance)
    return _run_chain(geom, inp, policy, tolerance, tolerance, tolerance)


@dataclass(slots=True)
class InverseBatch:
    """solve_inverse_batch's result for N poses (no policy: the twists and accelerations are used as given)."""

    actuators: NDArray[np.float64]      # (N, 5) r1, r2, r3, alpha, lambda
    J: NDArray[np.float64]              # (N, 6, 6)
    velocity: NDArray[np.float64]       # (N, 5) actuator rates J V
    acceleration: NDArray[np.float64]   # (N, 6) J A + V^T H V (the last entry is the constraint residual)
    efforts: NDArray[np.float64]        # (N, 6) [Fa1 .. T_lambda, Fc]; 0 where not `regular`
    regular: NDArray[np.bool_]          # (N,) J not singular (Hadamard ratio >= SINGULAR_RATIO)


def solve_inverse_batch(geom: Geometry, q: ArrayLike, twist: ArrayLike | None = None,
                        accel: ArrayLike | None = None, wrench: ArrayLike | None = None) -> InverseBatch:
    """IK + J + actuator rates and accelerations + efforts for poses q (N, 5) in one fused parallel pass (kernel
    batch.inverse_chain): the batch form of solve_inverse for large N, without its constraint policy."""
    q = validate_q(q)
    if q.ndim != 2:
        raise InputShapeError(f"solve_inverse_batch takes poses (N, 5), got shape {q.shape}")
    n = len(q)
    V, A, W = (np.ascontiguousarray(np.broadcast_to(as_array(np.zeros(6) if x is None else x, 6, name), (n, 6)))
               for x, name in ((twist, "twist"), (accel, "acceleration"), (wrench, "wrench")))
    act, J, rates = np.empty((n, 5)), np.empty((n, 6, 6)), np.empty((n, 5))
    ain, f, ratio = np.empty((n, 6)), np.empty((n, 6)), np.empty(n)
    kb.inverse_chain(geom.packed, np.ascontiguousarray(q), V, A, W, act, J, rates, ain, f, ratio)
    if np.any(~(act[:, 0:3] > MIN_LEG)):
        raise LegLengthError(f"a platform joint coincides with its base joint (leg length <= {MIN_LEG:g} m)")
    return InverseBatch(actuators=act, J=J, velocity=rates, acceleration=ain, efforts=f,
                        regular=ratio >= SINGULAR_RATIO)


__all__ = ["solve_inverse", "solve_inverse_batch", "solve_pose", "PoseSolver", "PoseBatch", "InverseSolution",
           "InverseBatch", "with_mass", "check_policy"]
