"""The typed results of the inverse chain: InverseSolution (one pose) and PoseBatch (n poses), views into the kernel's
buffer (its fields declared in core.kernels.layout, CX_*), built on first use. They are the only readers of that
buffer above the kernels, and its only writer (`replace_static_efforts`: the calibrated machine's statics, for
core.calibration.solver): the ROS shell asks them for the values it publishes (`command_values`,
`command_arrays`), never for offsets.
"""
from __future__ import annotations

import array
from functools import cached_property
from typing import Optional, Sequence

import numpy as np
from numpy.typing import NDArray

from .constants import COMMAND_FIELDS, SINGULAR_RATIO
from .geometry import Geometry
from .inverse import InverseDisplacement
from .jacobian import ConstraintLine
from .kernels import layout
from .kernels.buffer import View
from .kernels.equations import quaternion_from_q
from .mass import DynamicEfforts
from .statics import RodLoads, paper_constraint_torque, rod_loads

#: Where each command field (5 values: [m, m, m, rad, rad], their rates, accelerations, the efforts
#: [Fa1 Fa2 Fa3 T_alpha T_lambda]) starts in a chain buffer.
COMMAND_OFFSETS = {"positions": layout.CX_ACT, "velocities": layout.CX_RATES, "accelerations": layout.CX_AIN,
                   "effort": layout.CX_EFF}
#: The indices of the 20 numbers of a complete command (COMMAND_FIELDS order) in a chain buffer.
COMMAND_INDEX = np.concatenate([np.arange(COMMAND_OFFSETS[f], COMMAND_OFFSETS[f] + 5) for f in COMMAND_FIELDS])


class InverseSolution:
    """Everything the inverse chain gives for one pose, as views into the kernel's buffer (layout in
    core.kernels.layout), built on first use: a node that publishes four vectors pays for four views."""

    # Plain views of the buffer (a view, not a copy, on each access); `wrench` is the input's.
    q = View(layout.CX, "Q", "(5,) the pose parameters (alpha, beta, lambda, Yo, Zo)")
    actuators = View(layout.CX, "ACT", "(5,) (r1, r2, r3, alpha, lambda)")
    J = View(layout.CX, "J", "(6, 6) the Jacobian of Eq. 12a")
    twist = View(layout.CX, "V", "(6,) the twist used: admissible (projected under 'project'), zero if none")
    accel = View(layout.CX, "ACC", "(6,) the acceleration used (see solve_inverse for a missing one)")
    wrench = View(layout.CI, "W", "(6,) the external wrench [F; T] at o", source="_inp")
    velocity = View(layout.CX, "RATES", "(5,) actuator rates")
    acceleration = View(layout.CX, "AIN", "(5,) actuator accelerations", shape=(5,))
    constraint_force = View(layout.CX, "CWRENCH", "(3,) the UPU constraint force on the platform, Fc c (N)",
                            shape=(3,))
    constraint_moment = View(layout.CX, "CWRENCH", "(3,) its moment about o, d x Fc c (N m)", at=3, shape=(3,))

    def __init__(self, geom: Geometry, out: NDArray[np.float64], inp: NDArray[np.float64], notes: list[str]):
        self.buffer, self._inp, self.notes = out, inp, notes
        self.geometry = geom
        self.geometry_base_joint_2 = geom.base_joints[1]
        self.regular = bool(out[layout.CX_RATIO] >= SINGULAR_RATIO)
        if not self.regular:
            notes.append("J is singular at this pose: efforts and constraint loads are undefined")
        self.condition = float(out[layout.CX_COND])
        self.det = float(out[layout.CX_DET])

    @property
    def status(self) -> int:
        """The chain's status code (layout.CHAIN_*; CHAIN_OK for every solution the solvers return)."""
        return int(self.buffer[layout.CX_STATUS])

    def replace_static_efforts(self, static: NDArray[np.float64]) -> None:
        """Make the static efforts (the external wrench's part, first five) `static` and move the total by as much,
        in this solution's buffer (a PoseBatch row for batch.solution(i)): the calibrated machine's statics."""
        out = self.buffer
        out[layout.CX_EFF:layout.CX_EFF + 5] += static - out[layout.CX_STATIC:layout.CX_STATIC + 5]
        out[layout.CX_STATIC:layout.CX_STATIC + 5] = static

    def _mat(self, at: int) -> NDArray[np.float64]:
        return self.buffer[at:at + 9].reshape(3, 3)

    @cached_property
    def ik(self) -> InverseDisplacement:
        out = self.buffer
        return InverseDisplacement(q=out[layout.CX_Q:layout.CX_Q + 5], o=out[layout.CX_O:layout.CX_O + 3],
                                   R=self._mat(layout.CX_R), a=self._mat(layout.CX_A), e=self._mat(layout.CX_E),
                                   legs=out[layout.CX_LEGS:layout.CX_LEGS + 3], delta=self._mat(layout.CX_DELTA),
                                   line=out[layout.CX_LINE:layout.CX_LINE + 9])

    @cached_property
    def line(self) -> ConstraintLine:
        at = layout.CX_LINE
        return ConstraintLine(c=self.buffer[at:at + 3], Q=self.buffer[at + 3:at + 6], d=self.buffer[at + 6:at + 9])


    @property
    def inside_limits(self) -> Optional[bool]:
        """Whether the legs and angles are inside the limits given to solve_pose (None when none were given)."""
        return bool(self.buffer[layout.CX_INSIDE]) if self._inp[layout.CI_CHECK_LIMITS] else None


    @property
    def efforts(self) -> Optional[NDArray[np.float64]]:
        """(6,) [Fa1, Fa2, Fa3, T_alpha, T_lambda, Fc] on the platform, or None when J is singular. With a mass
        model these are the dynamic efforts (`dynamics` has their parts); without one, the static ones (Eq. 12b)."""
        return self.buffer[layout.CX_EFF:layout.CX_EFF + 6] if self.regular else None

    @property
    def dynamics(self) -> Optional[DynamicEfforts]:
        """The efforts and their static, gravity and inertial parts; None when J is singular."""
        return dynamic_efforts(self.buffer) if self.regular else None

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
        return self.constraint_force, self.constraint_moment

    def command_values(self) -> list[float]:
        """The complete command: positions, velocities, accelerations, efforts (COMMAND_FIELDS order, 20 floats)."""
        return self.buffer[COMMAND_INDEX].tolist()

    def command_arrays(self, fields: Sequence[str] = COMMAND_FIELDS) -> list[array.array]:
        """The command fields asked for, each as array('d') of 5 (a message field without per-element checks), from
        one copy of the buffer's bytes."""
        raw = self.buffer.tobytes()
        return [array.array("d", raw[8 * COMMAND_OFFSETS[f]:8 * COMMAND_OFFSETS[f] + 40]) for f in fields]

    def with_actuator_motion(self, position: NDArray[np.float64], velocity: NDArray[np.float64],
                             acceleration: NDArray[np.float64]) -> "InverseSolution":
        """A copy whose actuator positions, rates and accelerations are the given set-point (an online filter's
        state on the way to this target); everything else (pose, J, efforts, constraint loads) stays the
        target's."""
        out = self.buffer.copy()
        out[layout.CX_ACT:layout.CX_ACT + 5] = position
        out[layout.CX_RATES:layout.CX_RATES + 5] = velocity
        out[layout.CX_AIN:layout.CX_AIN + 5] = acceleration
        return InverseSolution(self.geometry, out, self._inp, list(self.notes))


def dynamic_efforts(out: NDArray[np.float64]) -> DynamicEfforts:
    """Views of a chain buffer (one row or a batch) as DynamicEfforts."""
    def part(at: int) -> NDArray[np.float64]:
        return out[..., at:at + 6]
    return DynamicEfforts(total=part(layout.CX_EFF), static=part(layout.CX_STATIC), gravity=part(layout.CX_GRAVITY),
                          inertial=part(layout.CX_INERTIAL))


class PoseBatch:
    """PoseSolver.solve_batch's result: row i of `buffer` is what solve() gives for target i (the layout CX_* in
    core.kernels.layout); the columns below are views, `solution(i)` is one row as an InverseSolution."""

    def __init__(self, geom: Geometry, out: NDArray[np.float64], inp: NDArray[np.float64], notes: list[str]):
        self.geom, self.buffer, self._inp, self.notes = geom, out, inp, notes
        self.q = out[:, layout.CX_Q:layout.CX_Q + 5]
        self.actuators = out[:, layout.CX_ACT:layout.CX_ACT + 5]
        self.velocity = out[:, layout.CX_RATES:layout.CX_RATES + 5]
        self.acceleration = out[:, layout.CX_AIN:layout.CX_AIN + 5]
        self.efforts = out[:, layout.CX_EFF:layout.CX_EFF + 6]
        self.dynamics = dynamic_efforts(out)
        self.condition = out[:, layout.CX_COND]
        self.inside_limits = out[:, layout.CX_INSIDE] != 0.0
        self.regular = out[:, layout.CX_RATIO] >= SINGULAR_RATIO

    def __len__(self) -> int:
        return len(self.buffer)

    def solution(self, i: int) -> InverseSolution:
        return InverseSolution(self.geom, self.buffer[i], self._inp[i], [])


__all__ = ["InverseSolution", "PoseBatch", "COMMAND_FIELDS", "COMMAND_OFFSETS", "COMMAND_INDEX", "dynamic_efforts"]
