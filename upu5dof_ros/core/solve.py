"""One-call solvers that chain the core for a target (inverse) or a set of actuator values (forward).

They apply a constraint policy to 6-D inputs ('reject': InadmissibleMotionError; 'project': recompute the x
component, Xo, v_x or a_x, and say so in `notes`) and return plain arrays: used by the CLI and both nodes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .constants import (FK_OK, MAX_SOLUTIONS, MIN_LEG, POLICIES, POLICY_PROJECT, POLICY_REJECT,  # noqa: F401
                        SINGULAR_RATIO, STATUS_NONE, STATUS_OK, STATUSES)
from .errors import (InadmissibleMotionError, InputShapeError, LegLengthError, NonFiniteInputError,
                     NonFiniteResultError, Upu5dofError)
from .forward import forward_displacement, validate_actuators
from .geometry import Geometry, Limits
from .inverse import InverseDisplacement
from .jacobian import ConstraintLine
from .mass import DynamicEfforts, MassModel
from .kernels import batch as kb
from .kernels import chains as k
from .kernels.equations import quaternion_from_q
from .pose import validate_q
from .statics import RodLoads, paper_constraint_torque, rod_loads
from .validation import as_array


def check_policy(policy: str) -> None:
    if policy not in POLICIES:
        raise ValueError(f"constraint policy must be one of {POLICIES}, got {policy!r}")


def apply_policy(residual: float, tolerance: float, policy: str, what: str, unit: str, notes: list[str]) -> bool:
    """True if a projection is needed; raise under 'reject' when |residual| > tolerance."""
    if abs(residual) <= tolerance:
        return False
    if policy == POLICY_REJECT:
        raise InadmissibleMotionError(f"{what} is off the 5-DoF constraint by {residual:.3g} {unit} "
                                      f"(tolerance {tolerance:g}); policy 'reject'")
    notes.append(f"{what} projected onto the 5-DoF constraint (residual was {residual:.3g} {unit})")
    return True


class InverseSolution:
    """Everything the inverse chain gives for one pose, as views into the kernel's buffer (layout in
    core.kernels.chains), built on first use: a node that publishes four vectors pays for four views."""

    def __init__(self, geom: Geometry, out: NDArray[np.float64], inp: NDArray[np.float64], notes: list[str]):
        self.buffer, self._inp, self.notes = out, inp, notes
        self.geometry = geom
        self.geometry_base_joint_2 = geom.base_joints[1]
        self.regular = bool(out[k.X_RATIO] >= SINGULAR_RATIO)
        if not self.regular:
            notes.append("J is singular at this pose: efforts and constraint loads are undefined")
        self.condition = float(out[k.X_COND])
        self.det = float(out[k.X_DET])

    def _mat(self, at: int) -> NDArray[np.float64]:
        return self.buffer[at:at + 9].reshape(3, 3)

    @cached_property
    def ik(self) -> InverseDisplacement:
        out = self.buffer
        return InverseDisplacement(q=out[k.X_Q:k.X_Q + 5], o=out[k.X_O:k.X_O + 3], R=self._mat(k.X_R),
                                   a=self._mat(k.X_A), e=self._mat(k.X_E), legs=out[k.X_LEGS:k.X_LEGS + 3],
                                   delta=self._mat(k.X_DELTA), line=out[k.X_LINE:k.X_LINE + 9])

    @cached_property
    def line(self) -> ConstraintLine:
        at = k.X_LINE
        return ConstraintLine(c=self.buffer[at:at + 3], Q=self.buffer[at + 3:at + 6], d=self.buffer[at + 6:at + 9])

    @property
    def q(self) -> NDArray[np.float64]:
        """The pose parameters (alpha, beta, lambda, Yo, Zo)."""
        return self.buffer[k.X_Q:k.X_Q + 5]

    @property
    def inside_limits(self) -> Optional[bool]:
        """Whether the legs and angles are inside the limits given to solve_pose (None when none were given)."""
        return bool(self.buffer[k.X_INSIDE]) if self._inp[k.IN_CHECK_LIMITS] else None

    @property
    def actuators(self) -> NDArray[np.float64]:
        """(r1, r2, r3, alpha, lambda)."""
        return self.buffer[k.X_ACT:k.X_ACT + 5]

    @property
    def J(self) -> NDArray[np.float64]:
        return self.buffer[k.X_J:k.X_J + 36].reshape(6, 6)

    @property
    def twist(self) -> NDArray[np.float64]:
        """The twist used: admissible (projected under 'project'), zero when none was given."""
        return self.buffer[k.X_V:k.X_V + 6]

    @property
    def accel(self) -> NDArray[np.float64]:
        """The acceleration used (see solve_inverse for a missing one)."""
        return self.buffer[k.X_ACC:k.X_ACC + 6]

    @property
    def wrench(self) -> NDArray[np.float64]:
        return self._inp[k.IN_W:k.IN_W + 6]

    @property
    def velocity(self) -> NDArray[np.float64]:
        """(5,) actuator rates."""
        return self.buffer[k.X_RATES:k.X_RATES + 5]

    @property
    def acceleration(self) -> NDArray[np.float64]:
        """(5,) actuator accelerations."""
        return self.buffer[k.X_AIN:k.X_AIN + 5]

    @property
    def efforts(self) -> Optional[NDArray[np.float64]]:
        """(6,) [Fa1, Fa2, Fa3, T_alpha, T_lambda, Fc] on the platform, or None when J is singular. With a mass
        model these are the dynamic efforts (`dynamics` has their parts); without one, the static ones (Eq. 12b)."""
        return self.buffer[k.X_EFF:k.X_EFF + 6] if self.regular else None

    @property
    def dynamics(self) -> Optional[DynamicEfforts]:
        """The efforts and their static, gravity and inertial parts; None when J is singular."""
        return _dynamic_efforts(self.buffer) if self.regular else None

    # Rod loads are computed on first use (the nodes need them only for their 1 Hz diagnostics).
    @cached_property
    def _paper_torques(self) -> tuple[Optional[float], Optional[float]]:
        if self.efforts is None:
            return None, None
        Tc, Tb = paper_constraint_torque(self.ik, self.line, self.efforts)
        return float(Tc), float(Tb)

    @property
    def Tc(self) -> Optional[float]:
        """Eq. 12c's constrained torque (N m), evaluated with Q; None at a singular pose."""
        return self._paper_torques[0]

    @property
    def Tb(self) -> Optional[float]:
        """Eq. 12c's bending moment Tb = Fc r2 (N m); None at a singular pose."""
        return self._paper_torques[1]

    @cached_property
    def rod(self) -> Optional[RodLoads]:
        """True torsion and bending moments of rod r2; None at a singular pose."""
        if self.efforts is None:
            return None
        return rod_loads(self.J, self.efforts, self.ik, self.geometry_base_joint_2)

    @property
    def quaternion(self) -> NDArray[np.float64]:
        """Unit quaternion xyzw (w >= 0) of the platform."""
        return np.array(quaternion_from_q(self.ik.q))

    @property
    def constraint_wrench(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The UPU constraint force on the platform, Fc c (N), and its moment about o, d x Fc c (N m)."""
        at = k.X_CWRENCH
        return self.buffer[at:at + 3], self.buffer[at + 3:at + 6]

    def with_actuator_motion(self, position: NDArray[np.float64], velocity: NDArray[np.float64],
                             acceleration: NDArray[np.float64]) -> "InverseSolution":
        """A copy whose actuator positions, rates and accelerations are the given set-point (an online filter's
        state on the way to this target); everything else (pose, J, efforts, constraint loads) stays the
        target's."""
        out = self.buffer.copy()
        out[k.X_ACT:k.X_ACT + 5] = position
        out[k.X_RATES:k.X_RATES + 5] = velocity
        out[k.X_AIN:k.X_AIN + 5] = acceleration
        return InverseSolution(self.geometry, out, self._inp, list(self.notes))


def _dynamic_efforts(out: NDArray[np.float64]) -> DynamicEfforts:
    """Views of a chain buffer (one row or a batch) as DynamicEfforts."""
    def part(at: int) -> NDArray[np.float64]:
        return out[..., at:at + 6]
    return DynamicEfforts(total=part(k.X_EFF), static=part(k.X_STATIC), gravity=part(k.X_GRAVITY),
                          inertial=part(k.X_INERTIAL))


def with_mass(inp: NDArray[np.float64], mass: Optional[MassModel]) -> NDArray[np.float64]:
    """The chain input with the mass model's block filled in (left at zero, statics, for None)."""
    if mass is not None:
        inp[..., k.IN_MASS:k.IN_MASS + mass.packed.size] = mass.packed
    return inp


def _one(x: ArrayLike, n: int, name: str) -> NDArray[np.float64]:
    """One vector of n floats (finiteness is the kernel's check; shape errors are those of as_array)."""
    a = np.asarray(x, dtype=np.float64)
    if a.shape != (n,):
        a = as_array(a, n, name)                      # raises the batch path's error for a wrong last axis
        raise InputShapeError(f"{name}: one vector of {n} values expected here, got shape {a.shape}; use the core "
                              f"functions for batches")
    return a


_INPUT_NAMES = {k.CHAIN_NONFINITE_Q: "pose parameters q", k.CHAIN_NONFINITE_V: "twist",
                k.CHAIN_NONFINITE_A: "acceleration", k.CHAIN_NONFINITE_W: "wrench",
                k.CHAIN_NONFINITE_POS: "position", k.CHAIN_NONFINITE_QUAT: "quaternion"}


def _motion_inputs(inp: NDArray[np.float64], twist, accel, wrench, policy: str, twist_tolerance: float,
                   accel_tolerance: float) -> None:
    if policy not in POLICIES:
        check_policy(policy)
    if twist is not None:
        inp[k.IN_V:k.IN_V + 6] = _one(twist, 6, "twist")
    if accel is not None:
        inp[k.IN_A:k.IN_A + 6] = _one(accel, 6, "acceleration")
    if wrench is not None:
        inp[k.IN_W:k.IN_W + 6] = _one(wrench, 6, "wrench")
    inp[k.IN_PROJECT] = policy == POLICY_PROJECT
    inp[k.IN_ACCEL_GIVEN] = accel is not None
    inp[k.IN_TWIST_TOL], inp[k.IN_ACCEL_TOL] = twist_tolerance, accel_tolerance


def _run_chain(geom: Geometry, inp: NDArray[np.float64], policy: str, pose_tolerance: float,
               twist_tolerance: float, accel_tolerance: float) -> InverseSolution:
    """One inverse_chain call; its status turned into the core's exceptions and notes."""
    return _chain_result(geom, k.inverse_chain(geom.packed, inp), inp, policy, pose_tolerance, twist_tolerance,
                         accel_tolerance)


def _chain_result(geom: Geometry, out: NDArray[np.float64], inp: NDArray[np.float64], policy: str,
                  pose_tolerance: float, twist_tolerance: float, accel_tolerance: float) -> InverseSolution:
    """An inverse_chain buffer as an InverseSolution, or the core's exception for its status."""
    status = out[k.X_STATUS]
    notes: list[str] = []
    if status != k.CHAIN_OK:
        if status in _INPUT_NAMES:
            raise NonFiniteInputError(f"{_INPUT_NAMES[status]} contains NaN or Inf")
        if status == k.CHAIN_DOMAIN:
            validate_q(out[k.X_Q:k.X_Q + 5])             # raises the domain error with its message
        if status == k.CHAIN_LEG:
            raise LegLengthError(f"a platform joint coincides with its base joint (leg length <= {MIN_LEG:g} m)")
        if status == k.CHAIN_NONFINITE_RESULT:
            raise NonFiniteResultError(NONFINITE_RESULT)
        if status == k.CHAIN_POSE:
            apply_policy(out[k.X_POSE_RES], pose_tolerance, policy, POSE_WHAT, "m", notes)
        if status == k.CHAIN_TWIST:
            apply_policy(out[k.X_TWIST_RES], twist_tolerance, policy, "twist", "m/s", notes)
        apply_policy(out[k.X_ACCEL_RES], accel_tolerance, policy, "acceleration", "m/s^2", notes)
    if out[k.X_POSE_PROJECTED]:
        apply_policy(out[k.X_POSE_RES], pose_tolerance, policy, POSE_WHAT, "m", notes)
    if out[k.X_TWIST_PROJECTED]:
        apply_policy(out[k.X_TWIST_RES], twist_tolerance, policy, "twist", "m/s", notes)
    if out[k.X_ACCEL_PROJECTED]:
        apply_policy(out[k.X_ACCEL_RES], accel_tolerance, policy, "acceleration", "m/s^2", notes)
    return InverseSolution(geom, out, inp, notes)


#: The reason given when finite inputs overflow double precision somewhere in a chain.
NONFINITE_RESULT = ("the result is not finite: the inputs are too large for double precision (nothing is "
                    "published for them)")

#: How a pose off the constraint (its Xo residual) is named in reasons and notes.
POSE_WHAT = "pose position (Xo)"


class PoseSolver:
    """solve_pose with fixed geometry, policy, tolerance and limits, for a stream of targets (a node's
    set-points): the kernel's input buffer is prepared once, so a target costs one copy and one kernel call."""

    def __init__(self, geom: Geometry, policy: str = POLICY_REJECT, tolerance: float = 1e-9,
                 limits: Limits | None = None, mass: MassModel | None = None) -> None:
        check_policy(policy)
        self.geom, self.policy, self.tolerance, self.mass = geom, policy, tolerance, mass
        t = with_mass(np.zeros(k.IN_SIZE), mass)
        t[k.IN_FROM_POSE], t[k.IN_POSE_TOL], t[k.IN_TWIST_TOL], t[k.IN_ACCEL_TOL] = 1.0, tolerance, tolerance, tolerance
        t[k.IN_PROJECT] = policy == POLICY_PROJECT
        if limits is not None:
            t[k.IN_LIMITS:k.IN_LIMITS + 8] = limits.packed
            t[k.IN_CHECK_LIMITS] = 1.0
        self._template = t

    def solve(self, position, quaternion, twist=None, accel=None, wrench=None) -> InverseSolution:
        """As solve_pose(geom, position, quaternion, twist, accel, wrench, policy, tolerance, limits, mass)."""
        inp = self._template.copy()
        try:
            inp[k.IN_POS:k.IN_POS + 3] = position
            inp[k.IN_QUAT:k.IN_QUAT + 4] = quaternion
            if twist is not None:
                inp[k.IN_V:k.IN_V + 6] = twist
            if accel is not None:
                inp[k.IN_A:k.IN_A + 6] = accel
                inp[k.IN_ACCEL_GIVEN] = 1.0
            if wrench is not None:
                inp[k.IN_W:k.IN_W + 6] = wrench
        except (ValueError, TypeError):                   # the shape errors of solve_pose
            return solve_pose(self.geom, position, quaternion, twist, accel, wrench, self.policy, self.tolerance,
                              mass=self.mass)
        return self._result(k.inverse_chain(self.geom.packed, inp), inp)

    def _result(self, out: NDArray[np.float64], inp: NDArray[np.float64]) -> InverseSolution:
        if out[k.X_STATUS] or out[k.X_POSE_PROJECTED] or out[k.X_TWIST_PROJECTED] or out[k.X_ACCEL_PROJECTED]:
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
        inp[:, k.IN_POS:k.IN_POS + 3], inp[:, k.IN_QUAT:k.IN_QUAT + 4] = pos, quat
        for rows, at, name in ((twists, k.IN_V, "twists"), (accels, k.IN_A, "accels")):
            if rows is None:
                continue
            rows = np.asarray(rows, dtype=np.float64)
            if rows.shape != (n, 6):
                raise InputShapeError(f"solve_batch: {name} must have shape ({n}, 6), got {rows.shape}")
            given = ~np.isnan(rows).all(axis=1)
            inp[given, at:at + 6] = rows[given]
            if at == k.IN_A:
                inp[:, k.IN_ACCEL_GIVEN] = given
        if wrench is not None:
            inp[:, k.IN_W:k.IN_W + 6] = _one(wrench, 6, "wrench")
        return self.solve_rows(inp, first)

    def solve_rows(self, inp: NDArray[np.float64], first: int = 0) -> "PoseBatch":
        """Chain inputs (n, IN_SIZE), built from this solver's template, solved in one parallel kernel call: the
        errors and notes of solve_batch."""
        out = np.empty((len(inp), k.X_SIZE))
        kb.inverse_chains(self.geom.packed, inp, out)
        flagged = np.flatnonzero(out[:, k.X_STATUS] + out[:, k.X_POSE_PROJECTED] + out[:, k.X_TWIST_PROJECTED]
                                 + out[:, k.X_ACCEL_PROJECTED])
        notes: list[str] = []
        for i in flagged:                                  # errors and projections: the single-target reasons
            try:
                notes.extend(f"point {i + first}: {note}" for note in self._result(out[i], inp[i]).notes)
            except Upu5dofError as exc:
                raise type(exc)(f"point {i + first}: {exc}") from None
        return PoseBatch(self.geom, out, inp, notes)


class PoseBatch:
    """PoseSolver.solve_batch's result: row i of `buffer` is what solve() gives for target i (the layout in
    core.kernels.chains); the columns below are views, `solution(i)` is one row as an InverseSolution."""

    def __init__(self, geom: Geometry, out: NDArray[np.float64], inp: NDArray[np.float64], notes: list[str]):
        self.geom, self.buffer, self._inp, self.notes = geom, out, inp, notes
        self.actuators = out[:, k.X_ACT:k.X_ACT + 5]
        self.velocity = out[:, k.X_RATES:k.X_RATES + 5]
        self.acceleration = out[:, k.X_AIN:k.X_AIN + 5]
        self.efforts = out[:, k.X_EFF:k.X_EFF + 6]
        self.dynamics = _dynamic_efforts(out)
        self.condition = out[:, k.X_COND]
        self.inside_limits = out[:, k.X_INSIDE] != 0.0
        self.regular = out[:, k.X_RATIO] >= SINGULAR_RATIO

    def __len__(self) -> int:
        return len(self.buffer)

    def solution(self, i: int) -> InverseSolution:
        return InverseSolution(self.geom, self.buffer[i], self._inp[i], [])


def solve_inverse(geom: Geometry, q: ArrayLike, twist: ArrayLike | None = None, accel: ArrayLike | None = None,
                  wrench: ArrayLike | None = None, policy: str = POLICY_REJECT, twist_tolerance: float = 1e-9,
                  accel_tolerance: float = 1e-9, mass: MassModel | None = None) -> InverseSolution:
    """IK, J, actuator rates and accelerations, efforts and rod loads for one pose q (5,): one kernel call
    (core.kernels.chains.inverse_chain), which also checks the input (finite, pose domain).

    A missing twist is zero. A missing acceleration is the admissible one with epsilon = a_y = a_z = 0 (a_x follows
    from the constraint): with V != 0 a plain zero acceleration would leave the 5-DoF motion. With a mass model the
    efforts are the dynamic ones (core.kernels.dynamics).
    """
    inp = with_mass(np.zeros(k.IN_SIZE), mass)
    inp[k.IN_Q:k.IN_Q + 5] = _one(q, 5, "pose parameters q")
    _motion_inputs(inp, twist, accel, wrench, policy, twist_tolerance, accel_tolerance)
    return _run_chain(geom, inp, policy, 0.0, twist_tolerance, accel_tolerance)


def solve_pose(geom: Geometry, position: ArrayLike, quaternion: ArrayLike, twist: ArrayLike | None = None,
               accel: ArrayLike | None = None, wrench: ArrayLike | None = None, policy: str = POLICY_REJECT,
               tolerance: float = 1e-9, limits: Limits | None = None, mass: MassModel | None = None
               ) -> InverseSolution:
    """solve_inverse for a pose given as a position and a unit quaternion xyzw (a node's target): the Z-X-Y
    decomposition and the Xo residual under the policy (Eq. 4c) happen in the same kernel call, and with `limits`
    the result says whether it is inside them (`inside_limits`). One tolerance serves pose, twist and acceleration."""
    inp = with_mass(np.zeros(k.IN_SIZE), mass)
    inp[k.IN_POS:k.IN_POS + 3] = _one(position, 3, "position")
    inp[k.IN_QUAT:k.IN_QUAT + 4] = _one(quaternion, 4, "quaternion")
    inp[k.IN_FROM_POSE], inp[k.IN_POSE_TOL] = 1.0, tolerance
    if limits is not None:
        inp[k.IN_LIMITS:k.IN_LIMITS + 8] = limits.packed
        inp[k.IN_CHECK_LIMITS] = 1.0
    _motion_inputs(inp, twist, accel, wrench, policy, tolerance, tolerance)
    return _run_chain(geom, inp, policy, tolerance, tolerance, tolerance)


@dataclass(slots=True)
class ForwardMode:
    """One assembly mode: pose, and twist/acceleration where rates/accelerations were given (None if singular)."""

    q: NDArray[np.float64]
    position: NDArray[np.float64]
    quaternion: NDArray[np.float64]
    condition: float
    twist: Optional[NDArray[np.float64]]
    accel: Optional[NDArray[np.float64]]
    notes: list[str]
    upright: bool = True                    # False: |beta| >= 90 deg, the platform flipped (a real mode all the same)


def forward_modes(geom: Geometry, actuators: ArrayLike, rates: ArrayLike | None = None,
                  accels: ArrayLike | None = None) -> tuple[str, list[ForwardMode], int]:
    """(status, modes, n_flipped) for one actuator vector: every real assembly mode with its motion, upright
    first-class and flipped ones (|beta| >= 90 deg) flagged `upright=False`, each group sorted by beta."""
    act = validate_actuators(actuators)
    if act.ndim != 1:
        raise InputShapeError(f"forward_modes takes one actuator vector, got shape {act.shape}")
    rates = None if rates is None else _one(rates, 5, "actuator rates")
    accels = None if accels is None else _one(accels, 5, "actuator accelerations")
    sols = forward_displacement(geom, act)
    modes = [mode_motion(geom, q, rates, accels) for q in sols.solutions()]
    modes += [mode_motion(geom, q, rates, accels, upright=False) for q in sols.q[sols.real & ~sols.upright]]
    return str(sols.status), modes, int(sols.n_outside_domain)


_NO_RATES = np.zeros(5)


def mode_motion(geom: Geometry, q: NDArray[np.float64], rates: NDArray[np.float64] | None,
                accels: NDArray[np.float64] | None, upright: bool = True) -> ForwardMode:
    """Pose, forward velocity and forward acceleration (Eqs. 12a, 17) of one known assembly mode q: one kernel call
    (core.kernels.chains.forward_motion)."""
    q = np.ascontiguousarray(q, dtype=np.float64)
    out = k.forward_motion(geom.packed, q, _NO_RATES if rates is None else np.asarray(rates, dtype=np.float64),
                           _NO_RATES if accels is None else np.asarray(accels, dtype=np.float64), rates is not None,
                           accels is not None)
    return _mode_from(out, q, np.array(quaternion_from_q(q)), rates is not None, accels is not None, upright)


class TrackedMotion:
    """One measurement through the forward chain: the upright mode nearest the previous pose and its motion."""

    __slots__ = ("status", "mode", "jump", "flipped", "inside_limits", "_modes", "_upright")

    def __init__(self, status: str, mode: Optional[ForwardMode], jump: float, modes: NDArray[np.float64],
                 upright: NDArray[np.float64], flipped: int, inside_limits: bool) -> None:
        self.status = status                 # 'ok', 'no_solution' (no upright mode) or 'continuum'
        self.mode = mode                     # the chosen mode with its twist/acceleration; None unless 'ok'
        self.jump = jump                     # pose_distance(previous, chosen); inf without a solution
        self.flipped = flipped               # real modes with |beta| >= 90 deg (never chosen)
        self.inside_limits = inside_limits   # the chosen mode's legs and angles within `limits`
        self._modes, self._upright = modes, upright

    @property
    def upright_modes(self) -> NDArray[np.float64]:
        """(k, 5) every upright mode, the chosen one included (built on first use: most callers never ask)."""
        return self._modes[self._upright != 0.0]


def track_motion(geom: Geometry, actuators: ArrayLike, previous: ArrayLike, rates: ArrayLike | None = None,
                 accels: ArrayLike | None = None, limits: Limits | None = None) -> TrackedMotion:
    """track_forward + mode_motion + the limit test in one kernel call (core.kernels.chains.forward_chain): what a
    tracking node does per measurement."""
    inp = np.zeros(k.FIN_SIZE)
    inp[k.FIN_ACT:k.FIN_ACT + 5] = _one(actuators, 5, "actuators")
    inp[k.FIN_PREV:k.FIN_PREV + 5] = _one(previous, 5, "previous pose q")
    if rates is not None:
        inp[k.FIN_RATES:k.FIN_RATES + 5] = _one(rates, 5, "actuator rates")
        inp[k.FIN_HAS_RATES] = 1.0
    if accels is not None:
        inp[k.FIN_ACCELS:k.FIN_ACCELS + 5] = _one(accels, 5, "actuator accelerations")
        inp[k.FIN_HAS_ACCELS] = 1.0
    inp[k.FIN_LIMITS:k.FIN_LIMITS + 8] = (_NO_LIMITS if limits is None else limits).packed
    out = k.forward_chain(geom.packed, inp)
    head = out[:k.FX_MODES].tolist()                  # valid, status, count, best, jump as Python numbers
    if head[k.FX_VALID] == k.FK_NONFINITE_RESULT:
        raise NonFiniteResultError(NONFINITE_RESULT)
    if head[k.FX_VALID] != k.FK_VALID:
        validate_actuators(inp[k.FIN_ACT:k.FIN_ACT + 5])             # raises the error with its message
        for name, at in (("actuator rates", k.FIN_RATES), ("actuator accelerations", k.FIN_ACCELS),
                         ("previous pose q", k.FIN_PREV)):
            as_array(inp[at:at + 5], 5, name)
    count, best = int(head[k.FX_COUNT]), int(head[k.FX_BEST])
    modes = out[k.FX_MODES:k.FX_MODES + 5 * count].reshape(count, 5)
    upright = out[k.FX_UPRIGHT:k.FX_UPRIGHT + count]
    flipped = count - int(np.count_nonzero(upright))
    if best < 0:
        code = int(head[k.FX_STATUS])
        return TrackedMotion(STATUS_NONE if code == FK_OK else STATUSES[code], None, math.inf, modes, upright,
                             flipped, False)
    mode = _mode_from(out[k.FX_MOTION:k.FX_MOTION + k.M_SIZE], modes[best], out[k.FX_QUAT:k.FX_QUAT + 4],
                      rates is not None, accels is not None)
    return TrackedMotion(STATUS_OK, mode, head[k.FX_JUMP], modes, upright, flipped, out[k.FX_INSIDE] != 0.0)


#: Limits that everything is inside (track_motion without limits).
_NO_LIMITS = Limits(leg_min=1e-300, leg_max=1e300, alpha=(-1.5707, 1.5707), beta=(-1.5707, 1.5707),
                    lambda_=(-1.5707, 1.5707))


def _mode_from(motion: NDArray[np.float64], q: NDArray[np.float64], quaternion: NDArray[np.float64],
               has_rates: bool, has_accels: bool, upright: bool = True) -> ForwardMode:
    """A ForwardMode from a forward_motion buffer (layout M_* in core.kernels.chains)."""
    notes: list[str] = []
    twist = accel = None
    if motion[k.M_STATUS] == k.MOTION_SINGULAR_VELOCITY:
        notes.append(f"forward velocity needs J^-1 but J is singular at this pose (|det J| / prod(row norms) < "
                     f"{SINGULAR_RATIO:g})")
    else:
        twist = motion[k.M_TWIST:k.M_TWIST + 6] if has_rates else None
        accel = motion[k.M_ACCEL:k.M_ACCEL + 6] if has_accels else None
    return ForwardMode(q=q, position=motion[k.M_POS:k.M_POS + 3], quaternion=quaternion,
                       condition=float(motion[k.M_COND]), twist=twist, accel=accel, notes=notes, upright=upright)


def warm_up(geom: Geometry) -> None:
    """Run every single-pose chain once, and the batch chain behind plans (PoseSolver.solve_batch), so that a
    node's first message does not pay for loading (or, on a cold cache, compiling) the kernels."""
    q = np.array([0.15, 0.0, 0.2, 0.0, 1.1]) * [1, 1, 1, geom.E, geom.E]
    sol = solve_inverse(geom, q, np.zeros(6), np.zeros(6), np.zeros(6))
    solve_pose(geom, sol.ik.o, quaternion_from_q(q), limits=_NO_LIMITS)
    PoseSolver(geom, limits=_NO_LIMITS).solve_batch(sol.ik.o[None, :], np.array(quaternion_from_q(q))[None, :])
    track_motion(geom, sol.actuators, q, np.zeros(5), np.zeros(5), _NO_LIMITS)
    mode_motion(geom, q, np.zeros(5), np.zeros(5))
    forward_displacement(geom, sol.actuators)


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


__all__ = ["solve_inverse", "solve_inverse_batch", "solve_pose", "forward_modes", "mode_motion", "track_motion",
           "PoseSolver", "PoseBatch", "InverseSolution", "InverseBatch", "ForwardMode", "TrackedMotion", "warm_up", "STATUS_OK", "POLICY_PROJECT",
           "POLICY_REJECT"]
