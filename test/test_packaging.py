"""Packaging as colcon and rosdep see it: package.xml declares every ROS package and Python library the code
imports (a missing one only shows on somebody else's machine)."""
import ast
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: Imported top-level modules that are ROS packages (declared by their own name) or rosdep Python keys.
PYTHON_KEYS = {"numpy": "python3-numpy", "yaml": "python3-yaml", "matplotlib": "python3-matplotlib",
               "scipy": "python3-scipy", "numba": "python3-numba", "toppra": "python3-toppra-pip",
               "ruckig": "python3-ruckig-pip", "dask": "python3-dask-pip", "distributed": "python3-distributed-pip",
               "pymoo": "python3-pymoo-pip", "tqdm": "python3-tqdm-pip", "mcap": "python3-mcap-pip",
               "mcap_ros2": "python3-mcap-ros2-support-pip"}


def imported_modules():
    names = set()
    for path in (ROOT / "upu5dof_ros").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names


def test_package_xml_declares_every_import():
    deps = {e.text for e in ET.parse(ROOT / "package.xml").getroot() if e.tag in ("exec_depend", "depend")}
    mods = imported_modules()
    ros = {m for m in mods if m in ("rclpy", "builtin_interfaces", "rcl_interfaces") or m.endswith(("_msgs", "_srvs"))}
    assert ros - deps == set(), f"ROS packages imported but not declared: {sorted(ros - deps)}"
    python = {PYTHON_KEYS[m] for m in mods if m in PYTHON_KEYS}
    assert python - deps == set(), f"Python libraries imported but not declared: {sorted(python - deps)}"
    assert "std_msgs" in ros                        # the check above sees the imports it is meant to see


def test_license_file_matches_package_xml():
    license_tag = ET.parse(ROOT / "package.xml").getroot().find("license").text
    assert license_tag == "Apache-2.0"
    assert "Apache License" in (ROOT / "LICENSE").read_text() and "Version 2.0" in (ROOT / "LICENSE").read_text()


def test_a_cold_kernel_cache_is_detected_so_the_first_start_says_it_compiles(tmp_path, monkeypatch):
    """Regression (issue 18): the first start after an install compiled for ~40 s in silence. kernels_cold() tells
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
