"""upu5dof_demo_machine (`upu5dof_launch --machine PROGRAM`, `DEMO=machining bash scripts/demo.sh`): the
simulated machine runs a CAM program. The program (an APT CL or CSV file, or the name of a shipped one: docs/programs/,
installed under share/upu5dof_ros/programs/) is planned by the core as `upu5dof machine` plans it
(core.machining.plan.plan_program: the tolerance, the feed and every drive limit, with the clearance check) and sent
to the simulator as one joint_trajectory_controller trajectory on controller/joint_trajectory (positions,
velocities, accelerations and the planned efforts as feed-forward). When it has run, the demo prints the cycle time,
the executed contour error (the tip of each of the simulator's joint states through the tool FK, against the
programmed polyline: max and RMS) and each drive's peak effort against its limit, and exits (0: run and measured).

The sequence, in simulated time: sim/set_state puts the machine at the program's start and, at once, a one-point
trajectory holds it there with the plan's first efforts as feed-forward. The simulator holds a set_state with its
servo alone, which sags under gravity (~30 um on the legs, ~0.1 mrad on lambda here) and, even for a few
milliseconds, rings the machine's slow, lightly damped tilt mode (a time constant of ~2 s): near the singular slice,
where both shipped parts sit, the tip moves ~22 um per urad of lambda, so the program is sent (to start lead_s()
later) only once the tip has stayed within SETTLED_TIP of the program's first point for SETTLE_WINDOW_S (0.5-0.8 s
after the set_state on the shipped programs; with the hold sent 0.1-0.2 s after it, the free-form pass rang at 35 urad
and came out at 513 um). nodes/sim_start.SimStart is not used: its re-sends of sim/set_state would drop the hold.
"""
from __future__ import annotations

import dataclasses
import inspect
import sys
from typing import List, Optional

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from numpy.typing import NDArray
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from ...config import DYNAMICS_EXAMPLE_NAME, Settings, default_params_file, load_settings
from ...core.clearance import check_for
from ...core.errors import Upu5dofError
from ...core.machining.plan import MachiningPlan, plan_program
from ...core.machining.program import Program, ProgramError
from ...core.tool_kinematics import tool_forward
from ..common import messages as m
from ..common import qos
from ..common import ros_params
from ..common.cdr import JointTrajectoryWriter
from .programs import DEFAULT_PROGRAM, read_named_program
from .sim import TRAJECTORY_TOPIC, effort_report, sim_flags, start_offset
from ..common.runner import run_node

#: The trajectory's points per second: every k-th of the plan's samples (plan.rate), and the last. The simulator
#: interpolates quintic splines between them (JTC's) and the feed-forward efforts linearly; measured on the free-form
#: pass (the simulator without ROS): 1 kHz and 500 Hz execute within 9.95 and 9.94 um of the program, 100 Hz 19 um
#: (the efforts' interpolation leaves 1.4 urad on lambda), so 500 Hz: half the message of every sample.
TRAJECTORY_RATE = 500.0
#: Simulated seconds of the move to the start with feed-forward (the one-point trajectory's time_from_start).
HOLD_S = 0.5
#: The machine is settled at the start when its tip has stayed within SETTLED_TIP (m) of the program's first point
#: for SETTLE_WINDOW_S (two periods of the slow mode and more); after SETTLE_TIMEOUT_S the program is sent anyway,
#: with a note. A tip still farther than LOST (m) 1 s after the hold's end: the set_state or the hold was lost (or
#: they arrived in the wrong order): both are sent again.
SETTLED_TIP, SETTLE_WINDOW_S, SETTLE_TIMEOUT_S, LOST = 5e-7, 0.5, 40.0, 1e-3
#: Simulated seconds the demo waits for the forward node's ~/reset once the machine is at the start (after them: no
#: forward node runs).
FORWARD_WAIT_S = 10.0
#: Simulated seconds after the program's end before the report (the servo settles; overshoot is still measured).
SETTLE_S = 0.5
#: Pairs (point, segment) per block of distance_to_polyline (bounds its memory).
BLOCK = 400_000


class ProgramRefused(Exception):
    """The program cannot be read or run (not an Upu5dofError: runner.run_node would call it a configuration)."""


def distance_to_polyline(points: NDArray[np.float64], vertices: NDArray[np.float64]) -> NDArray[np.float64]:
    """The distance (n,) of each point (n, 3) to the polyline through vertices (m, 3): the nearest point of the
    nearest segment (a segment of zero length: its point)."""
    P, V = np.asarray(points, dtype=float), np.asarray(vertices, dtype=float)
    a, d = V[:-1], np.diff(V, axis=0)
    den = np.sum(d * d, axis=1)
    out = np.empty(len(P))
    step = max(1, BLOCK // max(len(a), 1))
    for i in range(0, len(P), step):
        p = P[i:i + step, None, :] - a
        u = np.clip(np.sum(p * d, axis=2) / np.where(den > 0.0, den, 1.0), 0.0, 1.0) * (den > 0.0)
        out[i:i + step] = np.min(np.linalg.norm(p - u[..., None] * d, axis=2), axis=1)
    return out


def plan_machining(settings: Settings, program: Program) -> MachiningPlan:
    """The plan of `upu5dof machine PROGRAM` with this configuration (cli_machine.machine_command's call, defaults
    for the tolerances, no process load)."""
    return plan_program(settings.geometry, settings.limits, settings.actuator_limits, settings.mass,
                        settings.bodies.tool, settings.bodies.workpiece, program, settings.plan_rate,
                        clearance=check_for(settings))


def lead_s(points: int) -> float:
    """Simulated seconds between sending a trajectory of `points` points and its start: time to deliver and read it."""
    return 1.0 + 1e-4 * points


class MachineDemoNode(Node):
    node_name = "upu5dof_demo_machine"
    #: main()'s exit code after a clean stop: 1 when the program was not executed or not measured.
    outcome = 0

    def __init__(self, **kwargs) -> None:
        super().__init__(self.node_name, **kwargs)
        name = self.declare_parameter("program", DEFAULT_PROGRAM, ParameterDescriptor(
            description="the CAM program: an APT CL or CSV file, or a shipped program's name", read_only=True)).value
        settings = ros_params.declare(self)
        if settings.mass.is_static:                  # the simulator then runs the example model: plan with it
            path = default_params_file(DYNAMICS_EXAMPLE_NAME)
            self.get_logger().warning(f"no mass model configured (dynamics.*): planning with the EXAMPLE model of "
                                      f"{path}, as the simulator simulates it")
            settings = dataclasses.replace(settings, mass=load_settings(path).mass)
        self.settings = settings
        try:
            self.program = read_named_program(name)
            self.plan = plan_machining(settings, self.program)
        except ProgramError as exc:
            raise ProgramRefused(f"cannot run the program: {exc}") from None
        smp = self.plan.samples
        self.limit = np.array(settings.actuator_limits.effort)
        self.traj_pub = self.create_publisher(JointTrajectory, TRAJECTORY_TOPIC, qos.PLAN_OUT)
        self.set_state_pub = self.create_publisher(JointState, "sim/set_state", qos.OUT)
        self.start_state = JointState(name=list(settings.joint_names), position=m.floats(smp.actuators[0]))
        self.create_subscription(JointState, "joint_states", self._on_joint_states, qos.STREAM_IN)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, qos.OUT)
        # sim/set_state moves the machine far from home, where the forward node tracks it from: its ~/reset makes it
        # take the mode nearest home again (else it refuses the jump)
        self.forward_reset = self.create_client(Trigger, "upu5dof_forward/reset")
        self.phase, self.due, self.held_at = "start", 0.0, 0.0    # start -> hold -> run -> done
        self.t0: Optional[float] = None              # the program's start (its trajectory's stamp)
        self.start_tip: Optional[float] = None       # hold: the latest tip's distance from the program's start (m)
        self.unsettled = (-np.inf, np.inf)           # hold: the stamp of the latest joint state off the start, and now
        self.states: List[tuple] = []                # (t, x, v, effort) from the program's start
        self.flags: set = set()
        self.waiting_logged = False
        self.step = max(1, int(round(self.plan.rate / TRAJECTORY_RATE)))
        self.create_timer(0.1, self._tick)
        print(f"demo: the simulated machine runs {self.program.source}: {len(self.program)} points, "
              f"{self.program.length * 1e3:.1f} mm, planned {self.plan.duration:.3f} s (contour error "
              f"{np.max(smp.contour_error) * 1e6:.2f} um, tolerance {tolerance() * 1e6:g} um) in "
              f"{self.plan.solve_time_s:.1f} s; drive limits {self.limit.tolist()} N, N m", flush=True)

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _writer(self, stamp: float, n: int) -> JointTrajectoryWriter:
        sec, nsec = divmod(int(round(stamp * 1e9)), 1_000_000_000)
        return JointTrajectoryWriter((sec, nsec), self.settings.base_frame, self.settings.joint_names, n,
                                     JointTrajectoryWriter.FIELDS)

    def _tick(self) -> None:
        now = self._now()
        if now == 0.0 or self.phase == "done":
            return                  # simulated time: start when /clock does
        if self.phase == "start":
            if self.set_state_pub.get_subscription_count() == 0 or self.traj_pub.get_subscription_count() == 0:
                if not self.waiting_logged:
                    self.waiting_logged = True
                    print(f"demo: waiting for the simulator's sim/set_state and {TRAJECTORY_TOPIC}", flush=True)
                return
            self._put_at_start(now)
        elif self.phase == "hold":
            self._settle(now)
        elif self.phase == "run" and now >= self.t0 + self.plan.duration + SETTLE_S:
            self.phase = "done"
            type(self).outcome = self._report()
            rclpy.try_shutdown()                    # the demo is over: runner.run_node returns

    def _put_at_start(self, now: float) -> None:
        """sim/set_state at the program's start and, right after it, the hold there with feed-forward."""
        smp = self.plan.samples
        self.set_state_pub.publish(self.start_state)
        hold = self._writer(0.0, 1)                 # stamp 0: from now, from where the machine is
        hold.points((smp.actuators[:1], np.zeros((1, 5)), np.zeros((1, 5)), smp.effort[:1, :5]),
                    [(int(HOLD_S), int(round((HOLD_S % 1) * 1e9)))])
        self.traj_pub.publish(hold.bytes())
        self.phase, self.due, self.start_tip = "hold", now + HOLD_S, None
        self.held_at = self.held_at or now
        self.unsettled = (now, now)

    def _settle(self, now: float) -> None:
        """The hold: reset the forward node once the machine is at the start; send the program once it has settled
        there (or after SETTLE_TIMEOUT_S, with a note); put it there again if it is not there 1 s after the hold."""
        near = self.start_tip is not None and self.start_tip <= LOST
        if near and self.forward_reset is not None and (self.forward_reset.service_is_ready() or
                                                        now > self.held_at + FORWARD_WAIT_S):
            if self.forward_reset.service_is_ready():
                self.forward_reset.call_async(Trigger.Request())
            self.forward_reset = None
        last_bad, last = self.unsettled
        if now >= self.due and last - last_bad >= SETTLE_WINDOW_S:
            self._send(now)
        elif now >= self.held_at + SETTLE_TIMEOUT_S:
            off = "no joint state" if self.start_tip is None else f"{self.start_tip * 1e6:.3g} um"
            print(f"demo: the tip did not settle within {SETTLED_TIP * 1e6:g} um of the program's start in "
                  f"{SETTLE_TIMEOUT_S:g} s (off by {off}): sending the program anyway", flush=True)
            self._send(now)
        elif now >= self.due + 1.0 and not near:
            print("demo: the machine is not at the program's start: sim/set_state and the hold sent again", flush=True)
            self._put_at_start(now)

    def _send(self, now: float) -> None:
        smp = self.plan.samples
        keep = np.r_[np.arange(self.step, len(smp.t) - 1, self.step), len(smp.t) - 1]
        keep = keep[smp.t[keep] > 0.0]
        ns = np.round(smp.t[keep] * 1e9).astype(np.int64)
        self.t0 = now + lead_s(len(keep))
        out = self._writer(self.t0, len(keep))
        out.points((smp.actuators[keep], smp.velocity[keep], smp.acceleration[keep], smp.effort[keep, :5]),
                   [(int(x // 1_000_000_000), int(x % 1_000_000_000)) for x in ns])
        self.traj_pub.publish(out.bytes())
        self.phase, self.flags = "run", set()
        print(f"demo: program sent: {len(keep)} points ({self.plan.rate / self.step:g} Hz), starting at "
              f"t = {self.t0:.3f} s (simulated; {now - self.held_at:.1f} s after the machine was put at the start)",
              flush=True)

    def _on_joint_states(self, msg: JointState) -> None:
        if len(msg.position) != 5 or len(msg.velocity) != 5:
            return
        t = m.seconds(msg.header.stamp)
        x, v = np.asarray(msg.position), np.asarray(msg.velocity)
        if self.phase == "hold":
            self.start_tip = float(np.linalg.norm(self._tip(x, self.plan.samples.q[0]) - self.program.points[0]))
            self.unsettled = (self.unsettled[0] if self.start_tip <= SETTLED_TIP else t, t)
        if self.phase == "run" and self.t0 is not None and t >= self.t0:
            effort = np.asarray(msg.effort) if len(msg.effort) == 5 else np.full(5, np.nan)
            self.states.append((t, x, v, effort))

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        if self.phase == "run":
            self.flags |= sim_flags(msg)

    def _tip(self, x: NDArray[np.float64], near: NDArray[np.float64]) -> NDArray[np.float64]:
        """The tip (3,) in the part frame of the actuators x (5,): the tool FK's assembly mode nearest the pose
        `near` (NaN when the FK finds none)."""
        part = self.settings.bodies.workpiece
        try:
            modes = tool_forward(self.settings.geometry, self.settings.bodies.tool, x)
        except Upu5dofError:
            modes = []
        if not modes:
            return np.full(3, np.nan)
        tip = min(modes, key=lambda md: float(np.sum((md.q - near) ** 2))).tip
        return (tip - np.asarray(part.position)) @ np.asarray(part.rotation)

    def executed_tips(self, t: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
        """The tips (n, 3) in the part frame of the actuators x (n, 5) at times t: the mode nearest the planned pose
        at that time."""
        smp = self.plan.samples
        planned = np.column_stack([np.interp(t - self.t0, smp.t, smp.q[:, j]) for j in range(5)])
        return np.array([self._tip(x[k], planned[k]) for k in range(len(t))]).reshape(-1, 3)

    def _report(self) -> int:
        names, smp = self.settings.joint_names, self.plan.samples
        if not self.states:
            print("machining: no joint states from the simulator during the program: not measured", flush=True)
            return 1
        t, x, v, effort = (np.array(c) for c in zip(*self.states))
        first = start_offset(x[0], smp.actuators[0], names)
        if first is not None:
            print(f"machining: the simulator's first joint state at the program's start is off the plan's first "
                  f"point: {first}", flush=True)
        planned_move = float(np.max(np.abs(smp.actuators - smp.actuators[0])))
        if planned_move > 1e-4 and float(np.max(np.abs(x - x[0]))) < 0.05 * planned_move:
            print(f"machining: the simulator did not execute the program (it stayed at its start; "
                  f"{'; '.join(sorted(self.flags)) or 'no refusal reported'})", flush=True)
            return 1
        tips = self.executed_tips(t, x)
        err = distance_to_polyline(tips, self.program.points)
        during = t <= self.t0 + self.plan.duration
        arrived, planned_in = in_position(tips, self.program.points[-1]), in_position(smp.tool_position,
                                                                                       self.program.points[-1])
        if arrived is None or arrived == 0 or planned_in is None:
            cycle = "not measured (the tip did not stay at the last point)"
        else:                                   # it arrived after the joint state before: the resolution
            late = t[arrived] - self.t0 - smp.t[planned_in]
            cycle = (f"{self.plan.duration + late:.3f} s (-{1e3 * (t[arrived] - t[arrived - 1]):.0f} ms) (planned "
                     f"{self.plan.duration:.3f} s; the tip in position at the last point, within the tolerance for "
                     f"good, {1e3 * late:.0f} ms after the plan's tip")
        print(f"machining: cycle time {cycle}; joint states at {1.0 / np.median(np.diff(t)):.0f} Hz)", flush=True)
        ok = bool(np.all(np.isfinite(err)))
        worst = int(np.nanargmax(err)) if np.any(np.isfinite(err)) else 0
        s = np.interp(t[worst] - self.t0, smp.t, smp.s)              # where along the path, and its program line
        line = int(self.plan.path.lines(self.plan.path.piece_at(np.array([s])))[0])
        print(f"machining: executed contour error max {np.max(err) * 1e6:.2f} um, RMS "
              f"{np.sqrt(np.mean(err[during] ** 2)) * 1e6:.2f} um (tolerance {tolerance() * 1e6:g} um, planned max "
              f"{np.max(smp.contour_error) * 1e6:.2f} um) over {len(t)} joint states; the largest at "
              f"t = {t[worst] - self.t0:.3f} s (program line {line})"
              + ("" if ok else f"; the tool FK failed at {int(np.sum(~np.isfinite(err)))} of them"), flush=True)
        peak = np.max(np.abs(effort), axis=0)
        print(f"machining: {effort_report(peak, self.limit, names, np.max(np.abs(smp.effort[:, :5]), axis=0))}; "
              f"{'; '.join(sorted(self.flags)) if self.flags else 'no stop hit'}", flush=True)
        return 0 if ok and arrived else 1


def in_position(tips: NDArray[np.float64], end: NDArray[np.float64]) -> Optional[int]:
    """The index of the first tip (n, 3) from which on every tip is within the contour tolerance of `end` (a CNC's
    in-position check at the program's end; None if the last one is not)."""
    away = np.flatnonzero(~(np.linalg.norm(tips - end, axis=1) <= tolerance()))
    if len(away) and away[-1] == len(tips) - 1:
        return None
    return int(away[-1]) + 1 if len(away) else 0


def tolerance() -> float:
    """The contour tolerance the plan keeps (plan_program's default, which `upu5dof machine` uses too)."""
    return float(inspect.signature(plan_program).parameters["tolerance"].default)


def main(args=None) -> int:
    try:
        code = run_node(MachineDemoNode, args)
    except ProgramRefused as exc:
        print(f"upu5dof_demo_machine: {exc}", file=sys.stderr, flush=True)
        return 2
    return code or MachineDemoNode.outcome


if __name__ == "__main__":
    sys.exit(main())
