"""upu5dof_inverse: platform targets (pose, twist, accel, wrench, trajectories) -> actuator commands, efforts,
the UPU constraint wrench, markers and diagnostics. Topics are relative; see README for the table and QoS."""
from __future__ import annotations

import sys
import time
from typing import Dict, Optional, Tuple

import numpy as np
from geometry_msgs.msg import AccelStamped, PoseStamped, TwistStamped, WrenchStamped
from numpy.typing import NDArray
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory

from ..core.solve import InverseSolution
from . import messages as m
from . import outputs, qos
from .common import Upu5dofNode
from .runner import run_node
from .targets import solve_target, solver_for

MOTION_INPUTS = ("twist", "accel", "wrench")


class InverseNode(Upu5dofNode):
    node_name = "upu5dof_inverse"
    diagnostic_name = "inverse kinematics"

    def __init__(self, **kwargs) -> None:
        super().__init__(self.node_name, **kwargs)
        self.enabled = True
        self._latest: Dict[str, Tuple[NDArray[np.float64], float]] = {}
        self.create_subscription(PoseStamped, "target/pose", lambda msg: self.guarded(
            "target/pose", lambda: self._on_pose(msg)), qos.STREAM_IN)
        self.create_subscription(TwistStamped, "target/twist", lambda msg: self.guarded(
            "target/twist", lambda: self._store("twist", msg.header, m.twist(msg.twist, "target/twist"))), qos.STREAM_IN)
        self.create_subscription(AccelStamped, "target/accel", lambda msg: self.guarded(
            "target/accel", lambda: self._store("accel", msg.header, m.twist(msg.accel, "target/accel"))), qos.STREAM_IN)
        self.create_subscription(WrenchStamped, "target/wrench", lambda msg: self.guarded(
            "target/wrench", lambda: self._store("wrench", msg.header, m.wrench(msg.wrench, "target/wrench"))),
            qos.STREAM_IN)
        self.create_subscription(MultiDOFJointTrajectory, "target/trajectory", lambda msg: self.guarded(
            "target/trajectory", lambda: self._on_trajectory(msg)), qos.PLAN_IN)
        self.command_pub = self.create_publisher(JointTrajectory, "actuator/command", qos.OUT)
        self.setpoint_pub = self.create_publisher(JointState, "actuator/setpoint", qos.OUT)
        self.constraint_pub = self.create_publisher(WrenchStamped, "constraint/wrench", qos.OUT)
        self.create_service(SetBool, "~/enable", self._on_enable)
        self.stream = outputs.StreamOutputs(self.settings.base_frame, self.settings.joint_names)
        self.solver = solver_for(self.settings)

    def on_settings(self, settings) -> None:
        self.stream.configure(settings.base_frame, settings.joint_names)
        self.solver = solver_for(settings)

    # -- inputs -------------------------------------------------------------------------------------------
    def _store(self, kind: str, header, value: NDArray[np.float64]) -> None:
        m.check_frame(header.frame_id, self.settings.base_frame, f"target/{kind}")
        self._latest[kind] = (np.array(value, dtype=float), self.now_s())

    def _motion(self) -> Tuple[Dict[str, Optional[NDArray[np.float64]]], list[str]]:
        """The latest twist, accel and wrench received within input_timeout (else None) and what is missing."""
        now, out, flags = self.now_s(), {}, []
        for kind in MOTION_INPUTS:
            value, t = self._latest.get(kind, (None, -np.inf))
            fresh = now - t <= self.settings.input_timeout
            out[kind] = value if fresh else None
            if not fresh:
                flags.append(f"no {kind} within input_timeout: zero used")
        return out, flags

    def _on_pose(self, msg: PoseStamped) -> None:
        t0 = time.perf_counter()
        m.check_frame(msg.header.frame_id, self.settings.base_frame, "pose")
        position, quat = m.pose(msg.pose, "pose")
        motion, flags = self._motion()
        sol = solve_target(self.settings, position, quat, **motion, solver=self.solver)
        if not self.enabled:
            return
        stamp = msg.header.stamp
        self.command_pub.publish(self.stream.fill_command(stamp, sol))
        self._publish_setpoint(stamp, sol)
        self.status.accept(time.perf_counter() - t0, flags + sol.notes if flags or sol.notes else flags,
                           lambda: self._values(sol))

    def _publish_setpoint(self, stamp, sol: InverseSolution) -> None:
        """actuator/setpoint, constraint/wrench and (throttled) markers of one solved target."""
        if self.wanted(self.setpoint_pub):
            self.setpoint_pub.publish(self.stream.fill_setpoint(stamp, sol))
        if self.wanted(self.constraint_pub):
            self.constraint_pub.publish(self.stream.fill_constraint(stamp, sol))
        if self.markers_due():
            self.marker_pub.publish(outputs.machine_markers(self.header(stamp), self.settings.geometry.base_joints,
                                                            sol.ik, (sol.line.Q, sol.constraint_wrench[0])))

    def _on_trajectory(self, msg: MultiDOFJointTrajectory) -> None:
        t0 = time.perf_counter()
        m.check_frame(msg.header.frame_id, self.settings.base_frame, "trajectory")
        if not msg.points:
            raise m.InputRejected("trajectory has no points")
        m.check_times([m.seconds(p.time_from_start) for p in msg.points], "trajectory")
        motion, flags = self._motion()
        points = []
        for k, p in enumerate(msg.points):
            try:
                if not p.transforms:
                    raise m.InputRejected("no transform")
                position, quat = m.pose(p.transforms[0], "transform")
                V = m.twist(p.velocities[0], "velocity") if p.velocities else None
                A = m.twist(p.accelerations[0], "acceleration") if p.accelerations else None
                sol = solve_target(self.settings, position, quat, V, A, motion["wrench"])
            except m.InputRejected as exc:
                raise m.InputRejected(f"point {k}: {exc}") from None
            points.append(outputs.command_point(sol, m.seconds(p.time_from_start)))
        if not self.enabled:
            return
        header = self.header(msg.header.stamp)
        self.command_pub.publish(JointTrajectory(header=header, joint_names=list(self.settings.joint_names),
                                                 points=points))
        if len(points) == 1:                     # a streamed set-point (pose, twist, accel together)
            self._publish_setpoint(msg.header.stamp, sol)
        self.status.accept(time.perf_counter() - t0, [f for f in flags if "wrench" in f] + sol.notes,
                           lambda: {**self._values(sol), "trajectory_points": len(points)})

    def _values(self, sol: InverseSolution) -> Dict[str, object]:
        lim = self.settings.limits
        values: Dict[str, object] = {"condition_number": sol.condition, "det_j": sol.det}
        for k, r in enumerate(sol.ik.legs):
            values[f"stroke_margin_r{k + 1}_m"] = float(min(r - lim.leg_min, lim.leg_max - r))
        values.update({"Fc_N": float(sol.efforts[5]), "Tc_Nm": sol.Tc, "Tb_Nm": sol.Tb,
                       "rod_torsion_Nm": float(sol.rod.torsion),
                       "bending_platform_Nm": float(sol.rod.bending_platform_norm),
                       "bending_base_Nm": float(sol.rod.bending_base_norm)})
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
        self._latest.clear()
        return "stored twist/accel/wrench"


def main(args=None) -> int:
    return run_node(InverseNode, args)


if __name__ == "__main__":
    sys.exit(main())
