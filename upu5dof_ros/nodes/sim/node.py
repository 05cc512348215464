"""upu5dof_sim: a simulated 2SPS+UPU on the topics of a real one. It takes what a drive takes
(controller/commands, controller/joint_trajectory, sim/joint_commands as topic_based_ros2_control sends them, in
sim.command_interface), turns them into the drives' commands (sim/drive.py), integrates the dynamics
(sim/machine.py) and publishes what joint_state_broadcaster would (joint_states), plus platform/joint_states,
markers and, with sim.publish_clock, /clock. Topics are relative; see docs/simulator.md.

Collisions: at every publish the clearance of the simulated pose is computed (core.clearance, the bodies.*, tool.*
and workpiece.* parameters); with limits.check_clearance, bodies that interpenetrate (clearance < 0) stop the
simulation with an ERROR naming the pair, and the drives' commands are refused until sim/set_state or ~/reset
(docs/simulator.md).

Time: the simulation steps on the steady clock whatever use_sim_time says (its own /clock must not be what it
waits for). With sim.publish_clock every output is stamped with the simulated time it publishes on /clock; without,
with the node's clock (wall time, or a /clock from elsewhere). Either way stamps never go backwards: a parameter
change, ~/reset or sim/set_state keeps the time running."""
from __future__ import annotations

import math
import sys
import time
from typing import Optional

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import WrenchStamped
from rclpy.clock import Clock as SteadyClock
from rclpy.clock import ClockType
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from ...config import DYNAMICS_EXAMPLE_NAME, Settings, default_params_file, load_settings
from ...core.clearance import Clearance, ClearanceModel, collision_reason
from ...core.errors import InputRejected, Upu5dofError
from ...core.simulation import StepOutput
from ...core.solve import solve_inverse
from ...description import joint_values, platform_joint_names
from ...sim.drive import Drives
from ...sim.interpolation import TrajectorySpline
from ...sim.machine import Simulator, warm_up
from ..common import messages as m
from ..common import outputs
from ..common import qos
from . import inputs as sim_inputs
from ..common.node_base import Upu5dofNode
from ..common.publishers import SimTopics
from ..common.runner import run_node
from ..common.targets import check_magnitude

#: At most this many publish periods of steps per timer call when the simulation runs behind real time.
CATCH_UP_PERIODS = 4


class SimNode(Upu5dofNode):
    """The ROS shell of the simulator: messages in (to sim.drive.Drives and the machine), a stepping timer on the
    steady clock, joint states, markers, /clock and diagnostics out."""

    node_name = "upu5dof_sim"
    diagnostic_name = "simulator"

    def __init__(self, **kwargs) -> None:
        super().__init__(self.node_name, **kwargs)
        self.subscribe(Float64MultiArray, "controller/commands", self._on_commands, qos.STREAM_IN)
        self.subscribe(JointState, "sim/joint_commands", self._on_joint_commands, qos.STREAM_IN)
        self.subscribe(JointTrajectory, "controller/joint_trajectory", self._on_trajectory, qos.PLAN_IN)
        self.subscribe(WrenchStamped, "target/wrench", self._on_wrench, qos.STREAM_IN)
        self.subscribe(JointState, "sim/set_state", self._on_set_state, qos.PLAN_IN)
        self.joints_pub = SimTopics.JOINTS.create(self)  # nodes.common.publishers: joint_states, platform/, /clock
        self.platform_pub, self.clock_pub = SimTopics.PLATFORM.create(self), SimTopics.CLOCK.create(self)
        self.late_steps = 0
        self._timer = None
        self._steady = SteadyClock(clock_type=ClockType.STEADY_TIME)
        self._last_stamp_ns = 0
        self.machine: Optional[Simulator] = None
        self.drives: Optional[Drives] = None
        self.report: Optional[StepOutput] = None
        self.collision: Optional[Clearance] = None        # the interpenetration that stopped the simulation
        self.clearance_m = math.nan                        # the clearance of the simulated pose at the last publish
        self._applied = self.settings
        self._build(self.settings, warm=True)
        if self.get_parameter("use_sim_time").value and not self.settings.sim.publish_clock:
            self.get_logger().warning("use_sim_time is true but sim.publish_clock is false: outputs are stamped "
                                      "with a /clock from elsewhere (0 until one is published); the simulation "
                                      "itself steps on the steady clock")

    # -- configuration ------------------------------------------------------------------------------------------
    def _mass(self, settings: Settings):
        if not settings.mass.is_static:
            return settings.mass
        path = default_params_file(DYNAMICS_EXAMPLE_NAME)
        self.get_logger().warning(f"no mass model configured (dynamics.*): simulating the EXAMPLE model of {path}")
        return load_settings(path).mass

    def _build(self, settings: Settings, warm: bool = False) -> None:
        """(Re)create the machine at home, at rest, for this geometry and mass, keeping the simulated time; at
        start-up (`warm`) load the simulation kernels first, so that the first tick is not the slow one."""
        mass = self._mass(settings)
        if warm:
            warm_up(settings.geometry, mass, settings.limits, settings.sim, settings.home)
        t = 0.0 if self.machine is None else self.machine.t
        self.machine = Simulator(settings.geometry, mass, settings.limits, settings.sim, settings.home)
        self.machine.t = t
        self._structure = self._structure_of(settings)
        self._clear_inputs(settings)
        self._configure(settings)

    @staticmethod
    def _structure_of(settings: Settings) -> tuple:
        """What a new machine is needed for: the geometry and the mass model (the rest applies in place)."""
        g = settings.geometry
        return (g.base_side, g.platform_side), tuple(settings.mass.packed.tolist())

    def _clear_inputs(self, settings: Settings) -> None:
        """No command, no trajectory, the configured load; hold where the machine is."""
        self.wrench = np.array(settings.sim.external_wrench, dtype=float)
        self.drives = Drives(settings.sim.command_interface, self.machine.positions)
        self.report = None
        self.collision = None

    # the drives' state, as the tests (and a debugger) look at it
    @property
    def spline(self) -> Optional[TrajectorySpline]:
        return self.drives.spline

    @property
    def command(self) -> Optional[np.ndarray]:
        return self.drives.direct

    @property
    def command_t(self) -> float:
        return self.drives.command_t

    @property
    def reference(self) -> np.ndarray:
        return self.drives.reference

    @reference.setter
    def reference(self, positions: np.ndarray) -> None:
        self.drives.reference = np.array(positions, dtype=float)

    def _configure(self, settings: Settings) -> None:
        """Apply gains, effort limits, stops, rates and names to the running machine (state and time kept), and
        (re)start the stepping timer on the steady clock."""
        s = settings.sim
        self.machine.configure(settings.limits, s)
        self.clearance_model = ClearanceModel(settings.geometry, settings.bodies)   # preallocated: one per node
        self.steps_per_publish = max(1, round(s.rate / s.publish_rate))
        self._joints = JointState(name=list(settings.joint_names))
        self._platform = JointState(name=list(platform_joint_names(settings)))
        if self._timer is not None:
            self.destroy_timer(self._timer)
        rtf = s.real_time_factor
        period = 0.0 if rtf == 0.0 else self.steps_per_publish * self.machine.h / rtf
        self._wall0, self._sim0 = time.monotonic(), self.machine.t
        self._timer = self.create_timer(period, lambda: self.guarded("simulation", self._tick), clock=self._steady)

    def on_settings(self, settings: Settings) -> None:
        """Gains, limits, rates, markers, names, the load and the command interface apply to the running machine;
        a new geometry or mass model needs a new machine: it is reset to home, at rest, with a WARN (time goes
        on)."""
        old = self._applied
        self._applied = settings
        if self._structure_of(settings) != self._structure:
            self.get_logger().warning("geometry or mass model changed: the simulated machine was rebuilt and reset to "
                                      "home, at rest (commands and trajectory dropped; the time goes on)")
            self._build(settings)
            return
        if self.drives.set_interface(settings.sim.command_interface, self.machine.positions):
            self.get_logger().info(f"sim.command_interface is now {settings.sim.command_interface!r}: the current "
                                   f"command is dropped and the drives hold where they are")
        if settings.sim.external_wrench != old.sim.external_wrench:
            self.wrench = np.array(settings.sim.external_wrench, dtype=float)
        self._configure(settings)

    def on_reset(self) -> str:
        self.machine.reset()
        self._clear_inputs(self.settings)
        return "the machine (at home, at rest; the time goes on), commands, trajectory, external wrench"

    # -- inputs ---------------------------------------------------------------------------------------------
    def _refuse_after_collision(self) -> None:
        """After a collision the drives take no command until sim/set_state or ~/reset."""
        if self.collision is not None:
            raise InputRejected(f"refused: the simulation is stopped by a collision ({self.collision.describe()}): "
                                "sim/set_state or ~/reset first")

    def _on_commands(self, msg: Float64MultiArray) -> None:
        """A direct command (position, velocity or effort as sim.command_interface says): it replaces a trajectory."""
        self._refuse_after_collision()
        self.drives.command(sim_inputs.command_vector(msg, self.settings.joint_names), self.machine.t)

    def _on_joint_commands(self, msg: JointState) -> None:
        """topic_based_ros2_control's commands: by name, the field of sim.command_interface."""
        self._refuse_after_collision()
        value = sim_inputs.joint_command(msg, self.settings.joint_names, self.settings.sim.command_interface)
        self.drives.command(value, self.machine.t)

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        """A new trajectory replaces the current one. It starts from the reference of the one it replaces (JTC's
        open_loop_control: streamed set-points keep a continuous reference, so the servo's error is not reset with
        every message), or from the measured state when none is active (sim/drive.py)."""
        self._refuse_after_collision()
        x0, v0 = self.drives.start_state(self.machine.t, self.machine.positions, self.machine.rates)
        self.drives.follow(sim_inputs.trajectory_spline(msg, self.settings.joint_names,
                                                      self._machine_time(msg.header.stamp), x0, v0))

    def _on_wrench(self, msg: WrenchStamped) -> None:
        m.check_frame(msg.header.frame_id, self.settings.base_frame, "target/wrench")
        value = m.wrench(msg.wrench, "target/wrench")
        check_magnitude(self.settings, "wrench", value, "target/wrench")
        self.wrench = np.array(value, dtype=float)

    def _on_set_state(self, msg: JointState) -> None:
        pos, vel = sim_inputs.set_state(msg, self.settings.joint_names)
        try:
            self.machine.set_state(pos, vel)
        except Upu5dofError as exc:
            raise InputRejected(f"sim/set_state: {exc}") from None
        self.drives.hold(self.machine.positions)
        self.collision = None
        self._check_clearance()                           # put into a collision: stopped there, before a step

    # -- stepping -------------------------------------------------------------------------------------------
    def _steps_due(self) -> int:
        """Steps to run now: one publish period's worth, or what real time asks (late ones counted)."""
        rtf = self.settings.sim.real_time_factor
        if rtf == 0.0:
            return self.steps_per_publish
        due = int(((time.monotonic() - self._wall0) * rtf - (self.machine.t - self._sim0)) / self.machine.h + 1e-9)
        if due > 2 * self.steps_per_publish:             # more than a publish period behind its wall-clock time
            self.late_steps += due - self.steps_per_publish
        return min(due, CATCH_UP_PERIODS * self.steps_per_publish)

    def _tick(self) -> None:
        n = self._steps_due() if self.machine.stopped is None else 0
        t0 = time.perf_counter()
        if n > 0:
            self.report = self.machine.step(n, self.drives.rows(self.machine.t, self.machine.h, n), self.wrench)
            if not self.report.ok:
                self.reject(f"simulation stopped at t = {self.machine.t:.3f} s: {self.report.text}")
            else:
                self._check_clearance()
        if n > 0 or self.machine.stopped is not None:    # nothing stepped (the timer ran early): nothing new to say
            self._publish()
        if n > 0 and self.report is not None and self.report.ok and self.collision is None:
            flags = [f"{name} at its {'upper' if c > 0 else 'lower'} stop"
                     for name, c in zip(self.settings.joint_names, self.report.contact) if c != 0.0]
            if self.settings.limits_check_clearance and not self.clearance_m >= self.settings.limits_min_clearance:
                flags.append(collision_reason(self.clearance_model.clearance(self.machine.q),
                                              self.settings.limits_min_clearance))
            self.status.accept(time.perf_counter() - t0, flags, self._values)

    def _check_clearance(self) -> None:
        """The clearance of the simulated pose (one kernel call); with limits.check_clearance, bodies that
        interpenetrate stop the simulation where it is (ERROR naming the pair) and drop the drives' command: nothing
        moves, and no command is taken, until sim/set_state or ~/reset."""
        d = self.clearance_model.distance(self.machine.q)
        self.clearance_m = d
        if d < 0.0 and self.settings.limits_check_clearance:
            c = self.collision = self.clearance_model.clearance(self.machine.q)
            self.machine.stop(f"collision: {c.describe()}")
            self.drives.hold(self.machine.positions)
            self.reject(f"simulation stopped at t = {self.machine.t:.3f} s: collision: {c.describe()} (commands "
                        "are refused until sim/set_state or ~/reset)")

    # -- time ---------------------------------------------------------------------------------------------
    def _stamp(self) -> Time:
        """The outputs' stamp: the simulated time with /clock, else the node's clock; never earlier than the last."""
        if self.settings.sim.publish_clock:
            ns = int(round(self.machine.t * 1e9))
        else:
            ns = self.get_clock().now().nanoseconds
        ns = max(ns, self._last_stamp_ns)                # (a wall clock set back: hold, never go backwards)
        self._last_stamp_ns = ns
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _machine_time(self, stamp) -> float:
        """A header stamp (the time base of the outputs) as simulated time; 0 means now."""
        s = stamp.sec + stamp.nanosec * 1e-9
        if s == 0.0:
            return self.machine.t
        if self.settings.sim.publish_clock:
            return s
        return self.machine.t + (s - self.get_clock().now().nanoseconds * 1e-9)

    def _publish(self) -> None:
        stamp = self._stamp()
        if self.settings.sim.publish_clock:               # first: the time goes on whatever happens to the machine
            self.clock_pub.publish(Clock(clock=stamp))
        effort = np.zeros(5) if self.report is None else self.report.effort
        x, v = self.machine.positions, self.machine.rates
        if not (np.isfinite(x).all() and np.isfinite(v).all() and np.isfinite(effort).all()):
            return                                        # never published (the kernel stops before this)
        js = self._joints
        js.header.stamp = stamp
        js.position, js.velocity, js.effort = m.floats(x), m.floats(v), m.floats(effort)
        self.joints_pub.publish(js)
        if self.wanted(self.platform_pub):
            values = joint_values(self.settings, self.machine.q)
            p = self._platform
            p.header.stamp = stamp
            p.position = m.floats([values[n] for n in p.name])
            self.platform_pub.publish(p)
        if self.markers_due():
            q = self.machine.q
            ik = solve_inverse(self.settings.geometry, q).ik
            c = self.clearance_model.clearance(q)
            mark = outputs.clearance_marker(self.header(stamp), c, self.settings.limits_min_clearance,
                                            self.settings.servo.clearance_slowdown) if np.isfinite(c.distance) else None
            self.marker_pub.publish(outputs.machine_markers(self.header(stamp), self.settings.geometry.base_joints,
                                                            ik, clearance=mark))

    def _values(self) -> dict:
        r, lim = self.report, self.settings.limits
        x = self.machine.positions
        values = {"sim_time_s": self.machine.t, "late_steps": self.late_steps, "condition_number": r.condition,
                  "beta_rad": float(self.machine.q[1]), "clearance_m": self.clearance_m}
        for k, name in enumerate(self.settings.joint_names):
            limit = self.settings.actuator_limits.effort[k]
            values[f"effort_{name}"] = float(r.effort[k])
            values[f"effort_use_{name}"] = float(abs(r.effort[k]) / limit) if limit > 0 else math.inf
        for k in range(3):
            values[f"stroke_margin_r{k + 1}_m"] = float(min(x[k] - lim.leg_min, lim.leg_max - x[k]))
        if not lim.beta[0] <= self.machine.q[1] <= lim.beta[1]:
            values["beta_outside_limits"] = True
        return values


def main(args=None) -> int:
    return run_node(SimNode, args)


if __name__ == "__main__":
    sys.exit(main())
