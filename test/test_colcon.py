"""As a ROS user builds it: `colcon build` and `colcon test` in a workspace (colcon from PyPI, requirements.txt).

Regression: `colcon test` fell back to unittest and reported 0 tests; setup.py's test extra names
pytest now, so colcon runs the suite with pytest. Here a quick subset of it, in a temporary workspace.
And the dependencies colcon reads: package.xml's keys, launch and launch_ros among them; setup.py's
install_requires (PyPI names, the runtime set) do not leak into colcon's dependency graph.
"""
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.skipif(shutil.which("colcon") is None, reason="colcon not installed (requirements-test.txt installs it)")
def test_colcon_build_and_test_run_pytest(tmp_path):
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "upu5dof_ros").symlink_to(ROOT)
    env = {**os.environ}

    def colcon(*args):
        return subprocess.run(["colcon", *args], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)

    build = colcon("build", "--packages-select", "upu5dof_ros")
    assert build.returncode == 0, build.stdout + build.stderr
    share = tmp_path / "install" / "upu5dof_ros" / "share" / "upu5dof_ros"
    assert (share / "package.xml").is_file()
    assert (share / "urdf" / "upu5dof.urdf").read_text() == (ROOT / "urdf" / "upu5dof.urdf").read_text()
    assert (share / "rviz" / "upu5dof.rviz").is_file()
    run = colcon("test", "--packages-select", "upu5dof_ros", "--pytest-args", "test/test_config.py",
                 "test/test_packaging.py")
    assert run.returncode == 0, run.stdout + run.stderr
    result = colcon("test-result", "--all")
    m = re.search(r"(\d+) tests, (\d+) errors, (\d+) failures", result.stdout)
    assert m and int(m.group(1)) >= 10 and m.group(2) == m.group(3) == "0", result.stdout


def _workspace(tmp_path):
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "upu5dof_ros").symlink_to(ROOT)
    return tmp_path


@pytest.mark.skipif(shutil.which("colcon") is None, reason="colcon not installed (requirements-test.txt installs it)")
def test_colcon_reads_the_dependencies_of_package_xml(tmp_path):
    ws = _workspace(tmp_path)
    info = subprocess.run(["colcon", "info", "--packages-select", "upu5dof_ros"], cwd=ws, capture_output=True,
                          text=True, timeout=120)
    assert info.returncode == 0, info.stdout + info.stderr
    assert re.search(r"^\s*type: ros\.ament_python$", info.stdout, re.M), info.stdout
    deps = {kind: set(names.split()) for kind, names in re.findall(r"^\s*(build|run|test):(.*)$", info.stdout, re.M)}
    assert {"rclpy", "launch", "launch_ros", "python3-numpy", "std_msgs"} <= deps["run"], deps
    assert "python3-pytest" in deps["test"], deps
    everything = set().union(*deps.values())
    assert [d for d in everything if d.endswith("-pip")] == [], deps
    assert not everything & {"numpy", "toppra", "ruckig", "ros-jazzy-rclpy", "pytest", "pin"}, deps
