"""A whole sweep: the output directory (refusals, resume), the cluster, the search, the files and the JSON summary.

DIR holds spec.json (what decides the results: the spec, the task's poses and the --config parameters; --resume
refuses a different one), designs.csv (streamed), prototype.csv (the paper's prototype evaluated like a design),
pareto.csv and pareto.png (written at the end).
"""
from __future__ import annotations

import hashlib
import json
import time
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional

from ..config import SPEC_BY_NAME
from ..core.errors import Upu5dofError
from .evaluate import EvaluationJob
from .pareto import non_dominated
from .results import ResultsFile, read_rows, write_rows
from .search import Design, design_id, grid_designs, nsga2, objective_matrix
from .spec import DesignSpec

PROTOTYPE_ID = "prototype"


class SweepError(Upu5dofError):
    """The output directory cannot be used (it exists without --resume, or holds another spec)."""


def spec_record(spec: DesignSpec, base: Mapping[str, Any]) -> Dict[str, Any]:
    return json.loads(json.dumps({"spec": spec.record(), "config": dict(base)}))


def check_directory(out: Path, record: Dict[str, Any], resume: bool) -> None:
    """Refuse an existing DIR without --resume, and --resume with another spec (SweepError, one line)."""
    if not resume:
        if out.exists():
            raise SweepError(f"{out} exists: add --resume to continue the sweep in it, or choose another --out")
        return
    path = out / "spec.json"
    try:
        stored = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SweepError(f"--resume: {path} not found (not the directory of a sweep)") from None
    except (OSError, ValueError) as exc:
        raise SweepError(f"--resume: {path} is not readable ({exc})") from None
    if stored != record:
        keys = sorted({f"spec.{k}" for k in set(record["spec"]) | set(stored.get("spec", {}))
                       if record["spec"].get(k) != stored.get("spec", {}).get(k)}
                      | ({"--config"} if record["config"] != stored.get("config") else set()))
        raise SweepError(f"--resume: the spec differs from the one in {path} ({', '.join(keys) or 'format'}); "
                         f"use another --out for a new sweep")


def prototype_values(spec: DesignSpec) -> Dict[str, float]:
    """The paper's prototype: every variable at the table's default (base_side 1.0, platform_side 0.6, limits)."""
    return {name: float(SPEC_BY_NAME[name].default) for name in spec.names}


class _Progress:
    def __init__(self, total: int, enabled: bool) -> None:
        self.bar = None
        self.failed = self.infeasible = 0
        if enabled:
            from tqdm import tqdm
            self.bar = tqdm(total=total, unit="design", dynamic_ncols=True, desc="designs", leave=True)

    def update(self, status: str) -> None:
        self.failed += status == "failed"
        self.infeasible += status == "infeasible"
        if self.bar is not None:
            self.bar.set_postfix(failed=self.failed, infeasible=self.infeasible, refresh=False)
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run_sweep(spec: DesignSpec, base: Mapping[str, Any], out: Path, resume: bool = False, scheduler: str = "local",
              workers: Optional[int] = None, progress: bool = False,
              on_row: Optional[Callable[[Dict], None]] = None, split: bool = True) -> Dict[str, Any]:
    """Run (or resume) a sweep into `out`; the JSON summary {designs, feasible, pareto, seconds, workers}. With
    `split` (the default) each design is a head and its workspace as one task or, as sweep.schedule decides, as slab
    tasks (sweep.split), else one task (evaluate_design)."""
    from .runner import Evaluations, session
    t0 = time.perf_counter()
    out = Path(out)
    record = spec_record(spec, base)
    check_directory(out, record, resume)
    columns = spec.columns()
    designs_csv, proto_csv = out / "designs.csv", out / "prototype.csv"
    cache: Dict[str, Dict] = {}
    if resume and designs_csv.is_file():
        cache = {r["id"]: r for r in read_rows(designs_csv, columns, repair=True)}
    proto = read_rows(proto_csv, columns)[0] if resume and proto_csv.is_file() else None
    token = hashlib.sha1(json.dumps(record).encode()).hexdigest()[:10]
    constraints = dict(spec.constraints)
    job = EvaluationJob(base=dict(base), objectives=spec.objective_names, constraints=constraints,
                        resolution=spec.resolution, task_poses=spec.task_poses, task_wrench=spec.task_wrench)
    total = len(grid_designs(spec)) if spec.method == "grid" else spec.population * spec.generations
    with session(scheduler, workers) as s:
        out.mkdir(parents=True, exist_ok=True)
        if not resume or not (out / "spec.json").is_file():
            (out / "spec.json").write_text(json.dumps(record, indent=1), encoding="utf-8")
        bar = _Progress(total, progress)
        order: List[str] = []
        values_of: Dict[str, Dict[str, float]] = {}
        with ResultsFile(designs_csv, columns, fresh=not designs_csv.is_file()) as results:
            def record_row(i: str, result: Dict) -> None:
                row = {"id": i, **values_of[i], **constraints, **result}
                cache[i] = row
                results.append(row)
                bar.update(row["status"])
                if on_row is not None:
                    on_row(row)
            ev = Evaluations(s.client, job, token, record_row, split=split)
            proto_result: Dict[str, Any] = {}
            if proto is None:                          # evaluated beside the sweep's designs
                ev.add(PROTOTYPE_ID, {}, job=replace(job, base={}), on_done=lambda i, r: proto_result.update(r))

            def evaluate_batch(batch: List[Design]) -> List[Dict]:
                ids = [design_id(spec.names, d) for d in batch]
                todo = []
                for i, d in zip(ids, batch):
                    if i in values_of:
                        continue
                    values_of[i] = dict(zip(spec.names, d))
                    order.append(i)
                    if i in cache:
                        bar.update(cache[i]["status"])
                    else:
                        todo.append((i, values_of[i]))
                ev.run(todo)
                return [cache[i] for i in ids]
            try:
                if spec.method == "grid":
                    evaluate_batch(grid_designs(spec))
                else:
                    nsga2(spec, evaluate_batch)
                ev.finish()
                if proto is None:
                    proto = {"id": PROTOTYPE_ID, **prototype_values(spec), **constraints, **proto_result}
                    write_rows(proto_csv, columns, [proto])
            finally:
                bar.close()
        n_workers = len(s.client.nthreads())
    rows = [cache[i] for i in order]
    feasible = [r for r in rows if r["status"] == "ok"]
    front = [r for r, keep in zip(feasible, non_dominated(objective_matrix(feasible, spec))) if keep]
    write_rows(out / "pareto.csv", columns, front)
    from .plots import pareto_figure
    pareto_figure(spec, feasible, front, proto, out / "pareto.png")
    return {"designs": len(rows), "feasible": len(feasible), "pareto": front,
            "seconds": time.perf_counter() - t0, "workers": n_workers}


__all__ = ["run_sweep", "SweepError", "PROTOTYPE_ID"]
