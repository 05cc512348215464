"""Packaging as colcon, rosdep and pip see it: package.xml declares every ROS package and Python library the code
imports with keys that rosdistro defines (a missing or unknown one only shows on somebody else's machine), and the
PyPI requirements are two sets, the runtime set (requirements.txt, setup.py's install_requires) and the test set
(requirements-test.txt), that the scripts install as the README says.

rosdep itself cannot run here (no route to rosdistro or to an apt mirror), so the keys are checked against its
documented interface: a key is a package of the ROS distribution (jazzy/distribution.yaml) or a key of the rosdep
database (rosdep/base.yaml, rosdep/python.yaml) with a rule for Ubuntu, Jazzy's platform (docs/dependencies.md)."""
import ast
import importlib.metadata
import os
import re
import runpy
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import setuptools
from test_docs import quick_start_commands

ROOT = Path(__file__).resolve().parent.parent

#: The rosdep keys known to rosdistro that this package may use, with where rosdistro defines them. Source:
#: github.com/ros/rosdistro at commit 8468e88 (2026-08-22): jazzy/distribution.yaml (ROS packages, with the
#: repository and release that provide them) and rosdep/python.yaml (Python keys, with their Ubuntu package).
KNOWN_ROSDISTRO_KEYS = {
    "rclpy": "jazzy: rclpy 7.1.11", "launch": "jazzy: launch 3.4.11", "launch_ros": "jazzy: launch_ros 0.26.12",
    "ament_index_python": "jazzy: ament_index 1.8.4", "tf2_msgs": "jazzy: geometry2 0.36.22",
    **{k: "jazzy: common_interfaces 5.3.8" for k in ("geometry_msgs", "sensor_msgs", "trajectory_msgs",
                                                     "visualization_msgs", "diagnostic_msgs", "std_msgs",
                                                     "std_srvs", "nav_msgs")},
    **{k: "jazzy: rcl_interfaces 2.0.4" for k in ("rosgraph_msgs", "rcl_interfaces", "builtin_interfaces")},
    "pinocchio": "jazzy: pinocchio 4.1.0", "coal": "jazzy: coal 3.0.3",
    **{f"python3-{k}": f"python.yaml, ubuntu: python3-{k}" for k in ("numpy", "yaml", "matplotlib", "scipy",
                                                                      "numba", "tqdm", "pytest", "pytest-timeout")},
}
#: rosdistro keys that resolve to nothing but `pip install` (same source): rosdep runs it with sudo, which Ubuntu
#: 24.04 refuses (PEP 668, externally managed environment), so these take the pip route instead.
PIP_ONLY_KEYS = {"python3-toppra-pip", "python3-rosbags-pip", "python3-yourdfpy-pip", "python3-ruff-pip",
                 "mcap-ros2-support"}
#: Keys once used that rosdistro does not define (rosdep install failed on them).
UNDEFINED_KEYS = {"python3-ruckig-pip", "python3-dask-pip", "python3-distributed-pip", "python3-pymoo-pip",
                  "python3-tqdm-pip", "python3-mcap-pip", "python3-mcap-ros2-support-pip"}

_COMMON = "ros-jazzy-common-interfaces"
#: Every third-party top-level module the package (upu5dof_ros/, launch/) imports: (its rosdep key or None when
#: rosdistro has none that rosdep installs without pip, its PyPI distribution or None when it is not on PyPI).
RUNTIME_MODULES = {
    "rclpy": ("rclpy", "ros-jazzy-rclpy"),
    # rcl_interfaces' three packages come with rclpy from PyPI
    **{m: (m, "ros-jazzy-rclpy") for m in ("builtin_interfaces", "rcl_interfaces", "rosgraph_msgs")},
    "ament_index_python": ("ament_index_python", "ros-jazzy-ament-index-python"),
    **{m: (m, _COMMON) for m in ("geometry_msgs", "sensor_msgs", "trajectory_msgs", "visualization_msgs",
                                 "diagnostic_msgs", "std_msgs", "std_srvs", "nav_msgs")},
    "tf2_msgs": ("tf2_msgs", None),                 # not on PyPI: an optional import (nodes/common/tf_output.py)
    "launch": ("launch", None), "launch_ros": ("launch_ros", None),   # launch/upu5dof.launch.py, not on PyPI
    "numpy": ("python3-numpy", "numpy"), "yaml": ("python3-yaml", "PyYAML"),
    "matplotlib": ("python3-matplotlib", "matplotlib"), "scipy": ("python3-scipy", "scipy"),
    "numba": ("python3-numba", "numba"), "tqdm": ("python3-tqdm", "tqdm"),
    "toppra": (None, "toppra"), "ruckig": (None, "ruckig"), "dask": (None, "dask"),
    "distributed": (None, "distributed"), "pymoo": (None, "pymoo"), "mcap": (None, "mcap"),
    "mcap_ros2": (None, "mcap-ros2-support"),
}
#: Runtime requirements that no import names: what installs the package itself.
RUNTIME_TOOLS = {"setuptools"}
#: Third-party modules only the tests import, and the distribution of each.
TEST_MODULES = {"pytest": "pytest", "pinocchio": "pin", "coal": "coal", "rosbags": "rosbags",
                "yourdfpy": "yourdfpy", "psutil": "psutil"}
#: Test requirements that no import names: the tools scripts/test.sh and the suite run.
TEST_TOOLS = {"ruff", "pytest-timeout", "colcon-common-extensions"}


def normalise(name):
    return re.sub(r"[-_.]+", "-", name).lower()


def requirement_lines(name):
    """The requirement strings of one of our requirements files (comments and blank lines left out)."""
    text = (ROOT / name).read_text(encoding="utf-8")
    return [s for s in (re.sub(r"\s+#.*$|^#.*$", "", line).strip() for line in text.splitlines()) if s]


def requirement_names(name):
    return {normalise(re.match(r"[A-Za-z0-9._-]+", line).group(0)) for line in requirement_lines(name)}


def imported_modules(*folders, files=("*.py",)):
    """Third-party top-level modules imported by the Python files under `folders` (pytest.importorskip included)."""
    names = set()
    for folder in folders:
        for pattern in files:
            for path in (ROOT / folder).rglob(pattern):
                for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
                    if isinstance(node, ast.Import):
                        names |= {a.name.split(".")[0] for a in node.names}
                    elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                        names.add(node.module.split(".")[0])
                    elif (isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "importorskip"
                          and node.args and isinstance(node.args[0], ast.Constant)):
                        names.add(node.args[0].value.split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != "upu5dof_ros"}


def package_keys(*tags):
    root = ET.parse(ROOT / "package.xml").getroot()
    return {e.text.strip() for e in root if e.tag in tags}


def runtime_modules():
    return imported_modules("upu5dof_ros") | imported_modules("launch", files=("*.launch.py",))


ALL_DEPENDS = ("depend", "exec_depend", "test_depend", "build_depend", "buildtool_depend", "build_export_depend",
               "doc_depend")


def test_every_rosdep_key_is_known_to_rosdistro():
    keys = package_keys(*ALL_DEPENDS)
    unknown = keys - set(KNOWN_ROSDISTRO_KEYS)
    assert unknown == set(), f"keys rosdistro does not define: {sorted(unknown)}"
    assert [k for k in keys if k.endswith("-pip")] == []
    assert keys & (PIP_ONLY_KEYS | UNDEFINED_KEYS) == set()
    assert {"launch", "launch_ros"} <= package_keys("exec_depend")      # a regression: they were missing


def test_package_xml_declares_every_import():
    mods = runtime_modules()
    unknown = mods - set(RUNTIME_MODULES)
    assert unknown == set(), f"imports this test does not know (add them to RUNTIME_MODULES): {sorted(unknown)}"
    declared = package_keys("exec_depend", "depend")
    runtime = requirement_names("requirements.txt")
    for m in sorted(mods):
        key, dist = RUNTIME_MODULES[m]
        assert key or dist, m
        assert key is None or key in declared, f"{m}: rosdep key {key} not an exec_depend of package.xml"
        assert dist is None or normalise(dist) in runtime, f"{m}: {dist} not in requirements.txt"
    assert {"std_msgs", "launch_ros", "rclpy", "mcap_ros2"} <= mods   # the scan sees the imports it is meant to see
    # what rosdep does not install takes the pip route: requirements.txt has it
    assert {m for m in mods if RUNTIME_MODULES[m][0] is None} >= {"toppra", "ruckig", "dask", "mcap"}


def test_the_runtime_set_is_what_the_code_imports_and_no_test_package():
    runtime, test = requirement_names("requirements.txt"), requirement_names("requirements-test.txt")
    needed = {normalise(RUNTIME_MODULES[m][1]) for m in runtime_modules() if RUNTIME_MODULES[m][1]}
    assert runtime == needed | RUNTIME_TOOLS, (sorted(runtime - needed - RUNTIME_TOOLS), sorted(needed - runtime))
    assert runtime & test == set(), sorted(runtime & test)
    assert {"pytest", "pin", "ruff", "rosbags", "yourdfpy", "coal"} <= test   # moved out of the runtime set


def test_the_test_set_covers_what_the_tests_use():
    local = {p.stem for p in (ROOT / "test").glob("*.py")}
    mods = imported_modules("test") - local
    unknown = mods - set(RUNTIME_MODULES) - set(TEST_MODULES) - RUNTIME_TOOLS      # setuptools: this file's
    assert unknown == set(), f"test imports in neither set (add them to TEST_MODULES): {sorted(unknown)}"
    assert requirement_names("requirements-test.txt") == {normalise(d) for d in TEST_MODULES.values()} | TEST_TOOLS
    assert {"pytest", "pinocchio", "rosbags"} <= mods


def test_every_requirement_is_pinned():
    for name in ("requirements.txt", "requirements-test.txt"):
        loose = [line for line in requirement_lines(name) if "==" not in line and line != "setuptools>=68"]
        assert loose == [], f"{name}: {loose}"


def test_setup_py_install_requires_is_the_runtime_set(monkeypatch):
    seen = {}
    monkeypatch.setattr(setuptools, "setup", lambda **kw: seen.update(kw))
    monkeypatch.chdir(ROOT)
    runpy.run_path(str(ROOT / "setup.py"), run_name="__main__")
    assert seen["install_requires"] == requirement_lines("requirements.txt")
    assert seen["extras_require"] == {"test": requirement_lines("requirements-test.txt")}
    assert "ros-jazzy-rclpy[fastrtps]==7.1.6" in seen["install_requires"]
    assert "pin==4.1.0" not in seen["install_requires"] and "pin==4.1.0" in seen["extras_require"]["test"]


def _requires_closure(dist):
    todo, seen = [dist], set()
    while todo:
        name = normalise(todo.pop())
        if name in seen:
            continue
        seen.add(name)
        try:
            requires = importlib.metadata.distribution(name).requires or []
        except importlib.metadata.PackageNotFoundError:
            continue
        todo += [re.match(r"[A-Za-z0-9._-]+", r).group(0) for r in requires]
    return seen


def test_the_module_map_matches_the_installed_distributions():
    """Where the distribution is installed (this venv): the module comes from it or from what it requires."""
    provided = {m: {normalise(d) for d in ds} for m, ds in importlib.metadata.packages_distributions().items()}
    checked = 0
    for m, (_, dist) in {**RUNTIME_MODULES, **{m: (None, d) for m, d in TEST_MODULES.items()}}.items():
        if dist is None or m not in provided:
            continue
        assert provided[m] & _requires_closure(dist), f"{m} comes from {provided[m]}, not from {dist}"
        checked += 1
    assert checked >= 15, checked


# --- scripts/venv.sh: which set each command installs, with a stub venv (its python logs what it is asked to do)

def _fake_checkout(tmp_path):
    root = tmp_path / "checkout"
    (root / "scripts").mkdir(parents=True)
    (root / "scripts" / "venv.sh").write_text((ROOT / "scripts" / "venv.sh").read_text())
    for name in ("requirements.txt", "requirements-test.txt", "setup.py", "setup.cfg", "package.xml"):
        (root / name).write_text((ROOT / name).read_text())
    for folder in ("upu5dof_ros", "msg_config", "resource"):
        (root / folder).mkdir()
        (root / folder / "f").write_text(folder)
    (root / ".venv" / "bin").mkdir(parents=True)
    stub = root / ".venv" / "bin" / "python"
    stub.write_text('#!/bin/sh\necho "$*" >> "$UPU5DOF_STUB_LOG"\n')
    stub.chmod(0o755)
    return root


def _source(root, log, test_deps, script='source scripts/venv.sh'):
    env = {**os.environ, "UPU5DOF_STUB_LOG": str(log), "ROS_LOG_DIR": str(root), "ROS_DOMAIN_ID": "44"}
    env.pop("UPU5DOF_TEST_DEPS", None)
    if test_deps is not None:
        env["UPU5DOF_TEST_DEPS"] = test_deps
    log.write_text("")
    run = subprocess.run(["bash", "-c", script], cwd=root, env=env, capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    lines = log.read_text().splitlines()
    installs = [line for line in lines if line.startswith("-m pip install") and " -r " in line]
    return [sorted(Path(w).name for w in re.findall(r"-r (\S+)", line)) for line in installs], lines, run


def test_venv_sh_installs_the_runtime_set_and_tops_it_up_with_the_test_set(tmp_path):
    root, log = _fake_checkout(tmp_path), tmp_path / "log"
    installs, lines, _ = _source(root, log, None)                  # the demo's way: the runtime set only
    assert installs == [["requirements.txt"]]
    assert sum("--no-deps" in line for line in lines) == 1 and any("upu5dof_ros.warm" in line for line in lines)
    installs, lines, _ = _source(root, log, "1")                   # then the test script: the test set alone
    assert installs == [["requirements-test.txt", "requirements.txt"]]      # one pip command, the pins together
    assert not any("--no-deps" in line for line in lines)          # the package is not reinstalled
    assert _source(root, log, "1")[0] == [] and _source(root, log, None)[0] == []     # nothing left to do
    with open(root / "requirements-test.txt", "a") as f:
        f.write("# a changed test set\n")
    assert _source(root, log, "0")[0] == []                        # the demo does not look at the test set
    assert _source(root, log, "1")[0] == [["requirements-test.txt", "requirements.txt"]]
    with open(root / "requirements.txt", "a") as f:
        f.write("# a changed runtime set\n")
    assert _source(root, log, "1")[0] == [["requirements.txt"], ["requirements-test.txt", "requirements.txt"]]


def test_venv_sh_on_a_fresh_venv_with_the_test_set_installs_both(tmp_path):
    root, log = _fake_checkout(tmp_path), tmp_path / "log"
    assert _source(root, log, "1")[0] == [["requirements.txt"], ["requirements-test.txt", "requirements.txt"]]


def test_venv_sh_leaves_an_interactive_shell_options_as_they_were(tmp_path):
    root, log = _fake_checkout(tmp_path), tmp_path / "log"
    # from an interactive shell: a failing command afterwards must not end it, nor an unset variable
    script = 'set +e; source scripts/venv.sh; false; echo "alive $-"; echo "$UNSET_44"; shopt -qo pipefail || echo ok'
    _, _, run = _source(root, log, "1", script=script)
    out = run.stdout.split()
    assert out[0] == "alive" and "e" not in out[1] and "u" not in out[1] and out[-1] == "ok", run.stdout
    _, _, run = _source(root, log, "1", script='set -e; source scripts/venv.sh; echo "opts $-"')
    assert "e" in run.stdout.split()[1], run.stdout          # a script's errexit stays on


def test_the_scripts_choose_their_sets_and_the_test_script_keeps_its_steps():
    demo, test = (ROOT / "scripts" / "demo.sh").read_text(), (ROOT / "scripts" / "test.sh").read_text()
    source = 'source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"'
    assert demo.index("UPU5DOF_TEST_DEPS=0") < demo.index(source)
    assert test.index("export UPU5DOF_TEST_DEPS=1") < test.index(source)
    steps = ["python -m upu5dof_ros.warm", "python -m ruff check .",
             'python -m pytest -q -p no:cacheprovider --timeout=300 test "$@"',
             'UPU5DOF_JIT=0 python -m pytest -q -p no:cacheprovider --timeout=600 -m core test "$@"']
    at = [test.index(s) for s in steps]
    assert at == sorted(at) and test.index(source) < at[0]


def test_ci_runs_the_readme_test_command_and_the_readme_states_both_sets():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    demo_cmd, test_cmd = quick_start_commands(readme)
    assert demo_cmd.startswith("bash scripts/demo.sh") and test_cmd.startswith("bash scripts/test.sh")
    ci = [line for line in (ROOT / ".ci" / "run").read_text().splitlines() if line and not line.startswith("#")]
    assert ci[-1] == test_cmd.split("#")[0].strip()
    quick = readme.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    sizes = re.findall(r"(\d+) MiB", quick)
    assert "requirements-test.txt" in quick and len(sizes) >= 2, sizes
    docs = (ROOT / "docs" / "dependencies.md").read_text(encoding="utf-8")
    assert all(f"{s} MiB" in docs for s in sizes)              # one set of figures in both places


def test_license_file_matches_package_xml():
    license_tag = ET.parse(ROOT / "package.xml").getroot().find("license").text
    assert license_tag == "Apache-2.0"
    assert "Apache License" in (ROOT / "LICENSE").read_text() and "Version 2.0" in (ROOT / "LICENSE").read_text()


def test_a_cold_kernel_cache_is_detected_so_the_first_start_says_it_compiles(tmp_path, monkeypatch):
    """Regression: the first start after an install compiled for ~40 s in silence. kernels_cold() tells
    the nodes to say so first: true for an empty or missing cache folder, false once numba's index files exist."""
    from upu5dof_ros.core.kernels import jit
    from upu5dof_ros.core.backend import kernels_cold
    if not jit.JIT:
        assert kernels_cold() is False                   # interpreted kernels: nothing to compile
        return
    monkeypatch.setattr(jit, "CACHE_DIR", str(tmp_path / "missing"))
    assert kernels_cold() is True
    monkeypatch.setattr(jit, "CACHE_DIR", str(tmp_path))
    assert kernels_cold() is True
    (tmp_path / "kernels_0123").mkdir()                   # numba's layout: a sub-folder per source file
    assert kernels_cold() is True
    (tmp_path / "kernels_0123" / "chains.inverse_chain-38.py311.nbi").write_bytes(b"")
    assert kernels_cold() is False
