"""The private attributes the package relies on (nodes/common/private_apis.py), pinned to the versions they were checked
on: when rclpy or Python changes, these fail with what to re-check. And rclpy's RCLError, which is not imported
by name: the nodes catch RuntimeError, its base."""
import os
import re
import sys
from concurrent.futures import ProcessPoolExecutor
from importlib.metadata import version
from multiprocessing import get_context
from pathlib import Path

import pytest
import rclpy
from rclpy.exceptions import InvalidParameterTypeException
from rclpy.parameter import Parameter

from upu5dof_ros.nodes.common import ros_params
from upu5dof_ros.nodes.common.private_apis import parameter_overrides, worker_processes
from upu5dof_ros.nodes.common.runner import run_node

ROOT = Path(__file__).resolve().parent.parent
#: The rclpy releases on which Node._parameter_overrides was read (rclpy/node.py: a dict name -> Parameter).
RCLPY_CHECKED = {"7.1.6"}
#: The Python versions whose ProcessPoolExecutor._processes is a dict pid -> Process (3.14 adds terminate_workers()).
PYTHON_CHECKED = {(3, 10), (3, 11), (3, 12), (3, 13)}


@pytest.fixture
def ros():
    rclpy.init()
    yield
    rclpy.try_shutdown()


def test_the_pinned_rclpy_is_the_one_checked():
    pinned = re.search(r"^ros-jazzy-rclpy\S*==(\S+)", (ROOT / "requirements.txt").read_text(), re.M).group(1)
    installed = version("ros-jazzy-rclpy")
    assert installed == pinned, f"ros-jazzy-rclpy {installed} is installed, requirements.txt pins {pinned}"
    assert pinned in RCLPY_CHECKED, (
        f"rclpy {pinned}: nodes/common/private_apis.parameter_overrides reads Node._parameter_overrides, checked on "
        f"{sorted(RCLPY_CHECKED)}; read rclpy/node.py of {pinned} (or use a public getter if it has one now), "
        "then add the version to RCLPY_CHECKED")


def test_parameter_overrides_are_what_the_node_was_given(ros):
    node = rclpy.create_node("upu5dof_private_api_test", parameter_overrides=[Parameter("a", value=1)],
                             cli_args=["--ros-args", "-p", "b:=2.5"])
    try:
        got = parameter_overrides(node)
        assert {n: p.value for n, p in got.items()} == {"a": 1, "b": 2.5}
        got.clear()                                           # a copy: the node's own stay
        assert set(parameter_overrides(node)) == {"a", "b"}
    finally:
        node.destroy_node()


def test_declare_takes_an_integer_for_a_double_and_refuses_a_wrong_type(ros):
    node = rclpy.create_node("upu5dof_private_api_test", parameter_overrides=[
        Parameter("geometry.base_side", value=2), Parameter("limits.max_condition", value=500.0)])
    try:
        settings = ros_params.declare(node)
        side = node.get_parameter("geometry.base_side")
        assert side.type_ == Parameter.Type.DOUBLE and side.value == 2.0
        assert node.get_parameter("limits.max_condition").value == 500.0
        assert settings.geometry.base_side == 2.0
    finally:
        node.destroy_node()
    node = rclpy.create_node("upu5dof_private_api_test", parameter_overrides=[
        Parameter("geometry.base_side", value="wide")])
    try:
        with pytest.raises(InvalidParameterTypeException, match="geometry.base_side"):
            ros_params.declare(node)
    finally:
        node.destroy_node()


def test_worker_processes_are_the_pools_workers():
    assert sys.version_info[:2] in PYTHON_CHECKED, (
        f"Python {sys.version_info[:2]}: nodes/common/private_apis.worker_processes reads "
        f"ProcessPoolExecutor._processes, checked on {sorted(PYTHON_CHECKED)}; on 3.14 and later use "
        "pool.terminate_workers() in nodes/inverse/path_worker.py")
    pool = ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn"))
    try:
        assert worker_processes(pool) == []                   # none before the first submit
        pid = pool.submit(os.getpid).result(timeout=60)
        assert [p.pid for p in worker_processes(pool)] == [pid]
    finally:
        pool.shutdown(wait=True)
    assert worker_processes(pool) == []


@pytest.mark.parametrize("args", [["--ros-args", "-r"], ["--ros-args", "--no-such-flag"]], ids=["rcl", "unknown"])
def test_an_invalid_ros_argument_is_an_error_line_and_exit_2(args, capfd):
    """rclpy raises RCLError or UnknownROSArgsError (its _rclpy_pybind11 names, both RuntimeErrors): the runner
    catches RuntimeError, so the start-up ends with one ERROR line and exit code 2, never a traceback."""
    started = []
    assert run_node(lambda: started.append(1), ["upu5dof_inverse", *args]) == 2
    assert started == []
    err = capfd.readouterr().err
    assert "invalid configuration" in err and "Traceback" not in err, err
    rclpy.init()                                              # the failed init left nothing behind
    rclpy.shutdown()
