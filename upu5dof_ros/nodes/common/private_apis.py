"""The two private attributes the nodes read, each behind one function here and nowhere else (no public API gives
them). test/test_private_apis.py checks each on the versions the package pins (requirements.txt), and fails with
what to check when those versions change.

- `parameter_overrides(node)`: rclpy's `Node._parameter_overrides`, the values that --params-file and -p gave the
  node, read before the parameters are declared (rclpy 7.1 has no public getter; rclcpp has
  get_parameter_overrides()). Only read: a value that must be converted (an integer for a double) is declared with
  ignore_override=True and the converted value.
- `worker_processes(pool)`: `concurrent.futures.ProcessPoolExecutor._processes`, the pool's worker processes, to
  lower their priority and to end them (Python 3.14 adds terminate_workers() and kill_workers(); 3.10-3.13 have
  neither).

rclpy's RCLError is not needed: it is a RuntimeError, and the nodes catch that (nodes/common/runner.py, and
recording/recorder.py)."""
from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from multiprocessing.process import BaseProcess
from typing import Dict, List

from rclpy.node import Node
from rclpy.parameter import Parameter


def parameter_overrides(node: Node) -> Dict[str, Parameter]:
    """A copy of the parameter values given to `node` at start-up (--params-file, -p, parameter_overrides), by
    name: what declare_parameter would take instead of the default."""
    return dict(getattr(node, "_parameter_overrides", {}))


def worker_processes(pool: ProcessPoolExecutor) -> List[BaseProcess]:
    """The worker processes `pool` has started so far (none before its first submit, or after shutdown)."""
    return list((getattr(pool, "_processes", None) or {}).values())


__all__ = ["parameter_overrides", "worker_processes"]
