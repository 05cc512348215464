"""Process entry for the nodes: init, spin with the events executor in a spin_once loop, clean shutdown.

Measured here (shared notes): the EventsExecutor driven by spin_once() has the lowest latency and CPU;
its spin() busy-waits and ignores signals, and the MultiThreadedExecutor loses messages.
"""
from __future__ import annotations

import gc
import signal
import threading
from typing import Callable, Optional, Sequence

import rclpy
import rclpy.logging
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ...core.errors import Upu5dofError


def make_executor():
    try:
        from rclpy.experimental import EventsExecutor
        return EventsExecutor()
    except ImportError:  # older rclpy without the events executor
        return rclpy.executors.SingleThreadedExecutor()


def spin(node: Node, stop: threading.Event) -> None:
    """Spin until `stop` is set or the context shuts down (each spin_once returns within 0.1 s)."""
    executor = make_executor()
    executor.add_node(node)
    try:
        while rclpy.ok() and not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
    finally:
        executor.shutdown()


def _startup_error(name: str, reason: str) -> int:
    """One line through the ROS logger (stderr), exit code 2: an invalid configuration at start-up."""
    rclpy.logging.get_logger(name).error(f"invalid configuration: {reason}")
    return 2


def run_node(factory: Callable[[], Node], argv: Optional[Sequence[str]] = None) -> int:
    """main() of a node: 0 on a clean stop (Ctrl-C, SIGTERM, shutdown), 2 on an invalid configuration.

    SIGINT and SIGTERM only set a flag, so a callback in progress finishes before the node is destroyed
    (rclpy's own handlers would shut the context down under it, or raise KeyboardInterrupt inside it). Every
    invalid start-up (a parameter file that does not parse, a value out of range or of the wrong type, values that
    are invalid together) ends with one ERROR line and exit code 2, never a traceback.
    """
    name = getattr(factory, "node_name", getattr(factory, "__name__", "upu5dof"))
    try:
        rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as exc:        # rclpy's RCLError, UnknownROSArgsError: RuntimeErrors (not exported by name)
        return _startup_error(name, str(exc).split(", at ")[0])
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    node = None
    code = 0
    try:
        node = factory()
        gc.collect()
        gc.freeze()          # the node's long-lived objects leave the collector's scans (less work per message)
        spin(node, stop)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (Upu5dofError, ParameterException) as exc:
        code = _startup_error(name, str(exc))
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
