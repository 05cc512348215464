"""Stiffness at a pose: a lumped-spring (virtual joint) model, K at o and at the tool tip, the compliance,
the weakest direction and the tip's deflection. Derivation and numbers: docs/stiffness.md.

The six springs sit on the six joint coordinates theta whose rates are the rows of J (Eq. 12a): r1, r2, r3 (leg
strokes), alpha, lambda (the motors) and u, a virtual prismatic joint along c = R2 in the UPU leg (between R1 and
R4), the constraint spring: J V = theta_dot for every 6-D platform twist, row 6 being the reciprocal wrench [c; d x c].
Off the 5-DoF motion the coordinates are u = c(alpha) . (o - A2) (Eq. 4c's residual), alpha and lambda the Z-X-Y
angles of R, r_i = |a_i - A_i| (SPS), r2 = sqrt(|a2 - A2|^2 - u^2) (the UPU stroke beside the lateral shift u).

Twists [v; w] at o, base frame; a displacement is o += dv, R = exp([dw]x) R. Efforts f are what the legs exert on
the platform (J^T f + W_o = 0), f = -k (theta - theta_0). The change of the applied wrench per displacement:
    K_o = J^T diag(k) J + G - M,   G = -d(J^T f)/dx at fixed f = -sum_i f_i H_i,   M = [[0, 0], [0, [F]x [r]x]],
H_i the twist Hessians of the coordinates, F the load's force at the tip and r = R d (o -> tip): the load acts at the
tip and its lever arm turns with the platform. At the tip p = o + R d (A: twist at o -> twist at p):
    K_tool = A^-T K_o A^-1,   C_tool = K_tool^-1,   deflection = C_tool [F; T about p].
K_o and K_tool are symmetric without a load and with a pure force at the tip; a torque T_p makes them
non-symmetric by -[T_p]x (a constant torque is not conservative): the eigen-figures use the symmetric part.

Every figure is computed by one kernel call per pose (core.kernels.stiffness: its buffer ST_* is read only here),
the batch by its parallel loop; this module validates, calls and turns the buffer into the typed results.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .constants import MIN_LEG, SERIAL_MAX
from .errors import ConfigError, InputShapeError, LegLengthError, NonFiniteResultError, SingularPoseError
from .geometry import Geometry, Rebuilt
from .kernels import layout
from .kernels import stiffness as ks
from .linalg import hat
from .mass import MassModel
from .policy import NONFINITE_RESULT
from .pose import validate_q
from .singularity import on_symmetric_slice
from .solution import InverseSolution
from .solve import PoseSolver, solve_inverse, with_mass
from .tool import Tool
from .validation import as_array, one_vector

#: The parameter of each StiffnessModel field (error messages, config).
PARAMETER_OF = {"leg_axial": "stiffness.leg_axial", "rotary": "stiffness.rotary",
                "constraint": "stiffness.constraint"}
#: N/m per N/um: the unit the figures are printed in.
N_PER_UM = 1e6


def _positive(field_name: str, value, n: Optional[int]):
    name = PARAMETER_OF[field_name]
    items = value if n else (value,)
    try:
        if any(isinstance(v, (bool, str)) for v in items):
            raise TypeError
        out = tuple(float(v) for v in items)
    except (TypeError, ValueError):
        raise ConfigError(f"{name} must be {n or 1} number(s), got {value!r}") from None
    if (n and len(out) != n) or not all(math.isfinite(x) and x > 0.0 for x in out):
        raise ConfigError(f"{name} must be {n or 1} finite stiffness(es) > 0 (0 and inf are refused: a rigid "
                          f"part is a large number), got {value!r}")
    return out if n else out[0]


@dataclass(frozen=True)
class StiffnessModel(Rebuilt):
    """The lumped springs: each leg's drive and screw axially (N/m, r1 r2 r3), the alpha and lambda drives
    (N m/rad), the UPU leg along its constraint force line (N/m). `k` is the diagonal in J's row order."""

    leg_axial: Tuple[float, float, float] = (1e8, 1e8, 1e8)
    rotary: Tuple[float, float] = (1e7, 1e7)
    constraint: float = 2e8
    k: NDArray[np.float64] = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        object.__setattr__(self, "leg_axial", _positive("leg_axial", self.leg_axial, 3))
        object.__setattr__(self, "rotary", _positive("rotary", self.rotary, 2))
        object.__setattr__(self, "constraint", _positive("constraint", self.constraint, None))
        k = np.array([*self.leg_axial, *self.rotary, self.constraint])
        k.flags.writeable = False
        object.__setattr__(self, "k", k)


@dataclass(slots=True)
class Stiffness:
    """The stiffness figures at one pose (SI: N/m, N/rad, N m/rad; twists [v; w], wrenches [F; T])."""

    K_o: NDArray[np.float64]               # (6, 6) at o, base frame
    K_tool: NDArray[np.float64]            # (6, 6) at the tool tip
    C_tool: NDArray[np.float64]            # (6, 6) K_tool^-1
    min_translational_stiffness: float     # N/m: the smallest eigenvalue of K_tool's translational block
    weakest_direction: NDArray[np.float64]  # (3,) base frame, unit: its eigenvector
    tip: NDArray[np.float64]               # (3,) p = o + R d
    deflection: Optional[NDArray[np.float64]] = None  # (6,) [dp; dtheta] of the tip under the wrench
    load_term: Optional[NDArray[np.float64]] = None   # (6, 6) G - M at o (None without a load)
    efforts: Optional[NDArray[np.float64]] = None     # (6,) the preload f (None without a load)

    @property
    def under_force_stiffness(self) -> float:
        """N/m: the tip's stiffness under a pure force at it, the platform free to turn (1 / the largest eigenvalue
        of C_tool's translational block; never above min_translational_stiffness), computed when asked."""
        return float(_under_force(self.C_tool)[0])

    @property
    def under_force_direction(self) -> NDArray[np.float64]:
        """(3,) its unit direction, base frame: where the tip gives most under a force."""
        return _under_force(self.C_tool)[1:4]

    def as_dict(self) -> dict:
        """The CLI's JSON form (plain lists; every value finite at a regular pose)."""
        return {"K_o": self.K_o.tolist(), "K_tool": self.K_tool.tolist(), "C_tool": self.C_tool.tolist(),
                "min_translational_stiffness": self.min_translational_stiffness,
                "weakest_direction": self.weakest_direction.tolist(),
                "under_force": {"min_translational_stiffness": self.under_force_stiffness,
                                "weakest_direction": self.under_force_direction.tolist()},
                "tip": self.tip.tolist(),
                "deflection": None if self.deflection is None else self.deflection.tolist(),
                "load_term": None if self.load_term is None else self.load_term.tolist(),
                "efforts": None if self.efforts is None else self.efforts.tolist()}


def singular_reason(q: NDArray[np.float64]) -> str:
    """Why no stiffness exists at a singular pose q (5,)."""
    slice_note = " (alpha = lambda = 0: the singular slice, errata 'Singularities')" if on_symmetric_slice(q) else ""
    return (f"J is singular at q = {np.round(q, 9).tolist()}{slice_note}: the platform has a self-motion with the "
            "drives locked, K = J^T diag(k) J is not positive definite and C = K^-1 does not exist")


def _wrench(wrench: ArrayLike) -> NDArray[np.float64]:
    return as_array(one_vector(wrench, 6, "wrench"), 6, "wrench")


# --- the kernel's buffer (core.kernels.stiffness, ST_*) and the typed results ------------------------------------

def _under_force(C: NDArray[np.float64]) -> NDArray[np.float64]:
    """[stiffness, direction (3)] of the tip under a pure force (kernels.stiffness.force_figure_into)."""
    out = np.empty(4)
    ks.force_figure_into(np.array(C[0:3, 0:3], dtype=np.float64), out, 0, np.empty(3), np.empty((3, 3)))
    return out


def _eig3(M, want_low: bool = True) -> Tuple[float, float, list]:
    """(smallest, largest eigenvalue, the unit eigenvector of the smallest (want_low) or of the largest, its largest
    component positive) of the symmetric part of a 3x3 (nested lists or an array): the kernel's Jacobi solver
    (kernels.stiffness.sym_eig3), the one every figure uses."""
    lam, V, u = np.empty(3), np.empty((3, 3)), np.empty(3)
    ks.sym_eig3(np.array(M, dtype=np.float64), lam, V)
    ks.signed_into(V, 0 if want_low else 2, u, 0)
    return float(lam[0]), float(lam[2]), u.tolist()


def _field(io: NDArray[np.float64], at: int, shape: tuple) -> NDArray[np.float64]:
    """A field of the batch buffer io (N, ST_SIZE) as an array (N,) + shape (a view)."""
    return io[:, at:at + _SIZE[shape]].reshape((len(io),) + shape)


_SIZE = {(3,): 3, (6,): 6, (3, 3): 9, (6, 6): 36}
assert (ks.ST_K_TOOL, ks.ST_C_TOOL, ks.ST_LOAD) == (ks.ST_K_O + 36, ks.ST_K_O + 72, ks.ST_K_O + 108)
_MATRICES = slice(ks.ST_K_O, ks.ST_K_O + 144)         # K_o, K_tool, C_tool, load_term: one (4, 6, 6) view
_EFF, _DEFL, _DIR = slice(ks.ST_EFF, ks.ST_EFF + 6), slice(ks.ST_DEFL, ks.ST_DEFL + 6), slice(ks.ST_DIR, ks.ST_DIR + 3)
_TIP, _Q = slice(ks.ST_TIP, ks.ST_TIP + 3), slice(ks.ST_Q, ks.ST_Q + 5)
_W, _PRE = slice(ks.ST_W, ks.ST_W + 6), slice(ks.ST_PRE, ks.ST_PRE + 6)


def _result(io: NDArray[np.float64], has_w: bool, loaded: bool) -> Stiffness:
    """One pose's buffer (ST_SIZE,) as a Stiffness (views into it)."""
    M = io[_MATRICES].reshape(4, 6, 6)
    return Stiffness(M[0], M[1], M[2], float(io[ks.ST_MIN_K]), io[_DIR], io[_TIP], io[_DEFL] if has_w else None,
                     M[3] if loaded else None, io[_EFF] if loaded else None)


def _loads(io: NDArray[np.float64], wrench, preload) -> None:
    """Write the wrench (shape-checked here, finiteness in the kernel) and the preload into io."""
    if wrench is not None:
        io[..., ks.ST_W:ks.ST_W + 6] = wrench
        io[..., ks.ST_HAS_W] = 1.0
    if preload is not None:
        io[..., ks.ST_PRE:ks.ST_PRE + 6] = preload
        io[..., ks.ST_HAS_PRE] = 1.0


def _vector(x, n: int, name: str):
    """x as one vector of n values for the buffer: an array (n,) as it is (the buffer's copy converts it), anything
    else through one_vector (its shape errors)."""
    return x if x.__class__ is np.ndarray and x.shape == (n,) else one_vector(x, n, name)


def _refuse(status: float, q: NDArray[np.float64], wrench) -> None:
    """The exception of a pose the kernel stopped at, in the order of the checks (wrench, then q)."""
    if wrench is not None:
        _wrench(wrench)                               # NonFiniteInputError
    if status == ks.STIFF_SINGULAR:
        raise SingularPoseError(singular_reason(q))
    if status == ks.STIFF_NONFINITE:
        raise NonFiniteResultError(NONFINITE_RESULT)
    validate_q(q)                                     # NaN, Inf, outside the domain
    raise LegLengthError(f"a platform joint coincides with its base joint (leg length <= {MIN_LEG:g} m)")


# --- the formulas' building blocks, on (..., 6, 6) arrays -----------------------------------------------------

def tip_map(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """A^-1 (..., 6, 6) = [[I, [r]x], [0, I]]: a twist at the tip p = o + r -> the same twist at o."""
    Ainv = np.zeros(r.shape[:-1] + (6, 6))
    Ainv[..., range(6), range(6)] = 1.0
    Ainv[..., 0:3, 3:6] = hat(r)
    return Ainv


def lever_term(force: NDArray[np.float64], r: NDArray[np.float64]) -> NDArray[np.float64]:
    """M (..., 6, 6) = [[0, 0], [0, [F]x [r]x]]: the change of r x F about o as r = R d turns with the platform."""
    M = np.zeros(r.shape[:-1] + (6, 6))
    fr = np.einsum("...j,...j->...", force, r)[..., None, None]
    M[..., 3:6, 3:6] = r[..., :, None] * force[..., None, :] - fr * np.eye(3)
    return M


def _rows(x, lead: tuple, shape: tuple) -> NDArray[np.float64]:
    """x broadcast to lead + shape, as a fresh C-contiguous (n,) + shape float64 array (zeros for None)."""
    n = int(np.prod(lead))
    if x is None:
        return np.zeros((n,) + shape)
    return np.array(np.broadcast_to(np.asarray(x, dtype=np.float64), lead + shape)).reshape((n,) + shape)


def load_term(geom: Geometry, q, J, s, legs, f) -> NDArray[np.float64]:
    """G = -sum_i f_i H_i (..., 6, 6): q (..., 5), J (..., 6, 6), s (..., 3, 3) rows e_i = R a_i^m, legs (..., 3),
    efforts f (..., 6). H_i[a, b] = d/d(x_b) of row i's entry a (the row taken at the displaced pose); the kernel's
    kernels.stiffness.load_term_into."""
    lead = np.shape(J)[:-2]
    L = np.empty((int(np.prod(lead)), 6, 6))
    ks.load_terms(float(geom.E), _rows(q, lead, (5,)), _rows(J, lead, (6, 6)), _rows(s, lead, (3, 3)),
                  _rows(legs, lead, (3,)), _rows(f, lead, (6,)), L)
    return L.reshape(lead + (6, 6))


def figures(geom, model: StiffnessModel, tool: Tool, q, J, R, s, legs, wrench=None, preload=None):
    """(K_o, K_tool, C_tool, deflection, load term, efforts, tip offset r) of poses (one or a batch) from their
    chain terms: q, J, R, s (rows e_i = R a_i^m), legs; `wrench` [F; T about the tip] (..., 6) or None, `preload`
    extra efforts (the weights) or None (q, s, legs may be None without either). NaN figures where J is singular."""
    lead = np.shape(J)[:-2]
    io = np.zeros((int(np.prod(lead)), ks.ST_SIZE))
    io[:, ks.ST_Q:ks.ST_Q + 5] = _rows(q, lead, (5,))
    _loads(io, None if wrench is None else _rows(wrench, lead, (6,)),
           None if preload is None else _rows(preload, lead, (6,)))
    d0, d1, d2 = tool.offset
    ks.figures_rows(geom.packed, model.k, d0, d1, d2, _rows(R, lead, (3, 3)), np.zeros((len(io), 3)),
                    _rows(s, lead, (3, 3)), _rows(legs, lead, (3,)), _rows(J, lead, (6, 6)), io)
    loaded = wrench is not None or preload is not None

    def out(at, shape):
        return _field(io, at, shape).reshape(lead + shape)
    return (out(ks.ST_K_O, (6, 6)), out(ks.ST_K_TOOL, (6, 6)), out(ks.ST_C_TOOL, (6, 6)),
            out(ks.ST_DEFL, (6,)) if wrench is not None else None, out(ks.ST_LOAD, (6, 6)) if loaded else None,
            out(ks.ST_EFF, (6,)) if loaded else None, out(ks.ST_TIP, (3,)))


# --- one pose, a batch ------------------------------------------------------------------------------------------

def stiffness_at(solution: InverseSolution, model: StiffnessModel, tool: Tool, wrench: ArrayLike | None = None,
                 preload: ArrayLike | None = None) -> Stiffness:
    """The stiffness figures of a solved pose (solve_inverse without a wrench): one kernel call on its chain buffer.
    wrench: [F; T] (6,) at the tool tip, base frame; preload: efforts of other loads (the weights) or None."""
    if not solution.regular:
        raise SingularPoseError(singular_reason(solution.ik.q))
    io = np.zeros(ks.ST_SIZE)
    if wrench is not None:
        io[_W] = _vector(wrench, 6, "wrench")
        io[ks.ST_HAS_W] = 1.0
    if preload is not None:
        io[_PRE] = preload
        io[ks.ST_HAS_PRE] = 1.0
    d0, d1, d2 = tool.offset
    if ks.stiffness_chain(solution.geometry.packed, model.k, d0, d1, d2, solution.buffer, io):
        _refuse(io[ks.ST_STATUS], solution.ik.q, wrench)
    return _result(io, wrench is not None, wrench is not None or preload is not None)


def stiffness(geom: Geometry, model: StiffnessModel, tool: Tool, q: ArrayLike, wrench: ArrayLike | None = None,
              mass: MassModel | None = None) -> Stiffness:
    """K at o and at the tool tip, C_tool, the weakest direction and the tip's deflection at pose q (5,).

    wrench: [F; T] (6,) applied at the tool tip (force at p = o + R d, torque about p; base frame), or None. With a
    wrench or a mass model (the weights preload the springs) K has the load term. SingularPoseError at a singular
    pose; NonFiniteInputError / InputShapeError for bad q or wrench."""
    if mass is not None and not mass.is_static:       # the weights' efforts: the inverse chain with the mass model
        W = None if wrench is None else _wrench(wrench)
        sol = solve_inverse(geom, q, mass=mass)
        return stiffness_at(sol, model, tool, W, sol.efforts if sol.regular else None)
    io = np.zeros(ks.ST_SIZE)
    if wrench is not None:
        io[_W] = _vector(wrench, 6, "wrench")
        io[ks.ST_HAS_W] = 1.0
    io[_Q] = _vector(q, 5, "pose parameters q")
    d0, d1, d2 = tool.offset
    if ks.stiffness_pose(geom.packed, model.k, d0, d1, d2, io):
        _refuse(io[ks.ST_STATUS], io[_Q], wrench)
    return _result(io, wrench is not None, wrench is not None)


@dataclass(frozen=True)
class StiffnessBatch:
    """stiffness() for N poses (maps): the fields of Stiffness with a leading axis N; NaN where not `regular`."""

    K_o: NDArray[np.float64]
    K_tool: NDArray[np.float64]
    C_tool: NDArray[np.float64]
    min_translational_stiffness: NDArray[np.float64]
    weakest_direction: NDArray[np.float64]
    under_force_stiffness: NDArray[np.float64]
    under_force_direction: NDArray[np.float64]
    tip: NDArray[np.float64]
    regular: NDArray[np.bool_]
    deflection: Optional[NDArray[np.float64]] = None
    load_term: Optional[NDArray[np.float64]] = None

    def __len__(self) -> int:
        return len(self.regular)


def stiffness_batch(geom: Geometry, model: StiffnessModel, tool: Tool, q: ArrayLike, wrench: ArrayLike | None = None,
                    mass: MassModel | None = None) -> StiffnessBatch:
    """stiffness() for poses q (N, 5) in one parallel kernel call (one wrench (6,) at the tip for all, or (N, 6));
    singular poses are not refused but flagged (`regular` False, their figures NaN)."""
    Q = validate_q(q)
    if Q.ndim != 2:
        raise InputShapeError(f"stiffness_batch takes poses (N, 5), got shape {Q.shape}")
    W = None if wrench is None else np.broadcast_to(as_array(wrench, 6, "wrench"), (len(Q), 6))
    pre = None
    if mass is not None and not mass.is_static:      # the weights' efforts: the inverse chain with the mass model
        inp = np.zeros((len(Q), layout.CI_SIZE))
        inp[:, layout.CI_Q:layout.CI_Q + 5] = Q
        pre = PoseSolver(geom, mass=mass).solve_rows(with_mass(inp, mass)).efforts
    io = np.zeros((len(Q), ks.ST_SIZE))
    io[:, ks.ST_Q:ks.ST_Q + 5] = Q
    io[:, ks.ST_WANT_FORCE] = 1.0
    _loads(io, W, pre)
    d0, d1, d2 = tool.offset
    if len(Q) <= SERIAL_MAX:                          # a few poses: no parallel launch (constants.SERIAL_MAX)
        for row in io:
            ks.stiffness_pose(geom.packed, model.k, d0, d1, d2, row)
    else:
        ks.stiffness_poses(geom.packed, model.k, d0, d1, d2, io)
    status = io[:, ks.ST_STATUS]
    if np.any(status == ks.STIFF_LEG):
        raise LegLengthError(f"a platform joint coincides with its base joint (leg length <= {MIN_LEG:g} m)")
    loaded = W is not None or pre is not None
    return StiffnessBatch(K_o=_field(io, ks.ST_K_O, (6, 6)), K_tool=_field(io, ks.ST_K_TOOL, (6, 6)),
                          C_tool=_field(io, ks.ST_C_TOOL, (6, 6)), min_translational_stiffness=io[:, ks.ST_MIN_K],
                          weakest_direction=_field(io, ks.ST_DIR, (3,)), under_force_stiffness=io[:, ks.ST_FORCE_K],
                          under_force_direction=_field(io, ks.ST_FORCE_DIR, (3,)), tip=_field(io, ks.ST_TIP, (3,)),
                          regular=status != ks.STIFF_SINGULAR,
                          deflection=_field(io, ks.ST_DEFL, (6,)) if W is not None else None,
                          load_term=_field(io, ks.ST_LOAD, (6, 6)) if loaded else None)


__all__ = ["StiffnessModel", "Stiffness", "StiffnessBatch", "stiffness", "stiffness_at", "stiffness_batch",
           "figures", "load_term", "lever_term", "tip_map", "singular_reason", "N_PER_UM", "PARAMETER_OF"]
