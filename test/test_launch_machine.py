"""upu5dof_launch --machine PROGRAM (DEMO=machining): the simulator runs a CAM program planned as `upu5dof machine`
plans it, and the demo prints the cycle time, the executed contour error (the simulator's joint states through the
tool FK, against the programmed polyline) and the drives' peak efforts; an unreadable program is refused before
anything starts. Real processes, bounded waits on the printed lines (no fixed sleeps), every child ended by its pid.

Measured (2026-12-25, a 2-core machine at a load of 8-15, the simulator at 2x real time, while the planner was being
changed): the cone frustum executed with a contour error of 9.84-9.95 um max, 5.47-5.60 um RMS in five runs, against
the plan's own 9.85-9.86 um and the 10 um tolerance (the servo with the plan's efforts as feed-forward adds < 0.1 um);
its cycle time 7 ms over the plan's (21.869 s against 21.862 s, at a 9 ms resolution). The square below: 7.75-9.54 um
max (sampled at the joint states), 0.45-0.79 um RMS. The launch tests run the simulator at sim.real_time_factor 2
(simulated time is what they measure; each takes 30-55 s)."""
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_launch import Launch, wait_gone

ROOT = Path(__file__).resolve().parent.parent
#: The executed contour error may exceed the tolerance (10 um) by at most this (m): the servo's share, measured
#: below 0.1 um, with margin.
TRACKING_MARGIN = 2e-6
#: The cycle time (the plan's duration plus how late the executed tip is in position at the last point) is measured
#: on the joint states (100 Hz of simulated time, up to 40 ms apart when the simulator catches up): the tip got there
#: after the state before, which the demo prints (-N ms). It matches the plan within that and this (s: the servo's
#: lag, a few ms).
CYCLE_SLACK = 0.005
FAST = ["--ros-args", "-p", "sim.real_time_factor:=2.0"]

#: A 10 mm square at 10 mm/s in the part frame (CSV: metres and m/s; the first point reached by a rapid).
SQUARE_CSV = """x,y,z,i,j,k,feed
0.120,0.000,0.000,0,0,1,0
0.130,0.000,0.000,0,0,1,0.01
0.130,0.010,0.000,0,0,1,0.01
0.120,0.010,0.000,0,0,1,0.01
0.120,0.000,0.000,0,0,1,0.01
"""


def planned_duration(path: Path) -> float:
    """The duration `upu5dof machine` plans for the program with the demo's configuration (the default parameters
    and the example mass model: launch.mode_files)."""
    from upu5dof_ros.config import DYNAMICS_EXAMPLE_NAME, default_params_file, load_settings
    from upu5dof_ros.core.clearance import check_for
    from upu5dof_ros.core.machining.plan import plan_program
    from upu5dof_ros.core.machining.program import read_program
    s = load_settings(default_params_file(DYNAMICS_EXAMPLE_NAME))
    return plan_program(s.geometry, s.limits, s.actuator_limits, s.mass, s.bodies.tool, s.bodies.workpiece,
                        read_program(path), s.plan_rate, clearance=check_for(s)).duration


def run_machine(program: str, timeout: float) -> tuple:
    """Launch --machine `program`, wait (bounded) until it reports and stops by itself; (exit code, output)."""
    run = Launch("--machine", program, "--duration", str(timeout), *FAST)
    try:
        mt = run.wait_for(r"pids ([\d ]+)\)", 30)
        assert mt, run.output()
        pids = [int(p) for p in mt.group(1).split()]
        assert len(pids) == 3                                   # the simulator, the forward node, the demo
        assert run.wait_for(r"upu5dof_launch: stopped", timeout + 10), run.output()[-4000:]
        code = run.finish(timeout=30)
    finally:
        if run.proc.poll() is None:
            run.proc.terminate()
            run.finish(timeout=30)
    assert wait_gone(pids) == [], "child processes outlived the launcher"
    return code, run.output()


def figures(out: str) -> dict:
    """The demo's printed figures."""
    mt = re.search(r"machining: cycle time ([\d.]+) s \(-(\d+) ms\) \(planned ([\d.]+) s;", out)
    ce = re.search(r"machining: executed contour error max ([\d.naif]+) um, RMS ([\d.naif]+) um \(tolerance "
                   r"([\d.]+) um, planned max ([\d.]+) um\) over (\d+) joint states", out)
    ef = re.search(r"machining: peak effort \[[\d ]+\] N, N m = \[([\d% ]+)\] of the limits \(planned \[([\d% ]+)\]\); "
                   r"no drive saturated; no stop hit", out)
    assert mt and ce and ef, out[-4000:]
    return {"cycle": float(mt.group(1)), "resolution": 1e-3 * int(mt.group(2)), "planned": float(mt.group(3)),
            "max": float(ce.group(1)) * 1e-6,
            "rms": float(ce.group(2)) * 1e-6, "tolerance": float(ce.group(3)) * 1e-6,
            "planned_max": float(ce.group(4)) * 1e-6, "states": int(ce.group(5)),
            "use": [int(u.rstrip("%")) for u in ef.group(1).split()],
            "planned_use": [int(u.rstrip("%")) for u in ef.group(2).split()]}


def check_run(out: str, program: Path) -> dict:
    f = figures(out)
    assert "stopped (program done)" in out and "simulation stopped" not in out
    assert f["planned"] == pytest.approx(planned_duration(program), abs=1e-3)     # the plan `upu5dof machine` makes
    assert f["cycle"] - f["resolution"] - CYCLE_SLACK <= f["planned"] <= f["cycle"] + CYCLE_SLACK, f
    assert f["resolution"] <= 0.05, f                                  # at most the simulator's catch-up (40 ms)
    assert math.isfinite(f["max"]) and math.isfinite(f["rms"]) and 0.0 < f["rms"] <= f["max"], f
    assert f["tolerance"] == pytest.approx(1e-5) and f["planned_max"] <= f["tolerance"] * (1 + 1e-9), f
    assert f["max"] <= f["tolerance"] + TRACKING_MARGIN, f
    assert f["states"] >= 0.5 * 100 * f["planned"], f                 # most of the 100 Hz joint states were seen
    assert all(0 < u < 100 for u in f["use"]), f
    assert all(abs(u - p) <= 5 for u, p in zip(f["use"], f["planned_use"])), f    # the plan's efforts, executed
    return f


@pytest.mark.slow
def test_machine_launch_runs_the_cone_frustum_within_the_tolerance():
    code, out = run_machine("cone_frustum", 150)
    assert code == 0, out[-4000:]
    f = check_run(out, ROOT / "docs" / "programs" / "cone_frustum.apt")
    assert 20.0 < f["planned"] < 24.0, f                              # 354 mm at 1000 mm/min: 21.25 s at the feed
    assert "demo: the simulated machine runs" in out and "cone_frustum.apt" in out


@pytest.mark.slow
def test_machine_launch_runs_a_csv_program(tmp_path):
    path = tmp_path / "square.csv"
    path.write_text(SQUARE_CSV)
    code, out = run_machine(str(path), 120)
    assert code == 0, out[-4000:]
    f = check_run(out, path)
    assert 4.0 < f["planned"] < 10.0, f                               # 40 mm at 10 mm/s, four stops or corners


def launch_refusal(*args):
    r = subprocess.run([sys.executable, "-m", "upu5dof_ros.launch", "--machine", *args], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, (r.returncode, r.stderr)
    assert "started" not in r.stdout, r.stdout                         # nothing was started
    return lines[0]


def test_a_missing_program_is_refused_before_anything_starts(tmp_path):
    line = launch_refusal(str(tmp_path / "missing.apt"))
    assert line.startswith("upu5dof_launch: ") and "missing.apt" in line and "cannot read the program" in line
    line = launch_refusal("no_such_program")
    assert "no shipped program" in line and "cone_frustum" in line and "freeform_finish" in line


@pytest.mark.parametrize("name, text, where, reason", [
    ("bad.apt", "UNITS/MM\nGOTO/100,0,0\nGOTO/110,0,abc\n", ":3:", "not a number"),
    ("bad.csv", "0.12,0,0,0,0,1,0.01\n0.13,0,0,0,0,0,0.01\n", ":2:", "is zero"),
])
def test_a_bad_program_line_is_refused_with_its_line(tmp_path, name, text, where, reason):
    path = tmp_path / name
    path.write_text(text)
    line = launch_refusal(str(path))
    assert f"{name}{where}" in line and reason in line, line


def test_distance_to_polyline_against_constructed_points():
    """Points built at a known distance: off a planar zig-zag along the plane's normal (their foot on a segment),
    beyond the ends (the distance to the end point), and on a zero-length segment's point."""
    from upu5dof_ros.nodes.demo.machine import distance_to_polyline
    rng = np.random.default_rng(7)
    V = np.array([[0.0, 0.0, 0.0], [1.0, 0.5, 0.0], [1.0, 0.5, 0.0], [2.0, -0.5, 0.0], [3.0, 0.0, 0.0]])
    for _ in range(50):
        k = rng.choice([0, 2, 3])
        u, d = rng.uniform(0.0, 1.0), rng.uniform(-0.2, 0.2)
        p = V[k] + u * (V[k + 1] - V[k]) + [0.0, 0.0, d]
        assert distance_to_polyline(p[None], V)[0] == pytest.approx(abs(d), abs=1e-12)
    beyond = np.array([[-0.3, -0.4, 0.0], [3.0 + 0.6, 0.0, 0.8]])
    assert np.allclose(distance_to_polyline(beyond, V), [0.5, 1.0])
    assert distance_to_polyline(np.array([[5.0, 5.0, 5.0]]), np.array([[5.0, 5.0, 4.0], [5.0, 5.0, 4.0]]))[0] == 1.0


def test_shipped_programs_are_found_in_a_checkout_and_in_an_install(tmp_path, monkeypatch):
    """By name in the checkout (docs/programs/) and, where the checkout has none, under an install's
    share/upu5dof_ros/programs/ (setup.py's data_files put them there: checked too)."""
    import runpy

    import setuptools

    from upu5dof_ros.nodes.demo import programs as demo_programs
    assert demo_programs.program_path("cone_frustum") == ROOT / "docs" / "programs" / "cone_frustum.apt"
    assert demo_programs.program_path("freeform_finish.apt").is_file()
    assert demo_programs.program_path("docs/programs/x.apt") == Path("docs/programs/x.apt")   # a path: as given
    share = tmp_path / "share" / "upu5dof_ros"
    (share / "programs").mkdir(parents=True)
    (share / "programs" / "cone_frustum.apt").write_text("GOTO/0,0,0\nGOTO/1,0,0\n")
    monkeypatch.setattr(demo_programs, "params_file_candidates", lambda: [share / "msg_config" / "upu5dof.yaml"])
    assert demo_programs.program_path("cone_frustum") == share / "programs" / "cone_frustum.apt"
    seen = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kw: seen.update(kw))
    monkeypatch.chdir(ROOT)
    runpy.run_path(str(ROOT / "setup.py"), run_name="__main__")
    files = dict(seen["data_files"])
    assert sorted(files["share/upu5dof_ros/programs"]) == ["docs/programs/cone_frustum.apt",
                                                           "docs/programs/freeform_finish.apt"]
    assert "upu5dof_demo_machine = upu5dof_ros.nodes.demo.machine:main" in seen["entry_points"]["console_scripts"]


def test_machine_mode_starts_the_simulator_the_forward_node_and_the_demo():
    """No inverse node: the demo is the one publisher on controller/joint_trajectory; the program's file goes to
    the demo only, as a YAML string (any path)."""
    from upu5dof_ros.launch import EXECUTABLES, MODES, commands, node_args, split_ros_args
    assert "machine" in MODES and EXECUTABLES["demo_machine"] == "upu5dof_demo_machine"
    assert [name for name, _ in node_args("machine")] == ["sim_node", "forward_node", "demo_machine"]
    cmds = commands("/tmp/machine.yaml", False, [], machine="/tmp/a b:c.apt")
    modules = [c[c.index("--ros-args") - 1] for c in cmds]
    assert modules == ["upu5dof_ros.nodes.sim.node", "upu5dof_ros.nodes.forward.node", "upu5dof_ros.nodes.demo.machine"]
    for cmd in cmds:
        params, _ = split_ros_args(cmd[cmd.index("--ros-args") + 1:][2 * 2:])   # after the two parameter files
        assert params.get("sim.publish_clock" if cmd is cmds[0] else "use_sim_time") is True
        assert params.get("program") == ("/tmp/a b:c.apt" if cmd is cmds[-1] else None)


def test_the_launch_file_starts_the_machine_mode(monkeypatch):
    """launch/upu5dof.launch.py mode:=machine (a full ROS install): the same three executables, parameter files and
    overrides as node_args("machine"), and the demo the launch argument `program` (by default
    nodes/demo_programs.DEFAULT_PROGRAM)."""
    import importlib.util
    import types

    from test_launch import _stub_launch_modules

    from upu5dof_ros.launch import EXECUTABLES, mode_files, node_args, split_ros_args
    from upu5dof_ros.nodes.demo.programs import DEFAULT_PROGRAM
    _stub_launch_modules(monkeypatch)
    spec = importlib.util.spec_from_file_location("upu5dof_launch_file", ROOT / "launch" / "upu5dof.launch.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    opaque = next(a for a in module.generate_launch_description().args[0] if "function" in a.kwargs)
    declared = {a.args[0]: a.kwargs for a in module.generate_launch_description().args[0]
                if "default_value" in a.kwargs}
    assert declared["program"]["default_value"] == DEFAULT_PROGRAM
    context = types.SimpleNamespace(launch_configurations={"mode": "machine", "params_file": "/tmp/machine.yaml",
                                                           "program": "/tmp/part.apt"})
    nodes = opaque.kwargs["function"](context)
    expected = node_args("machine")
    assert [n.kwargs["executable"] for n in nodes] == [EXECUTABLES[name] for name, _ in expected]
    for node, (name, extra) in zip(nodes, expected):
        overrides, _ = split_ros_args(extra)
        if name == "demo_machine":
            overrides = {**overrides, "program": "/tmp/part.apt"}
        assert node.kwargs["parameters"] == ["/tmp/machine.yaml", *mode_files("machine"), overrides]
