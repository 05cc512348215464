"""What the closed-loop demos on upu5dof_sim share (demo_plan: planned paths through the inverse node; demo_machine:
a CAM program sent straight to the simulator): header stamps as seconds, the simulator's stops and refusals from
/diagnostics, the report of the drives' peak efforts against their limits, the check of where the simulator starts
a plan, and the graph check that a trajectory's sender and the simulator see each other before one is sent."""
from __future__ import annotations

from typing import Optional, Sequence

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from numpy.typing import NDArray

#: A plan's first point and the simulator's first joint state at its start differ by more than this (m, rad): the
#: demo says so (the machine was not where the plan starts: its tracking figures then measure that jump).
START_WARN = 1e-3
#: The node name of the simulator (nodes/sim/node.py), as the ROS graph shows it.
SIM_NODE = "upu5dof_sim"
#: The simulator's trajectory input (the joint_trajectory_controller's topic).
TRAJECTORY_TOPIC = "controller/joint_trajectory"


def stamp(t: float) -> Time:
    """A header stamp of t seconds."""
    sec, nsec = divmod(int(round(t * 1e9)), 1_000_000_000)
    return Time(sec=sec, nanosec=nsec)


def sim_flags(msg: DiagnosticArray) -> set:
    """The simulator's statuses in a /diagnostics message that report a stop (a hard stop, the simulation stopped)
    or a refused input."""
    return {s.message for s in msg.status
            if SIM_NODE in s.name and (" stop" in s.message or "stopped" in s.message or "rejected" in s.message)}


def effort_report(peak: NDArray[np.float64], limit: NDArray[np.float64], names: Sequence[str],
                  planned: Optional[NDArray[np.float64]] = None) -> str:
    """'peak effort [..] N, N m = [..%] of the limits (planned [..%]); no drive saturated' (or which did)."""
    use = np.asarray(peak) / limit
    saturated = [n for n, u in zip(names, use) if u >= 1.0 - 1e-9]
    text = (f"peak effort [{' '.join(f'{x:.0f}' for x in peak)}] N, N m = "
            f"[{' '.join(f'{100 * u:.0f}%' for u in use)}] of the limits")
    if planned is not None:
        text += f" (planned [{' '.join(f'{100 * u:.0f}%' for u in np.asarray(planned) / limit)}])"
    return text + f"; {'saturated: ' + ', '.join(saturated) if saturated else 'no drive saturated'}"


def start_offset(measured: NDArray[np.float64], planned: NDArray[np.float64], names: Sequence[str]
                 ) -> Optional[str]:
    """None when the simulator's first joint state at a plan's start is within START_WARN of the plan's first
    point (m, rad), else what differs: 'r1 +12.345 mm, alpha -0.100 mrad' (measured - planned)."""
    d = np.asarray(measured, dtype=float) - np.asarray(planned, dtype=float)
    if not np.all(np.isfinite(d)):
        return "not finite"
    if np.max(np.abs(d)) <= START_WARN:
        return None
    return ", ".join(f"{n} {1e3 * x:+.3f} {'mm' if k < 3 else 'mrad'}" for k, (n, x) in enumerate(zip(names, d))
                     if abs(x) > START_WARN)


def sim_listens(node, publisher_node: Optional[str] = None) -> bool:
    """True when the ROS graph as `node` sees it has the simulator subscribed to TRAJECTORY_TOPIC and, if given,
    `publisher_node` publishing on it. (A sample published before the two match is lost; `node`'s view of the
    graph is not the publisher's, so this narrows the window: the demos also check that the plan is executed.)"""
    topic = node.resolve_topic_name(TRAJECTORY_TOPIC)
    if SIM_NODE not in {i.node_name for i in node.get_subscriptions_info_by_topic(topic)}:
        return False
    return publisher_node is None or publisher_node in {i.node_name for i in node.get_publishers_info_by_topic(topic)}
