"""The warm-up. `warm_kernels` compiles (or loads from numba's cache) every compiled entry point's registered
signatures (kernels.jit.warm_with, next to each kernel), so that no call compiles mid-run: it is what
`python -m upu5dof_ros.warm` runs, and nothing here lists kernels (a new entry point registers itself where it is
defined: docs/architecture.md "Buffers and warm-up").

`warm_up` is what a node runs at start-up, after that: each single-pose chain once, and the batch chain behind
plans, so that its first message does not pay for loading them from the cache. It loads only what the nodes call
(loading all 46 registered signatures costs about a second more per node start); a chain missing here costs a
first message its load, never a compile.
"""
from __future__ import annotations

import importlib
import pkgutil

import numpy as np

from . import kernels
from .clearance import Bodies, ClearanceModel, clearance_batch
from .constants import SERIAL_MAX
from .forward import forward_displacement
from .geometry import Geometry
from .kernels import jit
from .kernels.equations import quaternion_from_q
from .motion import NO_LIMITS, mode_motion, track_motion
from .solve import PoseSolver, solve_inverse, solve_pose
from .stiffness import StiffnessModel, stiffness, stiffness_at, stiffness_batch
from .tool import Tool, Workpiece


def kernel_modules() -> list[str]:
    """Every module of core.kernels, imported (importing a kernel module registers its entry points)."""
    names = [f"{kernels.__name__}.{m.name}" for m in pkgutil.iter_modules(kernels.__path__)]
    for name in names:
        importlib.import_module(name)
    return names


def warm_kernels() -> int:
    """Compile (or load) every registered signature of every kernel module; the number of signatures (0 when the
    kernels run interpreted)."""
    kernel_modules()
    return jit.warm_entries()


def warm_up(geom: Geometry) -> None:
    """Run every single-pose chain once, and the batch chain behind plans (PoseSolver.solve_batch), so that a
    node's first message does not pay for loading (or, on a cold cache, compiling) the kernels."""
    q = np.array([0.15, 0.0, 0.2, 0.0, 1.1]) * [1, 1, 1, geom.E, geom.E]
    sol = solve_inverse(geom, q, np.zeros(6), np.zeros(6), np.zeros(6))
    solve_pose(geom, sol.ik.o, quaternion_from_q(q), limits=NO_LIMITS)
    n = SERIAL_MAX + 1                                 # the parallel batch chain, not its serial twin
    PoseSolver(geom, limits=NO_LIMITS).solve_batch(np.repeat(sol.ik.o[None, :], n, 0),
                                                   np.repeat(np.array(quaternion_from_q(q))[None, :], n, 0))
    track_motion(geom, sol.actuators, q, np.zeros(5), np.zeros(5), NO_LIMITS)
    mode_motion(geom, q, np.zeros(5), np.zeros(5))
    forward_displacement(geom, sol.actuators)
    for bodies in (Bodies(), Bodies(workpiece=Workpiece(size=(0.1, 0.1, 0.1)))):   # with and without a part
        model = ClearanceModel(geom, bodies)
        model.distance(q)
        model.clearance(q)
        model.pair_distances(q)
        clearance_batch(geom, bodies, np.repeat(q[None, :], n, 0))       # the parallel kernel
    springs, tool = StiffnessModel(), Tool()            # the stiffness kernels (a wrench or a mass is a value)
    stiffness(geom, springs, tool, q).under_force_stiffness
    stiffness_at(sol, springs, tool, np.ones(6))       # on a solved chain: the inverse node's tool/deflection
    stiffness_batch(geom, springs, tool, np.repeat(q[None, :], n, 0))      # the parallel kernel
