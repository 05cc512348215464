"""The designs a sweep evaluates: a grid, or NSGA-II (pymoo) asked and told one generation at a time.

A design is a tuple of variable values (in the spec's order); its id is a digest of the names and values, so it is
the same in every run of the same spec and seed (and a design that NSGA-II proposes twice is evaluated once).
Both searches hand a whole batch to `evaluate_batch` (the Dask runner) and get the rows back in the batch's order,
so what NSGA-II is told, and so what it proposes next, does not depend on which worker finished first.
"""
from __future__ import annotations

import hashlib
import itertools
import json
from typing import Callable, Dict, List, Sequence, Tuple

import numpy as np

from .spec import DesignSpec

Design = Tuple[float, ...]
#: The constraint value pymoo is given for a design that is infeasible or failed (0 = feasible).
VIOLATION = 1.0


def design_id(names: Sequence[str], values: Sequence[float]) -> str:
    """12 hex digits of SHA-1 over the names and the exact values (repr of each float)."""
    text = json.dumps([[str(n), float(v)] for n, v in zip(names, values)])
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def grid_designs(spec: DesignSpec) -> List[Design]:
    """Every combination of `grid` points per variable (linspace, endpoints included), the first variable slowest."""
    axes = [np.linspace(lo, hi, spec.grid) for _, lo, hi in spec.variables]
    return [tuple(float(x) for x in combo) for combo in itertools.product(*axes)]


def objective_matrix(rows: Sequence[Dict], spec: DesignSpec) -> np.ndarray:
    """(n, k) objectives as minimisation (a max objective negated); NaN where a row has no value."""
    F = np.full((len(rows), len(spec.objectives)), np.nan)
    for i, row in enumerate(rows):
        for j, (name, sense) in enumerate(spec.objectives):
            v = row.get(name)
            if v is not None:
                F[i, j] = -float(v) if sense == "max" else float(v)
    return F


def nsga2(spec: DesignSpec, evaluate_batch: Callable[[List[Design]], List[Dict]]) -> None:
    """Run NSGA-II for spec.generations generations of spec.population designs (seeded with spec.seed)."""
    from pymoo.config import Config
    Config.warnings["not_compiled"] = False
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.evaluator import Evaluator
    from pymoo.core.problem import Problem
    from pymoo.problems.static import StaticProblem
    lo = np.array([v[1] for v in spec.variables])
    hi = np.array([v[2] for v in spec.variables])
    problem = Problem(n_var=len(lo), n_obj=len(spec.objectives), n_ieq_constr=1, xl=lo, xu=hi)
    algorithm = NSGA2(pop_size=spec.population, seed=spec.seed)
    algorithm.setup(problem, termination=("n_gen", spec.generations), seed=spec.seed, verbose=False)
    while algorithm.has_next():
        pop = algorithm.ask()
        X = pop.get("X")
        rows = evaluate_batch([tuple(float(x) for x in xs) for xs in X])
        F = objective_matrix(rows, spec)
        ok = np.array([r["status"] == "ok" for r in rows])
        F[~ok] = 0.0                                   # not compared: pymoo ranks by the violation first
        G = np.where(ok, 0.0, VIOLATION)[:, None]
        Evaluator().eval(StaticProblem(problem, F=F, G=G), pop)
        algorithm.tell(infills=pop)
