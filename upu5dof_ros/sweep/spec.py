"""SPEC.yaml of `upu5dof design`: reading and validation (every problem is a SpecError with one clear line).

```yaml
variables:                       # any float parameter of config.PARAMETERS, with its [min, max]
  geometry.base_side: [0.8, 1.4]
objectives:                      # each max or min (any of OBJECTIVES)
  volume: max
  stiffness: max                 # N/m: the smallest tip stiffness over the usable workspace
constraints:                     # restrict the workspace as `upu5dof workspace` does (CONSTRAINTS)
  min_leg_distance: 0.05         # m  (--min-leg-distance: the leg axes only)
  angle_limit: 1.0472            # rad (--angle-limit)
  clearance: 0.005               # m  (--clearance: the body model at the witness poses)
method: nsga2                    # nsga2 (pymoo) or grid
grid: 5                          # points per variable for method grid, endpoints included
population: 40
generations: 10
seed: 1
resolution: [0.04, 0.02]         # workspace grid (m), coarse to fine
task: path/to/waypoints.yaml     # optional (the `upu5dof plan` format; relative to the spec's folder)
```
The task's poses are read here, in the client: the tasks carry them as arrays (a cluster has no shared files).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, Iterator, Mapping, Optional, Tuple

import numpy as np

from ..config import SPEC_BY_NAME, read_yaml_file
from ..core.errors import Upu5dofError
from ..core.trajectories import PAPER_WRENCH, demo_trajectory

#: Objectives a spec may name (docs/design.md defines each).
OBJECTIVES = ("volume", "usable_volume", "mean_condition", "peak_effort", "min_clearance", "stiffness")
#: Constraints a spec may name: the `upu5dof workspace` option each one is.
CONSTRAINTS = {"min_leg_distance": "--min-leg-distance", "angle_limit": "--angle-limit", "clearance": "--clearance"}
METHODS = ("nsga2", "grid")
KEYS = ("variables", "objectives", "constraints", "method", "grid", "population", "generations", "seed",
        "resolution", "task")
DEFAULTS = {"constraints": {}, "method": "nsga2", "grid": 5, "population": 40, "generations": 10, "seed": 1,
            "resolution": [0.04, 0.02], "task": None}
#: The default task: the demo trajectory's poses every TASK_STEP s over one period (100 s).
TASK_STEP, TASK_PERIOD = 0.5, 100.0
#: Largest number of designs a grid may have.
MAX_GRID_DESIGNS = 1_000_000


class SpecError(Upu5dofError):
    """SPEC.yaml is not YAML, or not a valid design spec (the message says what and where)."""


def float_parameters() -> Tuple[str, ...]:
    """The parameters a spec may vary: those of the table whose value is one float."""
    return tuple(name for name, p in SPEC_BY_NAME.items()
                 if isinstance(p.default, float) and not isinstance(p.default, bool))


@dataclass(frozen=True)
class DesignSpec:
    """A validated spec; the task's poses (N, 5) and load (6,) are arrays read from its file (or the demo's)."""

    variables: Tuple[Tuple[str, float, float], ...]      # (parameter, min, max)
    objectives: Tuple[Tuple[str, str], ...]              # (objective, "max" | "min")
    constraints: Tuple[Tuple[str, float], ...]           # (constraint, threshold)
    method: str
    grid: int
    population: int
    generations: int
    seed: int
    resolution: Tuple[float, ...]
    task: Optional[str]                                  # as written in the spec (None: the demo trajectory)
    task_poses: np.ndarray
    task_wrench: np.ndarray

    @property
    def names(self) -> Tuple[str, ...]:
        return tuple(v[0] for v in self.variables)

    @property
    def objective_names(self) -> Tuple[str, ...]:
        return tuple(o[0] for o in self.objectives)

    @property
    def constraint_names(self) -> Tuple[str, ...]:
        return tuple(c[0] for c in self.constraints)

    def columns(self) -> Tuple[str, ...]:
        """The columns of designs.csv and pareto.csv."""
        return ("id", *self.names, *self.objective_names, *self.constraint_names, "status", "reason", "seconds")

    def record(self) -> Dict[str, Any]:
        """Everything that decides the results, JSON-able (stored as DIR/spec.json; --resume compares it)."""
        return {"variables": {n: [lo, hi] for n, lo, hi in self.variables},
                "objectives": dict(self.objectives), "constraints": dict(self.constraints),
                "method": self.method, "grid": self.grid, "population": self.population,
                "generations": self.generations, "seed": self.seed, "resolution": list(self.resolution),
                "task": self.task, "task_poses": self.task_poses.tolist(), "task_wrench": self.task_wrench.tolist()}


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise SpecError(f"{what} must be a finite number, got {value!r}")
    return float(value)


def _integer(value: Any, what: str, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise SpecError(f"{what} must be an integer >= {low}, got {value!r}")
    return int(value)


def _mapping(value: Any, what: str) -> Mapping:
    if not isinstance(value, Mapping):
        raise SpecError(f"{what} must be a mapping, got {value!r}")
    return value


def _variables(value: Any) -> Tuple[Tuple[str, float, float], ...]:
    allowed = float_parameters()
    out = []
    for name, bounds in _mapping(value, "variables").items():
        if name not in allowed:
            raise SpecError(f"unknown variable {name!r}: a variable is a float parameter of the table, one of "
                            f"{', '.join(allowed)}")
        if not isinstance(bounds, (list, tuple)) or len(bounds) != 2:
            raise SpecError(f"variable {name} must be [min, max], got {bounds!r}")
        lo, hi = (_number(b, f"variable {name}: bound") for b in bounds)
        if not lo < hi:
            raise SpecError(f"variable {name}: min {lo:g} must be below max {hi:g}")
        p = SPEC_BY_NAME[name]
        if p.low is not None and not (p.low <= lo and hi <= p.high):
            raise SpecError(f"variable {name}: [{lo:g}, {hi:g}] leaves the parameter's range [{p.low:g}, "
                            f"{p.high:g}]")
        out.append((str(name), lo, hi))
    if not out:
        raise SpecError("variables: name at least one parameter with its [min, max]")
    return tuple(out)


def _known_items(value: Any, what: str, known) -> Iterator[Tuple[Any, Any]]:
    """The (name, value) pairs of the mapping `value` (the spec's `what`s), each name checked to be in `known`."""
    for name, item in _mapping(value, what + "s").items():
        if name not in known:
            raise SpecError(f"unknown {what} {name!r}: one of {', '.join(known)}")
        yield name, item


def _objectives(value: Any) -> Tuple[Tuple[str, str], ...]:
    out = []
    for name, sense in _known_items(value, "objective", OBJECTIVES):
        if sense not in ("max", "min"):
            raise SpecError(f"objective {name} must be max or min, got {sense!r}")
        out.append((str(name), str(sense)))
    return tuple(out)


def _constraints(value: Any) -> Tuple[Tuple[str, float], ...]:
    out = []
    for name, threshold in _known_items(value, "constraint", CONSTRAINTS):
        x = _number(threshold, f"constraint {name}")
        if name == "min_leg_distance" and not x > 0.0:
            raise SpecError(f"constraint min_leg_distance must be > 0 m, got {x:g}")
        if name == "angle_limit" and not 0.0 < x <= math.pi / 2:
            raise SpecError(f"constraint angle_limit must be in (0, pi/2] rad, got {x:g}")
        if name == "clearance" and not x >= 0.0:
            raise SpecError(f"constraint clearance must be >= 0 m (a negative one would accept interpenetration), "
                            f"got {x:g}")
        out.append((str(name), x))
    return tuple(out)


def _resolution(value: Any) -> Tuple[float, ...]:
    steps = value if isinstance(value, (list, tuple)) else [value]
    out = tuple(_number(h, "resolution") for h in steps)
    if not out or not all(0.0 < h <= 1.0 for h in out) or any(b >= a for a, b in zip(out, out[1:])):
        raise SpecError(f"resolution must be grid steps in (0, 1] m, coarse to fine (decreasing), got {value!r}")
    return out


def _task(value: Any, folder: Path) -> Tuple[Optional[str], np.ndarray, np.ndarray]:
    if value is None:
        q, _, _ = demo_trajectory(np.arange(0.0, TASK_PERIOD, TASK_STEP))
        return None, np.ascontiguousarray(q), PAPER_WRENCH.copy()
    if not isinstance(value, str) or not value:
        raise SpecError(f"task must be the path of a waypoints file, got {value!r}")
    path = Path(value) if Path(value).is_absolute() else folder / value
    try:
        data = read_yaml_file(path, SpecError, keys=("waypoints", "wrench"), required=("waypoints",))
        waypoints, wrench = data["waypoints"], data.get("wrench")      # the `upu5dof plan` format
    except OSError as exc:
        raise SpecError(f"task: cannot read {path}: {exc.strerror or exc}") from None
    except Upu5dofError as exc:
        raise SpecError(f"task: {exc}") from None
    try:
        q = np.array(waypoints, dtype=float)
        w = PAPER_WRENCH.copy() if wrench is None else np.array(wrench, dtype=float)
    except (TypeError, ValueError):
        raise SpecError(f"task {path}: waypoints and wrench must be numbers") from None
    if q.ndim != 2 or q.shape[1] != 5 or len(q) < 1 or not np.all(np.isfinite(q)):
        raise SpecError(f"task {path}: waypoints must be finite [alpha, beta, lambda, Yo, Zo] rows")
    if w.shape != (6,) or not np.all(np.isfinite(w)):
        raise SpecError(f"task {path}: wrench must be 6 finite numbers [Fx, Fy, Fz, Tx, Ty, Tz]")
    return value, np.ascontiguousarray(q), w


def parse_spec(data: Any, folder: Path = Path(".")) -> DesignSpec:
    """A DesignSpec from the loaded YAML (SpecError when invalid); a relative task path is taken from `folder`."""
    if not isinstance(data, Mapping):
        raise SpecError("a design spec must be a mapping with variables and objectives")
    unknown = sorted(str(k) for k in set(data) - set(KEYS))
    if unknown:
        raise SpecError(f"unknown key(s) {', '.join(unknown)} (known: {', '.join(KEYS)})")
    for key in ("variables", "objectives"):
        if key not in data:
            raise SpecError(f"missing {key!r}")
    v = {**DEFAULTS, **data}
    method = v["method"]
    if method not in METHODS:
        raise SpecError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    objectives = _objectives(v["objectives"])
    if method == "nsga2" and not objectives:
        raise SpecError("method nsga2 needs at least one objective")
    variables = _variables(v["variables"])
    grid = _integer(v["grid"], "grid", 2)
    if method == "grid" and grid ** len(variables) > MAX_GRID_DESIGNS:
        raise SpecError(f"grid {grid} over {len(variables)} variables is {grid ** len(variables)} designs, more "
                        f"than {MAX_GRID_DESIGNS}")
    task, poses, wrench = _task(v["task"], folder)
    return DesignSpec(variables=variables, objectives=objectives, constraints=_constraints(v["constraints"]),
                      method=method, grid=grid, population=_integer(v["population"], "population", 2),
                      generations=_integer(v["generations"], "generations", 1), seed=_integer(v["seed"], "seed", 0),
                      resolution=_resolution(v["resolution"]), task=task, task_poses=poses, task_wrench=wrench)


def read_spec(path: str | Path) -> DesignSpec:
    """The DesignSpec of a SPEC.yaml (SpecError when it is not YAML or not valid; OSError when unreadable)."""
    path = Path(path)
    data = read_yaml_file(path, SpecError)
    try:
        return parse_spec(data, path.parent)
    except SpecError as exc:
        raise SpecError(f"{path}: {exc}") from None
