"""Interference: one clearance model of the legs, the plates, the tool, the spindle and the part, exact and compiled.

The bodies (docs/clearance.md has the drawing and the pair list):
- each leg i as two capsules (a segment with a radius): its cylinder from A_i toward a_i, `bodies.cylinder_length`
  long with `bodies.cylinder_radius`, and its rod from a_i back toward A_i, `bodies.rod_length` with
  `bodies.rod_radius` (the UPU leg, leg 2, with `bodies.upu_*` where those are > 0). These are the URDF's cylinders.
- the platform and the base as plates: the triangle of their joints, swept by a sphere of half the plate's thickness
  (a rounded triangular prism of `bodies.platform_thickness`, `bodies.base_thickness`); the platform's mid-plane lies
  half a thickness above its joints along its z, the base's half a thickness below z = 0.
- the tool as a capsule from the tip along `tool.axis` for `tool.length` with `tool.radius`, and the spindle
  continuing from the tool's end for `bodies.spindle_length` with `bodies.spindle_radius` (core.tool).
- optionally the part, a box in the part frame (`workpiece.size`; core.tool.Workpiece).

The distance of two bodies is the distance of their cores less the radii, in closed form (kernels.distance); a
negative one is a penetration depth. `clearance` is the smallest over the checked pairs: every pair of bodies not
joined by a joint (PAIR_RULES says which are left out, and why).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional, Tuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .constants import SERIAL_MAX
from .errors import CollisionError, ConfigError, LegLengthError
from .geometry import Geometry, Rebuilt
from .kernels import clearance as kc
from .pose import validate_q
from .tool import Tool, Workpiece

BODY_NAMES: Tuple[str, ...] = kc.BODY_NAMES

#: The pairs left out of the check, each with its reason (docs/clearance.md lists them from here).
PAIR_RULES: Tuple[Tuple[str, str, str], ...] = (
    *((f"r{i}_cylinder", f"r{i}_rod", "joined: the leg's prismatic joint") for i in (1, 2, 3)),
    *((f"r{i}_cylinder", "base", "joined: the leg's base joint at A_i") for i in (1, 2, 3)),
    *((f"r{i}_rod", "platform", "joined: the leg's platform joint at a_i") for i in (1, 2, 3)),
    ("tool", "platform", "one rigid body: the tool is held by the platform"),
    ("spindle", "platform", "one rigid body: the spindle is mounted in the platform"),
    ("tool", "spindle", "one rigid body: the tool is held in the spindle"),
    ("tool", "workpiece", "the tool tip is meant to touch the part"),
    ("platform", "workpiece", "only the spindle and the legs are checked against the part"),
    ("base", "workpiece", "one rigid body: the part is fixed to the base"),
)
_LEFT_OUT = {frozenset(p[:2]) for p in PAIR_RULES}


def checked_pairs(with_workpiece: bool) -> Tuple[Tuple[str, str], ...]:
    """Every checked pair of body names, the capsule first (then the plate, then the part), in the kernel's order:
    capsule pairs first (cheap, and a small first bound lets the others be skipped)."""
    names = BODY_NAMES if with_workpiece else BODY_NAMES[:-1]
    kind = {n: int(kc.BODY_KIND[k]) for k, n in enumerate(BODY_NAMES)}
    out = []
    for a in range(len(names)):
        for b in range(a + 1, len(names)):
            i, j = names[a], names[b]
            if frozenset((i, j)) in _LEFT_OUT:
                continue
            out.append((i, j) if kind[i] <= kind[j] else (j, i))
    return tuple(sorted(out, key=lambda p: (kind[p[0]] + kind[p[1]], BODY_NAMES.index(p[0]),
                                            BODY_NAMES.index(p[1]))))


@dataclass(frozen=True)
class Bodies(Rebuilt):
    """The machine's bodies for the clearance model (m). The UPU leg's `upu_*` values of 0 take the SPS legs'."""

    cylinder_radius: float = 0.03
    cylinder_length: float = 0.75
    rod_radius: float = 0.02
    rod_length: float = 0.65
    upu_cylinder_radius: float = 0.0
    upu_cylinder_length: float = 0.0
    upu_rod_radius: float = 0.0
    upu_rod_length: float = 0.0
    platform_thickness: float = 0.01
    base_thickness: float = 0.01
    spindle_radius: float = 0.04
    spindle_length: float = 0.04
    tool: Tool = field(default_factory=Tool)
    workpiece: Workpiece = field(default_factory=Workpiece)
    #: The kernel's form (kernels.clearance.BODY) and the checked pairs as body indices (P, 2).
    packed: NDArray[np.float64] = field(init=False, repr=False, compare=False, default=None)
    pairs: NDArray[np.int64] = field(init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        for name in ("cylinder_radius", "cylinder_length", "rod_radius", "rod_length", "upu_cylinder_radius",
                     "upu_cylinder_length", "upu_rod_radius", "upu_rod_length", "platform_thickness",
                     "base_thickness", "spindle_radius", "spindle_length"):
            x = float(getattr(self, name))
            if not (np.isfinite(x) and x >= 0.0):
                raise ConfigError(f"bodies.{name} must be a finite length >= 0 m, got {getattr(self, name)!r}")
            object.__setattr__(self, name, x)
        values = {
            **{name: self.leg_values(name) for name in ("cylinder_radius", "cylinder_length", "rod_radius",
                                                         "rod_length")},
            "platform_thickness": self.platform_thickness, "base_thickness": self.base_thickness,
            "tool_offset": self.tool.offset, "tool_axis": self.tool.axis, "tool_length": self.tool.length,
            "tool_radius": self.tool.radius, "spindle_length": self.spindle_length,
            "spindle_radius": self.spindle_radius, "workpiece_position": self.workpiece.position,
            "workpiece_rotation": self.workpiece.rotation.ravel(),
            "workpiece_half": 0.5 * np.asarray(self.workpiece.size),
        }
        packed = np.zeros(kc.BODY_SIZE)
        for name, (a, b) in kc.BODY_AT.items():
            packed[a:b] = values[name]
        packed.flags.writeable = False
        pairs = np.array([[BODY_NAMES.index(i), BODY_NAMES.index(j)]
                          for i, j in checked_pairs(self.workpiece.has_box)], dtype=np.int64)
        pairs.flags.writeable = False
        object.__setattr__(self, "packed", packed)
        object.__setattr__(self, "pairs", pairs)

    def leg_values(self, name: str) -> Tuple[float, float, float]:
        """bodies.<name> of legs 1, 2, 3: the UPU leg (2) takes bodies.upu_<name> where that is > 0."""
        sps, upu = getattr(self, name), getattr(self, f"upu_{name}")
        return (sps, upu if upu > 0.0 else sps, sps)

    @property
    def pair_names(self) -> Tuple[Tuple[str, str], ...]:
        """The checked pairs, in the order of `pairs` and of pair_distances."""
        return tuple((BODY_NAMES[i], BODY_NAMES[j]) for i, j in self.pairs)


@dataclass(frozen=True)
class Clearance:
    """The smallest distance between any checked pair at one pose: `distance` (m; negative: a penetration depth),
    the pair's body names (the first body's point first) and the two closest points (2, 3) in the base frame."""

    distance: float
    pair: Tuple[str, str]
    points: NDArray[np.float64]

    def as_dict(self) -> dict:
        """The CLI's JSON form: {"distance": m, "pair": [body, body], "points": [[3], [3]]}."""
        return {"distance": float(self.distance), "pair": list(self.pair), "points": self.points.tolist()}

    def describe(self) -> str:
        """One line: '12.3 mm between r1_rod and spindle' (or 'penetrate by')."""
        if self.distance >= 0.0:
            return f"{self.distance * 1e3:.3f} mm between {self.pair[0]} and {self.pair[1]}"
        return f"{self.pair[0]} and {self.pair[1]} interpenetrate by {-self.distance * 1e3:.3f} mm"


class ClearanceModel:
    """A geometry and its bodies with the kernel's buffers preallocated (like Pinocchio's Model and Data), for a
    stream of poses (a node's set-points): one kernel call per pose."""

    def __init__(self, geom: Geometry, bodies: Bodies) -> None:
        self.geom, self.bodies = geom, bodies
        self._work = np.zeros(kc.WORK_SIZE)
        self._out = np.zeros(kc.OUT_SIZE)
        self._none = np.zeros(0)
        self._q = np.zeros(5)          # the pose copied in: one kernel specialisation whatever array the caller has

    def distance(self, q: NDArray[np.float64]) -> float:
        """The clearance (m) of one valid pose q (5,) (float64, finite, in the domain: the caller has checked it),
        and nothing else: the cheapest call, for a check on a command path."""
        self._q[:] = q
        kc.clearance_into(self.geom.packed, self._q, self.bodies.packed, self.bodies.pairs, self._work, self._out,
                          self._none)
        return float(self._out[kc.OUT_DISTANCE])

    def clearance(self, q: ArrayLike) -> Clearance:
        """The Clearance of one pose q (5,)."""
        q = validate_q(q)
        if q.shape != (5,):
            raise ConfigError(f"ClearanceModel.clearance takes one pose (5,), got shape {q.shape}; use "
                              "clearance_batch")
        self._q[:] = q
        status = kc.clearance_into(self.geom.packed, self._q, self.bodies.packed, self.bodies.pairs, self._work,
                                   self._out, self._none)
        if status:
            raise LegLengthError("a platform joint coincides with its base joint: no leg direction")
        return self._result(self._out)

    def _result(self, out: NDArray[np.float64]) -> Clearance:
        i, j = self.bodies.pairs[int(out[kc.OUT_PAIR])]
        points = np.array([out[kc.OUT_P1:kc.OUT_P1 + 3], out[kc.OUT_P2:kc.OUT_P2 + 3]])
        return Clearance(float(out[kc.OUT_DISTANCE]), (BODY_NAMES[i], BODY_NAMES[j]), points)

    def pair_distances(self, q: ArrayLike) -> NDArray[np.float64]:
        """Every checked pair's signed distance (P,) at one pose q, in the order of bodies.pair_names."""
        q = validate_q(q)
        every = np.zeros(len(self.bodies.pairs))
        self._q[:] = q
        kc.clearance_into(self.geom.packed, self._q, self.bodies.packed, self.bodies.pairs, self._work, self._out,
                          every)
        return every

    def check(self, q: ArrayLike, min_clearance: float) -> Clearance:
        """The Clearance of pose q, or CollisionError naming the pair when it is below min_clearance."""
        c = self.clearance(q)
        if not c.distance >= min_clearance:
            raise CollisionError(collision_reason(c, min_clearance), c)
        return c


def collision_reason(c: Clearance, min_clearance: float) -> str:
    """The one refusal text of every path (node, plan, machine, jog): 'clearance 1.200 mm between r1_rod and
    spindle below limits.min_clearance 5 mm'."""
    return f"clearance: {c.describe()}, below limits.min_clearance {min_clearance * 1e3:g} mm"


def clearance(geom: Geometry, bodies: Bodies, q: ArrayLike) -> Clearance:
    """The smallest distance between any checked pair of bodies at pose q (5,), the pair and its closest points."""
    return ClearanceModel(geom, bodies).clearance(q)


def pair_distances(geom: Geometry, bodies: Bodies, q: ArrayLike) -> NDArray[np.float64]:
    """Every checked pair's signed distance at pose q (bodies.pair_names gives their order)."""
    return ClearanceModel(geom, bodies).pair_distances(q)


@dataclass(frozen=True)
class ClearanceBatch:
    """clearance_batch's result for N poses: distance (N,) and the index of the closest pair (N,) in pair_names."""

    distance: NDArray[np.float64]
    pair: NDArray[np.int64]
    points: NDArray[np.float64]         # (N, 2, 3)
    pair_names: Tuple[Tuple[str, str], ...]

    def at(self, n: int) -> Clearance:
        return Clearance(float(self.distance[n]), self.pair_names[int(self.pair[n])], self.points[n])


def clearance_batch(geom: Geometry, bodies: Bodies, q: ArrayLike) -> ClearanceBatch:
    """The clearance of poses q (N, 5) in one parallel kernel call (the workspace and the sweeps)."""
    Q = np.array(validate_q(q).reshape(-1, 5), order="C")   # a writable copy: one kernel specialisation
    out, status = np.empty((len(Q), kc.OUT_SIZE)), np.zeros(len(Q), np.int64)
    if len(Q) <= SERIAL_MAX:                          # a few poses: no parallel launch (constants.SERIAL_MAX)
        work, none = np.empty(kc.WORK_SIZE), np.zeros(0)
        for n in range(len(Q)):
            status[n] = kc.clearance_into(geom.packed, Q[n], bodies.packed, bodies.pairs, work, out[n], none)
    else:
        kc.clearances(geom.packed, Q, bodies.packed, bodies.pairs, out, status)
    if np.any(status):
        raise LegLengthError(f"a platform joint coincides with its base joint at pose {int(np.argmax(status))}")
    return ClearanceBatch(distance=out[:, kc.OUT_DISTANCE], pair=out[:, kc.OUT_PAIR].astype(np.int64),
                          points=out[:, kc.OUT_P1:kc.OUT_P2 + 3].reshape(-1, 2, 3), pair_names=bodies.pair_names)


@dataclass(frozen=True)
class ClearanceCheck:
    """limits.min_clearance on the bodies of one machine: what every path that accepts motion asks (the node's
    targets, trajectories and paths, `upu5dof plan`, jogging, the simulator)."""

    geometry: Geometry
    bodies: Bodies
    min_clearance: float

    def model(self) -> ClearanceModel:
        """A ClearanceModel with its own buffers, for a stream of single poses."""
        return ClearanceModel(self.geometry, self.bodies)

    def first_below(self, q: ArrayLike) -> Optional[Tuple[int, Clearance]]:
        """(index, Clearance) of the first pose of q (N, 5) whose clearance is below min_clearance, or None."""
        batch = clearance_batch(self.geometry, self.bodies, q)
        bad = np.flatnonzero(~(batch.distance >= self.min_clearance))
        return None if not len(bad) else (int(bad[0]), batch.at(int(bad[0])))

    def reason(self, c: Clearance) -> str:
        return collision_reason(c, self.min_clearance)


def check_for(settings) -> Optional[ClearanceCheck]:
    """The ClearanceCheck of a Settings when limits.check_clearance is on, else None (nothing is checked)."""
    if not settings.limits_check_clearance:
        return None
    return ClearanceCheck(settings.geometry, settings.bodies, settings.limits_min_clearance)


__all__ = ["Bodies", "Clearance", "ClearanceModel", "ClearanceBatch", "BODY_NAMES", "PAIR_RULES", "checked_pairs",
           "clearance", "pair_distances", "clearance_batch", "collision_reason", "ClearanceCheck", "check_for"]
