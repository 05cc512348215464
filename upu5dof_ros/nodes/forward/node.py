"""upu5dof_forward: actuator joint states and trajectories -> platform pose, twist, acceleration, every assembly
mode, markers and diagnostics, tracking the assembly mode continuously (never jumping branch silently)."""
from __future__ import annotations

import sys
import time
from typing import List, Optional

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import AccelStamped, Pose, PoseArray, Transform, Twist, TwistStamped
from numpy.typing import NDArray
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, MultiDOFJointTrajectory, MultiDOFJointTrajectoryPoint

from ...config import Settings
from ...core.inverse import inverse_displacement
from ...core.pose import q_to_position_quaternion
from ..common import messages as m
from ..common import outputs
from ..common import qos
from ..common.cdr import CdrError, PoseStampedWriter, read_joint_state
from ...description import calibrated_joint_values, joint_values, platform_joint_names
from ..common.node_base import Upu5dofNode
from .following import FollowingMonitor
from ..common.publishers import ForwardTopics as T
from ..common.tf_output import TfOutput
from ..common.tool_outputs import ToolPoseOutput
from ..common.runner import run_node
from ...core.motion import TrackedMotion
from .tracking import BranchTracker


class ForwardNode(Upu5dofNode):
    node_name = "upu5dof_forward"
    diagnostic_name = "forward kinematics"

    def __init__(self, **kwargs) -> None:
        super().__init__(self.node_name, **kwargs)
        self.tracker = BranchTracker(self.settings)        # joint_states stream
        self.plan_tracker = BranchTracker(self.settings)   # actuator/trajectory stream
        self.subscribe(JointState, "joint_states", self._on_joint_state, qos.STREAM_IN, raw=True)  # cdr bytes
        self.subscribe(JointTrajectory, "actuator/trajectory", self._on_trajectory, qos.PLAN_IN)
        self.pose_pub = T.POSE.create(self)              # nodes.common.publishers: the topics and QoS
        self.twist_pub, self.accel_pub = T.TWIST.create(self), T.ACCEL.create(self)
        self.traj_pub, self.modes_pub = T.TRAJECTORY.create(self), T.MODES.create(self)
        self.joints_pub, self.tool_pose_pub = T.JOINTS.create(self), T.TOOL_POSE.create(self)
        self.stop_pub = T.STOP.create(self)
        self.tf = TfOutput(self)
        self.tool_output = ToolPoseOutput(self)          # tool/pose, the workpiece and tool frames (tool_outputs.py)
        # actuator/setpoint against joint_states (nodes/forward/following.py)
        self.following = FollowingMonitor(self)
        # preallocated streamed outputs (platform/pose is written as bytes): per message only stamp and numbers change
        self._state_msgs = (TwistStamped(), AccelStamped())
        self._joints_msg = JointState(name=list(platform_joint_names(self.settings)))
        self._pose_writer = PoseStampedWriter(self.settings.base_frame)       # platform/pose as bytes

    def on_settings(self, settings: Settings) -> None:
        self.tracker.settings = self.plan_tracker.settings = settings
        self._joints_msg.name = list(platform_joint_names(settings))
        self._pose_writer = PoseStampedWriter(settings.base_frame)
        self.tf.configure(settings.tf_publish)
        self.tool_output.configure(settings)
        self.following.configure(settings)

    def on_reset(self) -> str:
        self.tracker.reset()
        self.plan_tracker.reset()
        self.following.clear()
        return "assembly-mode tracking (next solution is the one nearest `home`)"

    # -- joint_states ---------------------------------------------------------------------------------------
    def _on_joint_state(self, data: bytes) -> None:
        t0 = time.perf_counter()
        try:
            msg = read_joint_state(data)
        except CdrError as exc:
            raise m.InputRejected(f"joint_states: {exc}") from None
        positions, velocities, notes = m.joint_state(msg, self.settings.joint_names)
        tracked = self.tracker.update(positions, velocities)
        self._publish_state(Time(sec=msg.stamp[0], nanosec=msg.stamp[1]), tracked, positions)
        self.following.check(positions, msg.stamp)
        self.status.accept(time.perf_counter() - t0, notes + self._flags(tracked, positions),
                           lambda: self._values(tracked))

    def _publish_state(self, stamp, tracked: TrackedMotion, actuators) -> None:
        mode = tracked.mode
        twist_msg, accel_msg = self._state_msgs
        self.pose_pub.publish(self._pose_writer.write((stamp.sec, stamp.nanosec), mode.position.tolist(),
                                                      mode.quaternion.tolist()))
        if mode.twist is not None and self.wanted(self.twist_pub):
            self._stamp(twist_msg, stamp)
            m.fill_twist(twist_msg.twist, mode.twist)
            self.twist_pub.publish(twist_msg)
        if mode.accel is not None and self.wanted(self.accel_pub):
            self._stamp(accel_msg, stamp)
            m.fill_twist(accel_msg.accel, mode.accel)
            self.accel_pub.publish(accel_msg)
        if self.wanted(self.modes_pub):
            positions, quats = q_to_position_quaternion(self.settings.geometry, tracked.upright_modes)
            self.modes_pub.publish(PoseArray(header=self.header(stamp), poses=[
                m.fill_pose(Pose(), p, u) for p, u in zip(positions, quats)]))
        if self.wanted(self.joints_pub):              # every URDF joint, for robot_state_publisher
            self._stamp(self._joints_msg, stamp)
            values = (joint_values(self.settings, mode.q) if mode.passive is None else
                      calibrated_joint_values(self.settings, actuators, mode.passive))
            self._joints_msg.position = m.floats(list(values.values()))
            self.joints_pub.publish(self._joints_msg)
        self.tf.send(stamp, mode.position, mode.quaternion)
        self.tool_output.send(stamp, mode.position, mode.quaternion)
        if self.markers_due():
            ik = inverse_displacement(self.settings.geometry, mode.q)
            self.marker_pub.publish(outputs.machine_markers(self.header(stamp), self.settings.geometry.base_joints,
                                                            ik))

    def _stamp(self, msg, stamp):
        """Set a preallocated message's header (input stamp, base frame); returns the header."""
        msg.header.stamp = stamp
        msg.header.frame_id = self.settings.base_frame
        return msg.header

    # -- actuator/trajectory ----------------------------------------------------------------------------
    def _on_trajectory(self, msg: JointTrajectory) -> None:
        t0 = time.perf_counter()
        if not msg.points:
            raise m.InputRejected("trajectory has no points")
        m.check_times([m.seconds(p.time_from_start) for p in msg.points], "trajectory")
        names = self.settings.joint_names
        saved = self.plan_tracker.previous
        out: List[MultiDOFJointTrajectoryPoint] = []
        tracked: Optional[TrackedMotion] = None
        try:
            for k, p in enumerate(msg.points):
                try:
                    pos = m.joint_vector(msg.joint_names, p.positions, names, "positions")
                    vel = m.joint_vector(msg.joint_names, p.velocities, names, "velocities") if p.velocities else None
                    acc = (m.joint_vector(msg.joint_names, p.accelerations, names, "accelerations")
                           if p.accelerations else None)
                    tracked = self.plan_tracker.update(pos, vel, acc)
                except m.InputRejected as exc:
                    raise m.InputRejected(f"point {k}: {exc}") from None
                out.append(self._plan_point(tracked, p.time_from_start))
        except m.InputRejected:
            self.plan_tracker.previous = saved           # a rejected trajectory leaves the tracking untouched
            raise
        header = self.header(msg.header.stamp)
        self.traj_pub.publish(MultiDOFJointTrajectory(header=header, joint_names=[self.settings.platform_frame],
                                                      points=out))
        if len(out) == 1:                                # a streamed set-point: also publish it as the state
            self._publish_state(msg.header.stamp, tracked, pos)
        self.status.accept(time.perf_counter() - t0, self._flags(tracked, pos),
                           lambda: {**self._values(tracked), "trajectory_points": len(out)})

    @staticmethod
    def _plan_point(tracked: TrackedMotion, time_from_start) -> MultiDOFJointTrajectoryPoint:
        mode = tracked.mode
        point = MultiDOFJointTrajectoryPoint(transforms=[m.fill_transform(Transform(), mode.position, mode.quaternion)],
                                             time_from_start=time_from_start)
        if mode.twist is not None:
            point.velocities = [m.fill_twist(Twist(), mode.twist)]
        if mode.accel is not None:
            point.accelerations = [m.fill_twist(Twist(), mode.accel)]
        return point

    # -- diagnostics --------------------------------------------------------------------------------------
    def _flags(self, tracked: TrackedMotion, actuators: NDArray[np.float64]) -> list[str]:
        s = self.settings
        flags = list(tracked.mode.notes)
        if not (tracked.inside_limits and tracked.mode.condition <= s.limits.max_condition):
            flags += s.limits.verdict(tracked.mode.q, actuators[:3], tracked.mode.condition)
        if tracked.initialised:
            flags.append("assembly mode (re)initialised: the solution nearest `home` was chosen")
        return flags

    @staticmethod
    def _values(tracked: TrackedMotion) -> dict:
        q = tracked.mode.q
        return {"condition_number": tracked.mode.condition, "assembly_modes": len(tracked.upright_modes),
                "branch_jump": tracked.jump, "alpha": q[0], "beta": q[1], "lambda": q[2], "Yo": q[3], "Zo": q[4]}


def main(args=None) -> int:
    return run_node(ForwardNode, args)


if __name__ == "__main__":
    sys.exit(main())
