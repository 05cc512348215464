"""`upu5dof design SPEC.yaml`: a sweep over the machine's dimensions on Dask, with its Pareto front (docs/design.md).

The designs vary parameters of the table over the --config file's values; results stream to DIR/designs.csv
(DIR = --out, default design_out/), the non-dominated feasible designs go to DIR/pareto.csv, DIR/pareto.png and the
JSON `{"designs", "feasible", "pareto", "seconds", "workers"}`.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .config import Settings

DEFAULT_OUT = "design_out"


def add_design_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    p = sub.add_parser("design", help="design sweep (grid or NSGA-II) on Dask: Pareto front of workspace, "
                       "conditioning and actuator forces")
    p.add_argument("spec", metavar="SPEC.yaml", help="variables, objectives, constraints, method (docs/design.md)")
    p.add_argument("--scheduler", default="local", metavar="local|ADDRESS",
                   help="'local' (default): a LocalCluster on this machine; or a running dask scheduler's address, "
                   "e.g. tcp://10.0.0.5:8786")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local: N worker processes sharing the cores, numba threads = cores / N (default: one per "
                   "core); with an address: wait until N workers are connected (default 1)")
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                   help=f"output folder, refused when it exists unless --resume (default {DEFAULT_OUT}/)")
    p.add_argument("--resume", action="store_true", help="continue the sweep in DIR (the same spec): finished "
                   "designs are kept, the rest evaluated")
    return p


def read_base_values(config) -> dict:
    """The --config file's parameters (flat names), as the workers get them; {} for the built-in defaults."""
    from .config import read_parameter_file
    return {} if config is None else read_parameter_file(config, ("upu5dof_inverse", "upu5dof_forward"))


def design_command(args: argparse.Namespace, settings: Settings) -> dict:
    """The JSON-able result of `upu5dof design` (settings: the validated --config, already loaded by main)."""
    from .sweep.driver import run_sweep
    from .sweep.spec import read_spec
    spec = read_spec(args.spec)
    return run_sweep(spec, read_base_values(args.config), Path(args.out), resume=args.resume,
                     scheduler=args.scheduler, workers=args.workers,
                     progress=sys.stderr.isatty() and not args.json)


def print_design_table(report: dict, out: str) -> None:
    """The Pareto designs (variables and objectives), then the counts and the files written."""
    front = report["pareto"]
    if front:
        skip = {"id", "status", "reason", "seconds"}
        cols = [c for c in front[0] if c not in skip]
        print(f"{'id':>12} " + " ".join(f"{c:>22}" for c in cols))
        for r in front:
            print(f"{r['id']:>12} " + " ".join(f"{'' if r[c] is None else format(r[c], '.6g'):>22}" for c in cols))
    print(f"designs: {report['designs']}, feasible: {report['feasible']}, Pareto: {len(front)}; "
          f"{report['workers']} worker(s), {report['seconds']:.1f} s")
    for name in ("designs.csv", "pareto.csv", "pareto.png"):
        print("wrote", Path(out) / name)
