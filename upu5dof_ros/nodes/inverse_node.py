"""upu5dof_inverse: platform targets (pose, twist, accel, wrench, trajectories) -> actuator commands, efforts,
the UPU constraint wrench, the set-point's clearance, markers and diagnostics. Topics are relative; see README for
the table and QoS. Every command's pose is checked against limits.min_clearance (nodes/clearance_guard.py)."""
from __future__ import annotations

import math
import sys
import time
from typing import Dict, Optional, Tuple

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped, WrenchStamped
from nav_msgs.msg import Path
from numpy.typing import NDArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import SetBool
from trajectory_msgs.msg import MultiDOFJointTrajectory

from ..core.solution import InverseSolution
from . import messages as m
from . import outputs, qos
from .common import Upu5dofNode
from .publishers import create_publishers
from .runner import run_node
from .cdr import CdrError, read_pose_stamped
from .clearance_guard import ClearanceGuard
from .online import AT_REST, BRAKING, OnlineFilter
from .paths import PathPlanner, path_waypoints
from .servo import JogInput, JogStatus, Jogger
from .stop import StopSupervisor
from .plans import PlanJob
from .targets import check_magnitude, solve_target, solver_for
from .tool_outputs import DeflectionOutput

MOTION_INPUTS = ("twist", "accel", "wrench")
#: The flag (WARN) for a motion input that was streaming and stopped: none within input_timeout.
MISSING_FLAG = {kind: f"no {kind} within input_timeout: zero used" for kind in MOTION_INPUTS}
#: The note (OK) for motion inputs never received: a pose-only stream, the most common use, is healthy.
NEVER_NOTE = {kind: f"no {kind} received: zero used" for kind in MOTION_INPUTS}
NO_MOTION = {kind: None for kind in MOTION_INPUTS}
NO_MOTION_NOTES = ("no twist, accel or wrench received: zeros used (pose-only stream)",)
#: The parts of the dynamic efforts that /diagnostics shows (keys efforts_<part>) when a mass model is set.
DYNAMIC_PARTS = ("static", "gravity", "inertial")
#: Period (s) of the timer that solves the next chunk of a plan (see plans.PLAN_CHUNK).
PLAN_PERIOD = 0.001
#: Period (s) of the timer that collects a target/path planned in the worker process.
PATH_POLL_PERIOD = 0.01


class InverseNode(Upu5dofNode):
    node_name = "upu5dof_inverse"
    diagnostic_name = "inverse kinematics"

    def __init__(self, **kwargs) -> None:
        super().__init__(self.node_name, **kwargs)
        self.enabled = True
        self._latest: Dict[str, Tuple[NDArray[np.float64], float]] = {}
        self.subscribe(PoseStamped, "target/pose", self._on_pose, qos.STREAM_IN, raw=True)  # cdr.read_pose_stamped
        for msg_type, kind, read in ((TwistStamped, "twist", lambda msg: m.twist(msg.twist, "target/twist")),
                                     (AccelStamped, "accel", lambda msg: m.twist(msg.accel, "target/accel")),
                                     (WrenchStamped, "wrench", lambda msg: m.wrench(msg.wrench, "target/wrench"))):
            self.subscribe(msg_type, f"target/{kind}", self._storing(kind, read), qos.STREAM_IN)
        self.subscribe(MultiDOFJointTrajectory, "target/trajectory", self._on_trajectory, qos.PLAN_IN, raw=True)
        self.subscribe(Path, "target/path", self._on_path, qos.PLAN_IN)
        self.subscribe(JointState, "target/actuator_jog", self._on_actuator_jog, qos.STREAM_IN)   # servo.enabled
        create_publishers(self, self.node_name)          # nodes.publishers: the topics and QoS
        self.create_service(SetBool, "~/enable", self._on_enable)
        self.stream = outputs.StreamOutputs(self.settings)
        self.solver = solver_for(self.settings)
        self.clearance = ClearanceGuard(self.settings)     # one clearance model: every commanded pose is checked
        self._clearance_msg = Float64()
        self.deflection = DeflectionOutput(self)          # tool/deflection under target/wrench (tool_outputs.py)
        self.plan: Optional[PlanJob] = None               # a target/trajectory being solved, chunk by chunk
        self.plan_timer = self.create_timer(PLAN_PERIOD, lambda: self.guarded("target/trajectory", self._advance_plan))
        self.plan_timer.cancel()
        self._last_q: Optional[NDArray[np.float64]] = None   # q of the latest commanded set-point (a path's start)
        self.paths = PathPlanner()                        # a target/path being planned, in a worker process
        self.path_timer = self.create_timer(PATH_POLL_PERIOD, lambda: self.guarded("target/path", self._collect_path))
        self.path_timer.cancel()
        self.online: Optional[OnlineFilter] = None         # motion.online_filter: ruckig
        self.online_timer = None
        self._configure_online(self.settings)
        self.jogger = Jogger()                            # servo.enabled: target/twist alone moves the platform
        self.jog_input = JogInput()                       # ... or target/actuator_jog (nodes/servo.py)
        self.jog_status = JogStatus(self.servo_status_pub)
        self.servo_timer = None
        self._configure_servo(self.settings)
        self.stop = StopSupervisor(self)                  # emergency_stop, ~/stop, motion.input_timeout (nodes/stop.py)

    def _configure_servo(self, settings) -> None:
        """Start, retime or stop the jog's timer at servo.rate."""
        period_ns = int(round(1e9 / settings.servo.rate))
        if self.servo_timer is not None and (not settings.servo.enabled or
                                             self.servo_timer.timer_period_ns != period_ns):
            self.destroy_timer(self.servo_timer)
            self.servo_timer = None
        if settings.servo.enabled and self.servo_timer is None:
            self.servo_timer = self.create_timer(period_ns * 1e-9, lambda: self.guarded("servo", self._servo_tick))
        if not settings.servo.enabled or self.jog_status.state is None:
            self.jog_status.update("stopped")

    def _servo_tick(self) -> None:
        t0 = time.perf_counter()
        command = self.jog_input.fresh(self.now_s(), self.settings.servo.timeout)
        motion, _, _ = self._motion()
        sol = self.jogger.step(self.settings, self.solver, self._last_q, command, motion["wrench"],
                               self.clearance.jog)
        state = self.jogger.state(self.settings, self.jog_input.refused is not None)
        self.jog_status.update(state)                   # servo/status, when it changes
        if sol is None or not self.enabled:
            return
        self._last_q = sol.q
        d = self.jogger.clearance
        if self.online is not None:
            self.online.set_target(sol, self.now_s())
        else:
            sec, nanosec = divmod(self.get_clock().now().nanoseconds, 1_000_000_000)
            self.command_pub.publish(self.stream.command_bytes((sec, nanosec), sol))
            self._publish_setpoint(Time(sec=sec, nanosec=nanosec), sol, None if math.isnan(d) else d)
        flags = list(command.notes) if command is not None else []      # a projected twist (WARN)
        if self.jogger.collision is not None:           # a step that came too close was not taken
            flags.append(f"jog held: {self.clearance.reason(self.jogger.collision)}")
        if flags:
            self.get_logger().warning(flags[-1], throttle_duration_sec=1.0)
        notes = (f"jog slowed by: {', '.join(self.jogger.limited)}",) if self.jogger.limited else ()
        self.status.accept(time.perf_counter() - t0, flags + list(notes) if flags else flags,
                           lambda: {**self._values(sol), "jog": state}, notes)

    def _configure_online(self, settings) -> None:
        """Start, retune or stop the online filter and its timer at motion.rate (the drives' state is kept)."""
        if settings.online_filter != "ruckig":
            self.online = None
        elif self.online is None:
            self.online = OnlineFilter(settings)
        else:
            self.online.configure(settings)
        period = 1.0 / settings.motion_rate
        if self.online_timer is not None and (self.online is None or self.online_timer.timer_period_ns !=
                                              int(round(period * 1e9))):
            self.destroy_timer(self.online_timer)
            self.online_timer = None
        if self.online is not None and self.online_timer is None:
            self.online_timer = self.create_timer(period, lambda: self.guarded("online filter", self._online_tick))

    def _online_tick(self) -> None:
        cmd = self.online.tick(self.now_s())
        if cmd is None or not self.enabled:
            return
        t = self.get_clock().now().nanoseconds
        sec, nanosec = divmod(t, 1_000_000_000)
        self.command_pub.publish(self.stream.command_bytes((sec, nanosec), cmd))
        self._publish_setpoint(Time(sec=sec, nanosec=nanosec), cmd)

    def reject(self, reason: str) -> None:
        if self.online is not None and reason.startswith(("target/pose", "target/trajectory")):
            self.online.refuse()                         # a refused streamed target: the drives brake to rest
        if self.settings.servo.enabled and reason.startswith(("target/twist", "target/actuator_jog")):
            self.jog_input.refuse(reason)                # a refused jog command stops the jog (nodes/servo.py)
        super().reject(reason)

    def destroy_node(self) -> None:
        self.paths.close()
        super().destroy_node()

    def on_settings(self, settings) -> None:
        self.stream.configure(settings)
        self.solver = solver_for(settings)
        self.clearance.configure(settings)               # bodies.*, tool.*, workpiece.*, limits.*, geometry
        self._configure_online(settings)
        self._configure_servo(settings)
        self.stop.configure(settings)

    # -- inputs -------------------------------------------------------------------------------------------
    def _storing(self, kind: str, read):
        """The handler of target/<kind>: the message's vector (read, checked), stored with its time."""
        return lambda msg: self._store(kind, msg.header, read(msg))

    def _store(self, kind: str, header, value: NDArray[np.float64]) -> None:
        self.stop.admit(f"target/{kind}")                 # every target/* input is refused while stopped
        if kind == "twist" and self.settings.servo.enabled:   # a jog: base or platform frame, policy (nodes/servo.py)
            value = self.jog_input.take_twist(self.settings, self.jogger, header.frame_id, value, self._last_q,
                                              self.now_s())
        else:
            m.check_frame(header.frame_id, self.settings.base_frame, f"target/{kind}")
            check_magnitude(self.settings, kind, value, f"target/{kind}")
        self._latest[kind] = (np.array(value, dtype=float), self.now_s())

    def _on_actuator_jog(self, msg: JointState) -> None:
        self.stop.admit("target/actuator_jog")
        self.jog_input.take_actuators(self.settings, msg, self.now_s())

    def _motion(self) -> Tuple[Dict[str, Optional[NDArray[np.float64]]], list[str], Tuple[str, ...]]:
        """The latest twist, accel and wrench received within input_timeout (else None), the flags of those that
        were received and stopped (WARN), and the notes of those never received (OK: zero is what was meant)."""
        if not self._latest:                               # nothing received (a pose-only stream): no clock read
            return NO_MOTION, [], NO_MOTION_NOTES
        now, out, flags, notes = self.now_s(), {}, [], []
        for kind in MOTION_INPUTS:
            value, t = self._latest.get(kind, (None, None))
            if t is None:
                out[kind] = None
                notes.append(NEVER_NOTE[kind])
                continue
            fresh = 0.0 <= now - t <= self.settings.input_timeout   # (a clock switched or set back: stale)
            out[kind] = value if fresh else None
            if not fresh:
                flags.append(MISSING_FLAG[kind])
        return out, flags, tuple(notes)

    def _on_pose(self, data: bytes) -> None:
        t0 = time.perf_counter()
        self.stop.admit("target/pose", True)               # (and the arrival, for motion.input_timeout)
        try:
            (sec, nanosec), frame, position, orientation = read_pose_stamped(data)
        except CdrError as exc:
            raise m.InputRejected(f"pose: {exc}") from None
        m.check_frame(frame, self.settings.base_frame, "pose")
        position = m.finite(position, "pose position")
        quat = m.unit_quaternion(*orientation, "pose orientation")
        motion, flags, notes = self._motion()
        sol = solve_target(self.settings, position, quat, **motion, solver=self.solver)
        d = self.clearance.pose(sol.q)                    # refused below limits.min_clearance (one kernel call)
        if not self.enabled:
            return
        self._last_q = sol.q
        if self.online is not None:                       # commanded by the online filter's timer
            self.online.set_target(sol, self.now_s())
        else:
            self.command_pub.publish(self.stream.command_bytes((sec, nanosec), sol))
            self._publish_setpoint(Time(sec=sec, nanosec=nanosec), sol, d)
        beyond = self._beyond_drives(sol)
        self.status.accept(time.perf_counter() - t0, flags + sol.notes + beyond if flags or sol.notes or beyond
                           else flags, lambda: self._values(sol), notes)

    def _publish_setpoint(self, stamp, sol: InverseSolution, clearance: Optional[float] = None) -> None:
        """The streamed outputs beside actuator/command: actuator/setpoint, constraint/wrench, the controller
        outputs, platform/clearance (`clearance` when the caller measured it) and (throttled) markers of one solved
        target."""
        if self.wanted(self.setpoint_pub):
            self.setpoint_pub.publish(self.stream.fill_setpoint(stamp, sol))
        if self.wanted(self.constraint_pub):
            self.constraint_pub.publish(self.stream.fill_constraint(stamp, sol))
        if self.wanted(self.controller_pub):
            self.controller_pub.publish(self.stream.fill_controller(sol))
        if self.wanted(self.commands_pub):
            self.commands_pub.publish(self.stream.fill_commands(sol))
        if self.wanted(self.clearance_pub):
            d = self.clearance.distance(sol.q) if clearance is None else clearance
            if math.isfinite(d):
                self._clearance_msg.data = d
                self.clearance_pub.publish(self._clearance_msg)
        self.deflection.send(stamp, sol)
        if self.markers_due():
            c = self.clearance.clearance(sol.q)
            mark = outputs.clearance_marker(self.header(stamp), c, self.clearance.min_clearance,
                                            self.clearance.slowdown) if math.isfinite(c.distance) else None
            self.marker_pub.publish(outputs.machine_markers(self.header(stamp), self.settings.geometry.base_joints,
                                                            sol.ik, (sol.line.Q, sol.constraint_wrench[0]),
                                                            clearance=mark))

    def _beyond_drives(self, sol: InverseSolution) -> list[str]:
        """The flags of a streamed set-point that asks more than limits.actuator_velocity, _acceleration or
        _effort: it is still answered (the user learns that the drives cannot follow)."""
        return self.settings.actuator_limits.exceeded(self.settings.joint_names, sol.velocity, sol.acceleration,
                                                      sol.efforts)

    def _on_trajectory(self, data: bytes) -> None:
        """Check the plan's header, then solve it a chunk per executor turn (streamed set-points go between); a
        newer plan replaces one still being solved, as a controller replaces its trajectory."""
        self.stop.admit("target/trajectory", data)
        if self.plan is not None:
            self._end_plan()
            self.reject("target/trajectory: a plan still being solved was replaced by a newer one")
        motion, flags, notes = self._motion()
        self._plan_motion_notes = tuple(n for n in notes if "wrench" in n)
        self.plan = PlanJob(data, self.settings, motion["wrench"], [f for f in flags if "wrench" in f],
                            controller=self.wanted(self.plan_controller_pub))
        self._advance_plan()

    def _advance_plan(self) -> None:
        plan = self.plan
        if plan is None:
            return
        try:
            done = plan.step(self.settings, self.solver, self.clearance)
        except Exception:
            self._end_plan()
            raise
        if not done:
            if self.plan_timer.is_canceled():
                self.plan_timer.reset()
            return
        self._end_plan()
        if self.enabled and plan.count == 1 and self.online is not None:    # a streamed set-point, filtered
            self._last_q = plan.last.q
            self.online.set_target(plan.last, self.now_s())
        elif self.enabled:
            self.plan_command_pub.publish(plan.command.bytes())
            self._last_q = plan.last.q
            if plan.count == 1:                  # a streamed set-point (pose, twist, accel together)
                sec, nanosec = plan.reader.stamp
                self._publish_setpoint(Time(sec=sec, nanosec=nanosec), plan.last, plan.clearance)
            elif plan.controller is not None:    # a plan keeps its own stamp and times
                self.plan_controller_pub.publish(plan.controller.bytes())
        sol = plan.last
        flags = plan.notes + self._beyond_drives(sol) if plan.count == 1 else plan.notes
        self.status.accept(plan.compute_s, flags,
                           lambda: {**self._values(sol), "trajectory_points": plan.count}, self._plan_motion_notes)

    def _on_path(self, msg: Path) -> None:
        """Read the path's poses as target/pose reads them, then plan it in the worker process (a newer path
        replaces one still being planned); _collect_path publishes the result."""
        self.stop.admit("target/path", False)
        if self.paths.busy:
            self.reject("target/path: a path still being planned was replaced by a newer one")
        waypoints = path_waypoints(self.settings, self.solver, msg, self._last_q)
        motion, flags, notes = self._motion()
        self._path_flags = [f for f in flags if "wrench" in f]
        self._path_notes = tuple(n for n in notes if "wrench" in n)
        stamp = msg.header.stamp
        self.paths.start(self.settings, waypoints, motion["wrench"], (stamp.sec, stamp.nanosec),
                         controller=self.wanted(self.plan_controller_pub))
        if self.path_timer.is_canceled():
            self.path_timer.reset()

    def _collect_path(self) -> None:
        result = self.paths.poll()
        if not self.paths.busy:
            self.path_timer.cancel()
        if result is None:
            return
        if result.reason is not None:
            raise m.InputRejected(result.reason)
        if self.enabled:
            self.plan_command_pub.publish(result.command)
            if result.controller is not None:
                self.plan_controller_pub.publish(result.controller)
            self._last_q = result.end_q
        self.status.accept(result.solve_s, self._path_flags,
                           {"path_duration_s": result.duration, "path_points": result.points}, self._path_notes)

    def _end_plan(self) -> None:
        """No plan in progress: drop it and stop its timer."""
        self.plan = None
        self.plan_timer.cancel()

    def _values(self, sol: InverseSolution) -> Dict[str, object]:
        lim = self.settings.limits
        values: Dict[str, object] = {"condition_number": sol.condition, "det_j": sol.det,
                                     "clearance_m": self.clearance.distance(sol.q)}
        for k, r in enumerate(sol.ik.legs):
            values[f"stroke_margin_r{k + 1}_m"] = float(min(r - lim.leg_min, lim.leg_max - r))
        values.update({"Fc_N": float(sol.efforts[5]), "Tc_Nm": sol.Tc, "Tb_Nm": sol.Tb,
                       "rod_torsion_Nm": float(sol.rod.torsion),
                       "bending_platform_Nm": float(sol.rod.bending_platform_norm),
                       "bending_base_Nm": float(sol.rod.bending_base_norm)})
        if self.online is not None:
            values["online_filter"] = self.online.mode + (f" ({self.online.why})" if self.online.mode in (
                BRAKING, AT_REST) else "")
        if not self.settings.mass.is_static:             # the parts of the dynamic efforts (Fa1 .. T_lambda, Fc)
            for part in DYNAMIC_PARTS:
                values[f"efforts_{part}"] = " ".join(f"{x:.6g}" for x in getattr(sol.dynamics, part))
        return values

    # -- services -----------------------------------------------------------------------------------------
    def disabled_reason(self) -> Optional[str]:
        return None if self.enabled else "disabled through ~/enable: no commands are published"

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.enabled = bool(request.data)
        response.success, response.message = True, "enabled" if self.enabled else "disabled: no commands published"
        self.publish_diagnostics()
        return response

    def on_reset(self) -> str:
        stop = self.stop.reset()                          # InputRejected while a stop is still braking
        self._latest.clear()
        self._end_plan()
        self.paths.cancel()
        self.path_timer.cancel()
        self._last_q = None
        if self.online is not None:
            self.online.stop()
        self.jogger, self.jog_input = Jogger(), JogInput()
        return "stored twist/accel/wrench, the plan being solved, the path being planned, the path start" + (
            f", {stop}" if stop else "")


def main(args=None) -> int:
    return run_node(InverseNode, args)


if __name__ == "__main__":
    sys.exit(main())
