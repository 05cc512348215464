"""upu5dof_inverse: platform targets (pose, twist, accel, wrench, trajectories, paths, tool paths) -> actuator
commands, efforts, the UPU constraint wrench, the set-point's clearance, markers and diagnostics (docs/nodes.md has
the topics and QoS). The node assembles its parts (nodes/inverse/__init__.py lists them): every input is a module of
its own, every solution is commanded by nodes/inverse/command.py, and every commanded pose is checked against
limits.min_clearance (nodes/inverse/clearance_guard.py)."""
from __future__ import annotations

import sys
from typing import Callable, Dict, Optional, Tuple

import numpy as np
from numpy.typing import NDArray
from std_srvs.srv import SetBool

from ...core.solution import InverseSolution
from ..common import outputs
from .clearance_guard import ClearanceGuard
from ..common.node_base import Upu5dofNode
from .online import AT_REST, BRAKING, OnlineFilter
from .path_worker import PathPlanner
from ..common.publishers import InverseTopics as T
from ..common.runner import run_node
from .servo import JogInput, JogStatus, Jogger
from .stop import StopSupervisor
from ..common.targets import solver_for
from ..common.tool_outputs import DeflectionOutput
from .command import Commander
from .jog import JogControl
from .motion import MotionInputs
from .path import PathInput, PlannedPaths
from .pose import PoseInput
from .refusal import OnRefusal
from .tool_path import ToolPathInput
from .trajectory import TrajectoryInput

#: The parts of the dynamic efforts that /diagnostics shows (keys efforts_<part>) when a mass model is set.
DYNAMIC_PARTS = ("static", "gravity", "inertial")


class InverseNode(Upu5dofNode):
    node_name = "upu5dof_inverse"
    diagnostic_name = "inverse kinematics"

    def __init__(self, **kwargs) -> None:
        super().__init__(self.node_name, **kwargs)
        self.enabled = True                               # ~/enable (nodes/inverse/command.py: the only gate)
        self.command_pub = T.COMMAND.create(self)         # nodes.common.publishers: the topics and QoS
        self.setpoint_pub = T.SETPOINT.create(self)
        self.constraint_pub = T.CONSTRAINT.create(self)
        self.controller_pub = T.CONTROLLER.create(self)
        self.commands_pub = T.COMMANDS.create(self)
        self.plan_command_pub = T.PLAN_COMMAND.create(self)
        self.plan_controller_pub = T.PLAN_CONTROLLER.create(self)
        self.clearance_pub = T.CLEARANCE.create(self)
        self.servo_status_pub = T.SERVO_STATUS.create(self)
        self.deflection_pub = T.DEFLECTION.create(self)
        self.create_service(SetBool, "~/enable", self._on_enable)
        self.stream = outputs.StreamOutputs(self.settings)
        self.solver = solver_for(self.settings)
        self.clearance = ClearanceGuard(self.settings)     # one clearance model: every commanded pose is checked
        self.deflection = DeflectionOutput(self)          # tool/deflection under target/wrench (tool_outputs.py)
        self.paths = PathPlanner()                        # target/path and target/tool_path, in a worker process
        # the inputs (one module each), in the order they were always subscribed and their timers created
        self.pose_input = PoseInput(self)
        self.motion = MotionInputs(self)                  # target/twist, target/accel, target/wrench
        self.trajectory = TrajectoryInput(self)           # a target/trajectory being solved, chunk by chunk
        self.planned = PlannedPaths(self)                 # the path being planned, whichever input it came from
        self.path_input = PathInput(self, self.planned)
        self.tool_path_input = ToolPathInput(self, self.planned)
        self.commander = Commander(self)                  # the command tail; motion.online_filter: ruckig
        self.jog = JogControl(self)                       # servo.enabled: target/twist or target/actuator_jog
        # emergency_stop, ~/stop, motion.input_timeout (nodes/inverse/stop.py)
        self.stop = StopSupervisor(self)

    # -- refusals -----------------------------------------------------------------------------------------
    def watched(self, handler: Callable, effect: OnRefusal) -> Callable:
        """handler, applying `effect` when it raises (the exception then goes on: Upu5dofNode reports it)."""
        if effect is OnRefusal.NOTHING:
            return handler

        def run(*args) -> None:
            try:
                handler(*args)
            except Exception as exc:
                self._apply(effect, str(exc))
                raise
        return run

    def refused(self, effect: OnRefusal, reason: str) -> None:
        """An input refused outside its handler (a plan replaced): its effect, then counted and reported."""
        self._apply(effect, reason)
        self.reject(reason)

    def _apply(self, effect: OnRefusal, reason: str) -> None:
        if effect is OnRefusal.BRAKE:
            self.commander.refused()                       # a refused streamed target: the drives brake to rest
        elif effect is OnRefusal.STOP_JOG:
            # a refused jog command stops the jog (nodes/inverse/servo.py)
            self.jog.refused(reason)

    # -- what the stop and the tests reach -------------------------------------------------------------------
    def cancel_plans(self) -> None:
        """Drop the target/trajectory being solved and the path being planned (a stop, ~/reset)."""
        self.trajectory.end()
        self.planned.cancel()

    def pause_streams(self) -> None:
        """A stop: the online filter's and the jog's timers are cancelled."""
        self.commander.pause()
        self.jog.pause()

    def resume_streams(self) -> None:
        self.commander.resume()
        self.jog.resume()

    @property
    def online(self) -> Optional[OnlineFilter]:
        return self.commander.online

    @property
    def _last_q(self) -> Optional[NDArray[np.float64]]:
        """q of the latest commanded set-point (a path's start)."""
        return self.commander.last_q

    @property
    def _latest(self) -> Dict[str, Tuple[NDArray[np.float64], float]]:
        """The stored twist, accel and wrench with their arrival."""
        return self.motion.latest

    @property
    def jogger(self) -> Jogger:
        return self.jog.jogger

    @property
    def jog_input(self) -> JogInput:
        return self.jog.input

    @property
    def jog_status(self) -> JogStatus:
        return self.jog.status

    # -- parameters, diagnostics, services ----------------------------------------------------------------
    def on_settings(self, settings) -> None:
        self.stream.configure(settings)
        self.solver = solver_for(settings)
        self.clearance.configure(settings)               # bodies.*, tool.*, workpiece.*, limits.*, geometry
        self.commander.configure(settings)
        self.jog.configure(settings)
        self.stop.configure(settings)

    def destroy_node(self) -> None:
        self.paths.close()
        super().destroy_node()

    def diagnostic_values(self, sol: InverseSolution) -> Dict[str, object]:
        """The /diagnostics values of a solved set-point."""
        lim = self.settings.limits
        values: Dict[str, object] = {"condition_number": sol.condition, "det_j": sol.det,
                                     "clearance_m": self.clearance.distance(sol.q)}
        for k, r in enumerate(sol.ik.legs):
            values[f"stroke_margin_r{k + 1}_m"] = float(min(r - lim.leg_min, lim.leg_max - r))
        values.update({"Fc_N": float(sol.efforts[5]), "Tc_Nm": sol.Tc, "Tb_Nm": sol.Tb,
                       "rod_torsion_Nm": float(sol.rod.torsion),
                       "bending_platform_Nm": float(sol.rod.bending_platform_norm),
                       "bending_base_Nm": float(sol.rod.bending_base_norm)})
        online = self.commander.online
        if online is not None:
            values["online_filter"] = online.mode + (f" ({online.why})" if online.mode in (BRAKING, AT_REST) else "")
        if not self.settings.mass.is_static:             # the parts of the dynamic efforts (Fa1 .. T_lambda, Fc)
            for part in DYNAMIC_PARTS:
                values[f"efforts_{part}"] = " ".join(f"{x:.6g}" for x in getattr(sol.dynamics, part))
        return values

    def disabled_reason(self) -> Optional[str]:
        return None if self.enabled else "disabled through ~/enable: no commands are published"

    def _on_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.enabled = bool(request.data)
        response.success, response.message = True, "enabled" if self.enabled else "disabled: no commands published"
        self.publish_diagnostics()
        return response

    def on_reset(self) -> str:
        stop = self.stop.reset()                          # InputRejected while a stop is still braking
        self.motion.reset()
        self.cancel_plans()
        self.commander.reset()
        self.jog.reset()
        return "stored twist/accel/wrench, the plan being solved, the path being planned, the path start" + (
            f", {stop}" if stop else "")


def main(args=None) -> int:
    return run_node(InverseNode, args)


if __name__ == "__main__":
    sys.exit(main())
