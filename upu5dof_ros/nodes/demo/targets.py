"""upu5dof_demo: drives the inverse node along the demo trajectory with the paper's example load and prints a
compact live summary of what comes back (actuator commands, efforts, forward-kinematics error, rejections). With
`closed_loop` (upu5dof_launch --sim) the platform is the simulated one: it prints the tracking error between the
target and the forward node's pose, and the drives' efforts against their limits."""
from __future__ import annotations

import sys
from collections import OrderedDict

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Transform, Twist, WrenchStamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from sensor_msgs.msg import JointState

from ...core.solve import solve_inverse
from ...core.rates import accel_from_rates, twist_from_rates
from ...core.trajectories import PAPER_WRENCH, demo_trajectory
from ..common import messages as m
from ..common import qos
from ..common import ros_params
from .sim_start import SimStart
from ..common.runner import run_node


def pose_of(geom, q):
    """(position of o, quaternion xyzw) of one pose q: the single-pose kernel (a batch kernel's thread launch at
    100 Hz starves a 2-core machine that also runs the simulator in real time)."""
    sol = solve_inverse(geom, q)
    return np.array(sol.ik.o), sol.quaternion


class DemoNode(Node):
    node_name = "upu5dof_demo"
    def __init__(self, **kwargs) -> None:
        super().__init__(self.node_name, **kwargs)
        rate = self.declare_parameter("rate", 100.0, ParameterDescriptor(
            description="target rate (Hz)", floating_point_range=[FloatingPointRange(from_value=1.0, to_value=2000.0,
                                                                                     step=0.0)])).value
        self.closed_loop = self.declare_parameter("closed_loop", False, ParameterDescriptor(
            description="the platform is upu5dof_sim's: print tracking error and drive efforts")).value
        settings = ros_params.declare(self)            # the same parameters (and file) as the two nodes
        self.frame, self.geom, self.settings = settings.base_frame, settings.geometry, settings
        # Pose, twist and acceleration travel together as a one-point trajectory, so that the inverse node never
        # pairs a pose with the previous tick's twist (separate topics are not synchronised).
        self.target_pub = self.create_publisher(MultiDOFJointTrajectory, "target/trajectory", qos.OUT)
        self.wrench_pub = self.create_publisher(WrenchStamped, "target/wrench", qos.OUT)
        self.create_subscription(JointTrajectory, "actuator/command", self._on_command, qos.OUT)
        self.create_subscription(PoseStamped, "platform/pose", self._on_fk_pose, qos.OUT)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, qos.OUT)
        self.tracking = np.zeros(2)        # largest |position error| (m), |orientation error| (rad) this second
        # closed loop: the controller reaches a set-point controller.time_from_start after it arrives, so targets
        # are sent that far ahead (as a planner with look-ahead would)
        self.lead = settings.controller_time_from_start if self.closed_loop else 0.0
        self.efforts = None
        if self.closed_loop:
            self.create_subscription(JointState, "joint_states", self._on_joint_states, qos.STREAM_IN)
            self.start = SimStart(self, self._start_state())
        # the first tick's kernels now (a first call loads the compiled chain: about 1 s, several on a busy start)
        self._target(0.0)
        self.t0 = None if self.closed_loop else self.get_clock().now()
        self.sent = OrderedDict()          # stamp (ns) -> target position, for the FK comparison
        self.n_sent = self.n_cmd = self.n_fk = 0
        self.last_cmd = None
        self.fk_error = 0.0
        self.rejected = {}
        self.create_timer(1.0 / rate, self._tick)
        self.create_timer(1.0, self._summary)
        print("demo: driving upu5dof_inverse along the demo trajectory, " + (
            "closed loop through upu5dof_sim on simulated time, no external load (the efforts are the machine's own "
            "weight and inertia)" if self.closed_loop else "with the paper's load F = (-20, 30, 60) kN, "
            "T = (-300, -300, 1000) N m; forward node reads actuator/setpoint"), flush=True)

    def _tick(self) -> None:
        now = self.get_clock().now()
        if self.closed_loop and self.t0 is None:         # simulated time: start when /clock does, the machine is
            if now.nanoseconds == 0 or not self.start.poll(now.nanoseconds * 1e-9):    # at the start (sim_start)
                return
            if self.target_pub.get_subscription_count() == 0:
                return                                   # ... and the inverse node hears the targets
            self.t0 = now
        t = (now - self.t0).nanoseconds * 1e-9
        stamp = now.to_msg()
        if not self.closed_loop:                      # a 60 kN step would throw the simulated platform off
            w = WrenchStamped()
            w.header.stamp, w.header.frame_id = stamp, self.frame
            m.fill_wrench(w.wrench, PAPER_WRENCH[:3], PAPER_WRENCH[3:])
            self.wrench_pub.publish(w)
        target, pos = self._target(t)
        target.header.stamp = stamp
        self.target_pub.publish(target)
        self.sent[now.nanoseconds] = pos
        while len(self.sent) > 2000:
            self.sent.popitem(last=False)
        self.n_sent += 1

    def _on_command(self, msg: JointTrajectory) -> None:
        self.n_cmd += 1
        self.last_cmd = msg.points[0]

    def _target(self, t: float):
        """The one-point target of the trajectory's time t (plus the look-ahead), and its position of o."""
        q, qd, qdd = demo_trajectory(t + self.lead)
        pos, quat = pose_of(self.geom, q)
        point = MultiDOFJointTrajectoryPoint(transforms=[m.fill_transform(Transform(), pos, quat)],
                                             velocities=[m.fill_twist(Twist(), twist_from_rates(self.geom, q, qd))],
                                             accelerations=[m.fill_twist(Twist(), accel_from_rates(self.geom, q, qd,
                                                                                                   qdd))])
        target = MultiDOFJointTrajectory(joint_names=["platform"], points=[point])
        target.header.frame_id = self.frame
        return target, pos

    def _start_state(self) -> JointState:
        """sim/set_state that puts the simulated machine where (and as fast as) the trajectory starts: no transient
        from home (nodes.demo.sim_start sends it until the simulator shows it)."""
        from ...core.solve import solve_inverse
        q, qd, _ = demo_trajectory(self.lead)
        start = solve_inverse(self.geom, q, twist_from_rates(self.geom, q, qd))
        return JointState(name=list(self.settings.joint_names), position=m.floats(start.actuators),
                          velocity=m.floats(start.velocity))

    def _on_joint_states(self, msg: JointState) -> None:
        self.start.observe(msg)
        self.efforts = np.array(msg.effort)

    def _tracking(self, msg: PoseStamped) -> None:
        """Target pose at the FK pose's stamp (the demo trajectory is a function of time) minus the FK pose."""
        if self.t0 is None:
            return
        t = (msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec - self.t0.nanoseconds) * 1e-9
        pos, quat = pose_of(self.geom, demo_trajectory(t)[0])
        p, o = msg.pose.position, msg.pose.orientation
        dp = float(np.linalg.norm(np.array([p.x, p.y, p.z]) - pos))
        dot = min(1.0, abs(float(np.dot([o.x, o.y, o.z, o.w], quat))))
        self.tracking = np.maximum(self.tracking, [dp, 2.0 * np.arccos(dot)])
        self.n_fk += 1

    def _on_fk_pose(self, msg: PoseStamped) -> None:
        if self.closed_loop:
            self._tracking(msg)
            return
        key = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if key in self.sent:
            p = msg.pose.position
            self.fk_error = max(self.fk_error, float(np.linalg.norm(np.array([p.x, p.y, p.z]) - self.sent[key])))
            self.n_fk += 1

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for s in msg.status:
            values = {v.key: v.value for v in s.values}
            if "rejected" in values:
                self.rejected[s.name.split(":")[0]] = values["rejected"]

    def _summary(self) -> None:
        if self.closed_loop:
            self._closed_loop_summary()
            return
        t = (self.get_clock().now() - self.t0).nanoseconds * 1e-9
        line = f"t={t:5.1f}s  targets {self.n_sent:5d}  commands {self.n_cmd:5d}  FK poses {self.n_fk:5d}"
        if self.last_cmd is not None:
            legs = " ".join(f"{x:.4f}" for x in self.last_cmd.positions[:3])
            fa = " ".join(f"{x / 1e3:7.1f}" for x in self.last_cmd.effort[:3])
            line += (f"  legs [{legs}] m  Fa [{fa}] kN  "
                     f"T [{self.last_cmd.effort[3]:.0f} {self.last_cmd.effort[4]:.0f}] N m")
        line += f"  max |FK - target| {self.fk_error:.1e} m"
        if self.rejected:
            line += "  rejected " + " ".join(f"{k}={v}" for k, v in sorted(self.rejected.items()))
        print(line, flush=True)
        self.fk_error = 0.0


    def _closed_loop_summary(self) -> None:
        if self.t0 is None:
            return
        t = (self.get_clock().now() - self.t0).nanoseconds * 1e-9
        line = (f"t={t:5.1f}s (sim)  targets {self.n_sent:5d}  FK poses {self.n_fk:5d}  tracking max |dp| "
                f"{self.tracking[0] * 1e3:6.3f} mm  |dtheta| {self.tracking[1] * 1e3:6.3f} mrad")
        if self.efforts is not None and len(self.efforts) == 5:
            use = np.abs(self.efforts) / np.array(self.settings.actuator_limits.effort)
            line += ("  efforts Fa [" + " ".join(f"{x:6.1f}" for x in self.efforts[:3]) + "] N  T ["
                     + " ".join(f"{x:6.1f}" for x in self.efforts[3:]) + "] N m  of limit ["
                     + " ".join(f"{100 * u:.2g}%" for u in use) + "]")
        if self.rejected:
            line += "  rejected " + " ".join(f"{k}={v}" for k, v in sorted(self.rejected.items()))
        print(line, flush=True)
        self.tracking[:] = 0.0


def main(args=None) -> int:
    return run_node(DemoNode, args)


if __name__ == "__main__":
    sys.exit(main())
