"""upu5dof_demo: drives the inverse node along the demo trajectory with the paper's example load and prints a
compact live summary of what comes back (actuator commands, efforts, forward-kinematics error, rejections)."""
from __future__ import annotations

import sys
from collections import OrderedDict

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, Transform, Twist, WrenchStamped
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from ..core.pose import q_to_position_quaternion
from ..core.rates import accel_from_rates, twist_from_rates
from ..trajectories import PAPER_WRENCH, demo_trajectory
from . import messages as m
from . import qos, ros_params
from .runner import run_node


class DemoNode(Node):
    node_name = "upu5dof_demo"
    def __init__(self, **kwargs) -> None:
        super().__init__(self.node_name, **kwargs)
        rate = self.declare_parameter("rate", 100.0, ParameterDescriptor(
            description="target rate (Hz)", floating_point_range=[FloatingPointRange(from_value=1.0, to_value=2000.0,
                                                                                     step=0.0)])).value
        settings = ros_params.declare(self)            # the same parameters (and file) as the two nodes
        self.frame, self.geom = settings.base_frame, settings.geometry
        # Pose, twist and acceleration travel together as a one-point trajectory, so that the inverse node never
        # pairs a pose with the previous tick's twist (separate topics are not synchronised).
        self.target_pub = self.create_publisher(MultiDOFJointTrajectory, "target/trajectory", qos.OUT)
        self.wrench_pub = self.create_publisher(WrenchStamped, "target/wrench", qos.OUT)
        self.create_subscription(JointTrajectory, "actuator/command", self._on_command, qos.OUT)
        self.create_subscription(PoseStamped, "platform/pose", self._on_fk_pose, qos.OUT)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, qos.OUT)
        self.t0 = self.get_clock().now()
        self.sent = OrderedDict()          # stamp (ns) -> target position, for the FK comparison
        self.n_sent = self.n_cmd = self.n_fk = 0
        self.last_cmd = None
        self.fk_error = 0.0
        self.rejected = {}
        self.create_timer(1.0 / rate, self._tick)
        self.create_timer(1.0, self._summary)
        print("demo: driving upu5dof_inverse along the demo trajectory with the paper's load "
              "F = (-20, 30, 60) kN, T = (-300, -300, 1000) N m; forward node reads actuator/setpoint", flush=True)

    def _tick(self) -> None:
        now = self.get_clock().now()
        t = (now - self.t0).nanoseconds * 1e-9
        q, qd, qdd = demo_trajectory(t)
        stamp = now.to_msg()
        w = WrenchStamped()
        w.header.stamp, w.header.frame_id = stamp, self.frame
        m.fill_wrench(w.wrench, PAPER_WRENCH[:3], PAPER_WRENCH[3:])
        self.wrench_pub.publish(w)
        pos, quat = q_to_position_quaternion(self.geom, q)
        point = MultiDOFJointTrajectoryPoint(transforms=[m.fill_transform(Transform(), pos, quat)],
                                             velocities=[m.fill_twist(Twist(), twist_from_rates(self.geom, q, qd))],
                                             accelerations=[m.fill_twist(Twist(), accel_from_rates(self.geom, q, qd,
                                                                                                   qdd))])
        target = MultiDOFJointTrajectory(joint_names=["platform"], points=[point])
        target.header.stamp, target.header.frame_id = stamp, self.frame
        self.target_pub.publish(target)
        self.sent[now.nanoseconds] = pos
        while len(self.sent) > 2000:
            self.sent.popitem(last=False)
        self.n_sent += 1

    def _on_command(self, msg: JointTrajectory) -> None:
        self.n_cmd += 1
        self.last_cmd = msg.points[0]

    def _on_fk_pose(self, msg: PoseStamped) -> None:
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
        t = (self.get_clock().now() - self.t0).nanoseconds * 1e-9
        line = f"t={t:5.1f}s  targets {self.n_sent:5d}  commands {self.n_cmd:5d}  FK poses {self.n_fk:5d}"
        if self.last_cmd is not None:
            legs = " ".join(f"{x:.4f}" for x in self.last_cmd.positions[:3])
            fa = " ".join(f"{x / 1e3:7.1f}" for x in self.last_cmd.effort[:3])
            line += f"  legs [{legs}] m  Fa [{fa}] kN  T [{self.last_cmd.effort[3]:.0f} {self.last_cmd.effort[4]:.0f}] N m"
        line += f"  max |FK - target| {self.fk_error:.1e} m"
        if self.rejected:
            line += "  rejected " + " ".join(f"{k}={v}" for k, v in sorted(self.rejected.items()))
        print(line, flush=True)
        self.fk_error = 0.0


def main(args=None) -> int:
    return run_node(DemoNode, args)


if __name__ == "__main__":
    sys.exit(main())
