"""upu5dof_launch: start both nodes (and, with --demo, the target generator) without `ros2 launch`.

    upu5dof_launch [--params-file FILE] [--demo | --sim | --plan | --machine PROGRAM] [--duration S] [--ros-args ...]

--sim closes the loop through the simulated machine: the inverse node (with the example mass model, feeding
controller/joint_trajectory with positions, velocities, accelerations and effort), upu5dof_sim (position mode with
feed-forward, publishing /clock) and the forward node reading the simulator's joint_states, all on simulated time,
driven by the demo target generator, which prints the tracking error and the efforts. --plan is the same loop
driven by planned paths instead (upu5dof_demo_plan: target/path, time-optimal within the drives' limits).
--machine PROGRAM runs a CAM program (an APT CL or CSV file, or a shipped program's name: cone_frustum,
freeform_finish) on the simulator (upu5dof_demo_machine: planned as `upu5dof machine` plans it, sent on
controller/joint_trajectory; no inverse node) with the forward node, prints the cycle time, the executed contour
error and the peak efforts, and stops when it is done (exit 0). An unreadable program is refused before anything
starts: one line on stderr, exit 2.

Each topic has exactly one publishing node (SETPOINT_REMAPS, SIM_REMAPS). Arguments after --ros-args go to every
node (remaps, namespaces, log levels). Children run in sessions of their own with a parent-death signal, so none
outlives the launcher; SIGINT or SIGTERM stops them all cleanly (SIGTERM, which each node answers by finishing its
callback and exiting; SIGKILL after 5 s).
"""
from __future__ import annotations

import argparse
import ctypes
import json
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import List, Optional, Sequence, Tuple

import yaml

from .config import DYNAMICS_EXAMPLE_NAME, default_params_file

#: Remaps that give each topic exactly one publishing node when the nodes run together: the forward node's
#: markers and platform/joint_states (the machine as measured) keep the plain names; the inverse node's markers (the
#: set-point) and the simulator's (the simulated truth) move under setpoint/ and sim/.
SETPOINT_REMAPS = ["-r", "markers:=setpoint/markers"]
SIM_REMAPS = ["-r", "markers:=sim/markers", "-r", "platform/joint_states:=sim/platform/joint_states"]
#: What --sim adds to the command line of each node (after the parameter file).
SIM_ARGS = {
    "inverse_node": ["-p", "controller.fields:=[positions, velocities, accelerations, effort]",
                     "-p", "controller.time_from_start:=0.05", "-p", "use_sim_time:=true", *SETPOINT_REMAPS],
    "sim_node": ["-p", "sim.publish_clock:=true", *SIM_REMAPS],
    "forward_node": ["-p", "use_sim_time:=true"],
    "demo_node": ["-p", "use_sim_time:=true", "-p", "closed_loop:=true", "-p", "controller.time_from_start:=0.05"],
}
#: --plan: as --sim, with upu5dof_demo_plan (planned paths) in place of the demo trajectory.
PLAN_ARGS = {**{k: v for k, v in SIM_ARGS.items() if k != "demo_node"}, "demo_plan": ["-p", "use_sim_time:=true"]}
#: --machine: the simulator and the forward node of --sim, with upu5dof_demo_machine commanding the simulator itself.
MACHINE_ARGS = {**{k: v for k, v in SIM_ARGS.items() if k in ("sim_node", "forward_node")},
                "demo_machine": ["-p", "use_sim_time:=true"]}

STOP_GRACE_S = 5.0


def _die_with_parent() -> None:
    """preexec_fn: deliver SIGTERM to the child when the launcher dies (Linux prctl PR_SET_PDEATHSIG)."""
    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)
    except OSError:
        pass


#: The console script of each node module (launch/upu5dof.launch.py starts these; this launcher runs the modules).
EXECUTABLES = {"inverse_node": "upu5dof_inverse", "forward_node": "upu5dof_forward", "sim_node": "upu5dof_sim",
               "demo_node": "upu5dof_demo", "demo_plan": "upu5dof_demo_plan", "demo_machine": "upu5dof_demo_machine"}
#: The module each child runs (`python -m`; setup.py's console scripts point at the same modules' main).
MODULES = {"inverse_node": "upu5dof_ros.nodes.inverse.node", "forward_node": "upu5dof_ros.nodes.forward.node",
           "sim_node": "upu5dof_ros.nodes.sim.node", "demo_node": "upu5dof_ros.nodes.demo.targets",
           "demo_plan": "upu5dof_ros.nodes.demo.plan", "demo_machine": "upu5dof_ros.nodes.demo.machine"}
#: What to start: the two nodes; with the demo targets; the closed loop through the simulator; planned paths; a CAM
#: program (launch/upu5dof.launch.py mode:=machine runs nodes/demo_programs.DEFAULT_PROGRAM).
MODES = ("nodes", "demo", "sim", "plan", "machine")


def node_args(mode: str) -> List[Tuple[str, List[str]]]:
    """(node module, its extra --ros-args) of each child in `mode` (one of MODES)."""
    if mode == "sim":
        return [(k, list(v)) for k, v in SIM_ARGS.items()]
    if mode == "plan":
        return [(k, list(v)) for k, v in PLAN_ARGS.items()]
    if mode == "machine":
        return [(k, list(v)) for k, v in MACHINE_ARGS.items()]
    demo = mode == "demo"
    out = [("inverse_node", list(SETPOINT_REMAPS)),
           ("forward_node", ["-r", "joint_states:=actuator/setpoint"] if demo else [])]
    if demo:
        out.append(("demo_node", []))                   # the same geometry as the nodes
    return out


def mode_files(mode: str) -> List[str]:
    """Parameter files that `mode` adds after the user's (the example mass model for the simulator)."""
    return [str(default_params_file(DYNAMICS_EXAMPLE_NAME))] if mode in ("sim", "plan", "machine") else []


def split_ros_args(args: Sequence[str]) -> Tuple[dict, List[Tuple[str, str]]]:
    """The `-p name:=value` (values read as YAML, as ros2 does) and `-r from:=to` pairs of an argument list."""
    params, remaps = {}, []
    for flag, value in zip(args[::2], args[1::2]):
        key, _, text = value.partition(":=")
        if flag == "-p":
            params[key] = yaml.safe_load(text)
        elif flag == "-r":
            remaps.append((key, text))
        else:
            raise ValueError(f"unexpected argument {flag} {value}")
    return params, remaps


def commands(params_file: Optional[str], demo: bool, ros_args: Sequence[str], sim: bool = False,
             plan: bool = False, machine: Optional[str] = None) -> List[List[str]]:
    """Command lines of the child processes (`machine`: the program file of --machine)."""
    mode = "machine" if machine is not None else "plan" if plan else "sim" if sim else "demo" if demo else "nodes"
    files = ([params_file] if params_file else []) + mode_files(mode)
    ros = ["--ros-args"] + [a for f in files for a in ("--params-file", f)] + list(ros_args)
    # The children import the same copy of the package as this launcher (`python -m` would put the working
    # directory first on sys.path, so a launcher installed in a venv and started from a source checkout ran the
    # checkout's nodes, with a kernel cache of their own to compile: 18 s of silence in a fresh demo).
    here = str(Path(__file__).resolve().parent.parent)
    py = [sys.executable, "-c", f"import runpy, sys; sys.path.insert(0, {here!r}); del sys.argv[0]; "
                                f"runpy.run_module(sys.argv[0], run_name='__main__', alter_sys=True)"]
    program = {"demo_machine": ["-p", f"program:={json.dumps(str(machine))}"]} if machine is not None else {}
    return [py + [MODULES[name]] + ros + extra + program.get(name, []) for name, extra in node_args(mode)]


def stop(children: List[subprocess.Popen]) -> None:
    for sig, grace in ((signal.SIGTERM, STOP_GRACE_S), (signal.SIGKILL, 2.0)):
        alive = [c for c in children if c.poll() is None]
        for c in alive:
            c.send_signal(sig)
        deadline = time.monotonic() + grace
        while any(c.poll() is None for c in alive) and time.monotonic() < deadline:
            time.sleep(0.05)


def machine_program(name: str) -> Optional[str]:
    """The file of --machine's program, read once here so that an unreadable one is refused before anything starts
    (one line on stderr; None then)."""
    from .core.machining.program import ProgramError
    from .nodes.demo.programs import program_path, read_named_program
    try:
        read_named_program(name)
        return str(program_path(name).resolve())
    except ProgramError as exc:
        print(f"upu5dof_launch: {exc}", file=sys.stderr, flush=True)
        return None


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ros_args: List[str] = []
    if "--ros-args" in argv:
        k = argv.index("--ros-args")
        argv, ros_args = argv[:k], argv[k + 1:]
    ap = argparse.ArgumentParser(prog="upu5dof_launch", description=__doc__.split("\n\n")[0])
    ap.add_argument("--params-file", help="ROS 2 parameter file (default: the package's msg_config/upu5dof.yaml)")
    mode = ap.add_mutually_exclusive_group()
    mode.add_argument("--demo", action="store_true", help="also run the target generator and print a live summary")
    mode.add_argument("--sim", action="store_true", help="close the loop through upu5dof_sim (see above)")
    mode.add_argument("--plan", action="store_true", help="as --sim, executing time-optimal plans along the example "
                                                          "path (upu5dof_demo_plan)")
    mode.add_argument("--machine", metavar="PROGRAM", help="the simulator runs a CAM program (APT CL or CSV file, or a "
                      "shipped program's name: cone_frustum, freeform_finish) and reports how it went; stops when "
                      "it is done")
    ap.add_argument("--duration", type=float, help="stop after this many seconds (default: run until Ctrl-C)")
    args = ap.parse_args(argv)
    default = default_params_file()
    params = args.params_file or (str(default) if default else None)
    program = None
    if args.machine is not None:
        program = machine_program(args.machine)
        if program is None:
            return 2
    stopping = {"why": None}

    def on_signal(signum, _frame):
        stopping["why"] = signal.Signals(signum).name

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    children = [subprocess.Popen(cmd, start_new_session=True, preexec_fn=_die_with_parent)
                for cmd in commands(params, args.demo, ros_args, args.sim, args.plan, program)]
    print(f"upu5dof_launch: started {len(children)} processes (pids {' '.join(str(c.pid) for c in children)}), "
          f"parameters from {params}", flush=True)
    deadline = None if args.duration is None else time.monotonic() + args.duration
    code = 0
    try:
        while stopping["why"] is None:
            dead = [c for c in children if c.poll() is not None]
            if program is not None and dead == [children[-1]] and dead[0].returncode == 0:
                stopping["why"] = "program done"            # upu5dof_demo_machine has reported and exited
                break
            if dead:
                print(f"upu5dof_launch: process {dead[0].pid} exited with {dead[0].returncode}; stopping", flush=True)
                code = 1
                break
            if deadline is not None and time.monotonic() >= deadline:
                stopping["why"] = "duration"
            time.sleep(0.1)
    finally:
        stop(children)
    print(f"upu5dof_launch: stopped ({stopping['why'] or 'child exit'})", flush=True)
    return code


if __name__ == "__main__":
    sys.exit(main())
