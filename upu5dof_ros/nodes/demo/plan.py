"""upu5dof_demo_plan (`DEMO=plan bash scripts/demo.sh`, `upu5dof_launch --plan`): the simulated machine executes
time-optimal plans along the example path (trajectories.DEMO_PATH), forth and back, under a load within the drives'
limits. It sends target/path to the inverse node, which plans it and commands the simulator through
controller/joint_trajectory (its interpolation, as joint_trajectory_controller's); for each plan it prints the
planned duration, the drives' tracking error against the plan, and each drive's peak effort against its limit, with
any saturation, stop or refusal the simulator reports.

Before the first path, the ROS graph must show the simulator subscribed to controller/joint_trajectory and the
inverse node publishing there (the inverse node builds a plan's controller output only for a matched subscriber; a
rare failure of test_launch.py had the plan on actuator/command but the simulated machine never left its start: the
tracking error was the plan's whole excursion, 85/79/59 mm). A plan the simulator does not execute (the machine stays
at its start), or one that arrives after its start, is reported as such and not evaluated, and the machine is put at
the plan's end, where the inverse node starts the next path. The simulator's first joint state at a plan's start is
printed when it is more than 1 mm (1 mrad) off the plan's first point."""
from __future__ import annotations

import sys
from typing import Optional

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, WrenchStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from ...core.pose import q_to_position_quaternion
from ...core.solve import solve_inverse
from ...core.trajectories import DEMO_PATH, DEMO_PATH_WRENCH
from ..common import messages as m
from ..common import qos
from ..common import ros_params
from .sim import START_WARN, effort_report, sim_flags, sim_listens, stamp, start_offset
from .sim_start import SimStart
from ..common.runner import run_node

#: Simulated seconds between a path's send and its plan's start (its header stamp): time to plan it. The first
#: path also starts the planner's worker process (imports, compiled kernels): 20 s on a 2-core machine at a load of
#: 12 (the first plan came 9.7 s after a 10 s lead, and the simulator jumped to its end and stopped).
FIRST_LEAD_S, LEAD_S = 20.0, 1.5
#: Simulated seconds to let the machine settle after a plan that arrived late (the simulator jumped into it).
SETTLE_AFTER_LATE_S = 3.0
#: Simulated seconds after a plan's end before its report (the servo settles) and the next path.
SETTLE_S = 0.5
#: Period (s) of target/wrench: kept fresh for the inverse node's input_timeout.
WRENCH_PERIOD_S = 0.1
#: The node whose plans the simulator executes (nodes/inverse/node.py).
INVERSE_NODE = "upu5dof_inverse"
#: A plan counts as not executed when the machine moved less than this share of the plan's excursion.
NOT_EXECUTED_SHARE = 0.05


class PlanDemoNode(Node):
    node_name = "upu5dof_demo_plan"

    def __init__(self, **kwargs) -> None:
        super().__init__(self.node_name, **kwargs)
        self.settings = ros_params.declare(self)
        self.path_pub = self.create_publisher(Path, "target/path", qos.OUT)
        self.wrench_pub = self.create_publisher(WrenchStamped, "target/wrench", qos.OUT)
        self.create_subscription(JointTrajectory, "actuator/command", self._on_command, qos.PLAN_OUT)
        self.create_subscription(JointState, "joint_states", self._on_joint_states, qos.STREAM_IN)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, qos.OUT)
        self.limit = np.array(self.settings.actuator_limits.effort)
        # computed now, not at the first ticks (a first kernel call loads the compiled chain: seconds on a busy start)
        geom = self.settings.geometry
        self.start = SimStart(self, JointState(name=list(self.settings.joint_names),
                                               position=m.floats(solve_inverse(geom, DEMO_PATH[0]).actuators)))
        self.waypoints = [q_to_position_quaternion(geom, path) for path in (DEMO_PATH, DEMO_PATH[::-1])]
        self.started = False
        self.count = 0                      # paths sent
        self.executed = 0                   # plans received (the machine is at the end of the last one)
        self.plan: Optional[dict] = None    # the plan being executed: start, t, positions, errors, efforts
        self.waiting_since: Optional[float] = None
        self.sim_flags: set = set()
        self.create_timer(WRENCH_PERIOD_S, self._tick)
        print("demo: the simulated machine executes time-optimal plans along the example path (forth and back), load "
              f"F = {DEMO_PATH_WRENCH[:3].tolist()} N, T = {DEMO_PATH_WRENCH[3:].tolist()} N m; drive limits "
              f"{self.limit.tolist()} N, N m", flush=True)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _tick(self) -> None:
        now = self._now()
        if now == 0.0 or not self.start.poll(now):
            return                  # simulated time: start when /clock does and the machine is at the start
        w = WrenchStamped()
        w.header.frame_id = self.settings.base_frame
        m.fill_wrench(w.wrench, DEMO_PATH_WRENCH[:3], DEMO_PATH_WRENCH[3:])
        self.wrench_pub.publish(w)
        if not self.started:                             # the machine at rest at the path's start
            if self.path_pub.get_subscription_count() == 0 or not sim_listens(self, INVERSE_NODE):
                return                  # the inverse node's plan would reach no simulator (module docstring)
            self.started, self.next_send = True, now + 0.5
            return
        plan = self.plan
        if plan is not None and now >= plan["t"][-1] + SETTLE_S:
            self._report(plan)
            self.plan, self.next_send = None, now + (SETTLE_AFTER_LATE_S if plan["late"] > 0.0 else 0.0)
        if self.plan is None and self.waiting_since is None and now >= self.next_send:
            self._send_path(now)
        elif self.waiting_since is not None and now > self.waiting_since + 3 * FIRST_LEAD_S:
            print(f"path {self.count}: no plan within {3 * FIRST_LEAD_S:.0f} s (see the inverse node's "
                  "/diagnostics); sending the next", flush=True)
            self.waiting_since, self.next_send = None, now

    def _send_path(self, now: float) -> None:
        # forth from the path's start, back after a plan that went forth: a path that was never planned left the
        # machine where it was (sending the other direction then made the simulator jump to its start)
        start = now + (FIRST_LEAD_S if self.executed == 0 else LEAD_S)
        msg = Path()
        msg.header.frame_id = self.settings.base_frame
        msg.header.stamp = stamp(start)
        pos, quat = self.waypoints[self.executed % 2]
        for p, o in zip(pos, quat):
            ps = PoseStamped()
            ps.header = msg.header
            m.fill_pose(ps.pose, p, o)
            msg.poses.append(ps)
        self.path_pub.publish(msg)
        self.count += 1
        self.waiting_since, self.sim_flags = now, set()

    def _on_command(self, msg: JointTrajectory) -> None:
        if len(msg.points) < 2 or self.waiting_since is None:
            return                                       # a streamed set-point, or not ours
        start = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        t = start + np.array([p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points])
        late = self._now() - start
        self.plan = {"start": start, "t": t, "x": np.array([p.positions for p in msg.points]),
                     "planned_effort": np.abs(np.array([p.effort for p in msg.points])).max(axis=0),
                     "error": np.zeros(5), "effort": np.zeros(5), "late": late, "x0": None, "moved": 0.0}
        self.waiting_since = None
        self.executed += 1

    def _on_joint_states(self, msg: JointState) -> None:
        self.start.observe(msg)
        plan = self.plan
        if plan is None or len(msg.position) != 5:
            return
        t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        if t < plan["start"]:
            return
        x = np.asarray(msg.position)
        ref = np.array([np.interp(t, np.r_[plan["start"], plan["t"]],
                                  np.r_[plan["x"][0, j] if plan["x0"] is None else plan["x0"][j], plan["x"][:, j]])
                        for j in range(5)])
        if plan["x0"] is None:
            plan["x0"] = x
            off = start_offset(x, plan["x"][0], self.settings.joint_names)
            if off is not None and plan["late"] <= 0.0:
                print(f"path {self.count}: the simulator's first joint state at the plan's start (t = {t:.3f} s) is "
                      f"more than {1e3 * START_WARN:g} mm (mrad) off the plan's first point: {off}", flush=True)
        plan["moved"] = max(plan["moved"], float(np.max(np.abs(x - plan["x0"]))))
        plan["error"] = np.maximum(plan["error"], np.abs(x - ref))
        if len(msg.effort) == 5:
            plan["effort"] = np.maximum(plan["effort"], np.abs(np.asarray(msg.effort)))

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        self.sim_flags |= sim_flags(msg)

    def _report(self, plan: dict) -> None:
        if plan["late"] > 0.0:
            # the simulator jumped into a plan that started before it arrived (the planner's first run on a fresh
            # install compiles its kernels; a busy machine plans slowly): its figures would say nothing about the plan
            print(f"path {self.count}: planned {plan['t'][-1] - plan['start']:.3f} s, but the plan arrived "
                  f"{plan['late']:.2f} s after its start (the planner's first run, or a busy machine?): not "
                  "evaluated; the machine is put at the plan's end", flush=True)
            self._put_at_end(plan)
            return
        excursion = float(np.max(np.abs(plan["x"] - (plan["x"][0] if plan["x0"] is None else plan["x0"]))))
        if plan["x0"] is None or plan["moved"] < NOT_EXECUTED_SHARE * excursion:
            # the plan reached actuator/command but not the simulator (or was refused or replaced there): its
            # figures would be the plan's excursion. The inverse node goes on from the plan's end: put the machine
            # there, so that the next path starts where it is.
            print(f"path {self.count}: planned {plan['t'][-1] - plan['start']:.3f} s, but the simulator did not "
                  f"execute it (the machine moved {1e3 * plan['moved']:.3f} of the plan's {1e3 * excursion:.1f} mm, "
                  f"mrad; {'; '.join(sorted(self.sim_flags)) or 'no refusal reported'}): not evaluated; the machine "
                  "is put at the plan's end", flush=True)
            self._put_at_end(plan)
            return
        names = self.settings.joint_names
        err = plan["error"]
        when = f"arrived {-plan['late']:.2f} s before its start"
        print(f"path {self.count}: planned {plan['t'][-1] - plan['start']:.3f} s ({len(plan['t'])} points, "
              f"{when}); tracking max |dr| "
              f"[{' '.join(f'{1e3 * e:.3f}' for e in err[:3])}] mm  |dalpha| {1e3 * err[3]:.3f} |dlambda| "
              f"{1e3 * err[4]:.3f} mrad; {effort_report(plan['effort'], self.limit, names, plan['planned_effort'])}; "
              f"{'; '.join(sorted(self.sim_flags)) if self.sim_flags else 'no stop hit'}", flush=True)


    def _put_at_end(self, plan: dict) -> None:
        """sim/set_state at the plan's end, where the inverse node starts the next path: after a plan that the
        simulator jumped into (late) or did not execute. (It also ends a simulation that the jump stopped.)"""
        self.start.restart(JointState(name=list(self.settings.joint_names), position=m.floats(plan["x"][-1])))


def main(args=None) -> int:
    return run_node(PlanDemoNode, args)


if __name__ == "__main__":
    sys.exit(main())
