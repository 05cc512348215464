"""target/trajectory (trajectory_msgs/MultiDOFJointTrajectory, read as serialised bytes): the plan's header checked,
then solved a chunk per executor turn (nodes/inverse/trajectory_chunks.py; streamed set-points go between). A
one-point trajectory is a streamed set-point; more points are a plan. A newer plan replaces one still being solved,
as a controller replaces its trajectory."""
from __future__ import annotations

from typing import Optional, Tuple

from trajectory_msgs.msg import MultiDOFJointTrajectory

from ..common import qos
from .trajectory_chunks import PlanJob
from .command import beyond_drives
from .refusal import OnRefusal

TOPIC = "target/trajectory"
#: Period (s) of the timer that solves the next chunk of a plan (see trajectory_chunks.PLAN_CHUNK).
PLAN_PERIOD = 0.001


class TrajectoryInput:
    """The plan being solved (`plan`, None when none) and its timer."""

    def __init__(self, node) -> None:
        self.node = node
        self.plan: Optional[PlanJob] = None
        self.notes: Tuple[str, ...] = ()                   # the wrench's note (OK) of the plan being solved
        node.subscribe(MultiDOFJointTrajectory, TOPIC, node.watched(self._on_trajectory, OnRefusal.BRAKE),
                       qos.PLAN_IN, raw=True)
        advance = node.watched(self._advance, OnRefusal.BRAKE)
        self.timer = node.create_timer(PLAN_PERIOD, lambda: node.guarded(TOPIC, advance))
        self.timer.cancel()

    def _on_trajectory(self, data: bytes) -> None:
        node = self.node
        node.stop.admit(TOPIC, data)
        if self.plan is not None:
            self.end()
            node.refused(OnRefusal.BRAKE, f"{TOPIC}: a plan still being solved was replaced by a newer one")
        motion = node.motion.now()
        flags, self.notes = motion.of("wrench")
        self.plan = PlanJob(data, node.settings, motion.wrench, flags, controller=node.wanted(node.plan_controller_pub))
        self._advance()

    def _advance(self) -> None:
        plan, node = self.plan, self.node
        if plan is None:
            return
        try:
            done = plan.step(node.settings, node.solver, node.clearance)
        except Exception:
            self.end()
            raise
        if not done:
            if self.timer.is_canceled():
                self.timer.reset()
            return
        self.end()
        sol = plan.last
        if plan.count == 1:                  # a streamed set-point (pose, twist, accel together)
            node.commander.set_point(sol, plan.reader.stamp, plan.clearance, plan.command)
            flags = plan.notes + beyond_drives(node.settings, sol)
        else:                                # a plan keeps its own stamp and times
            node.commander.plan(plan.command.bytes(), None if plan.controller is None else plan.controller.bytes(),
                                sol.q)
            flags = plan.notes
        node.status.accept(plan.compute_s, flags,
                           lambda: {**node.diagnostic_values(sol), "trajectory_points": plan.count}, self.notes)

    def end(self) -> None:
        """No plan in progress: drop it and stop its timer."""
        self.plan = None
        self.timer.cancel()


__all__ = ["TrajectoryInput"]
