"""Nothing compiles after the warm-up: `python -m upu5dof_ros.warm` into a fresh numba cache (a process of its
own), then what the nodes, the simulator, the planner and the jog run (test/warm_workload.py, a second process):
the compiled files (*.nbc, one per specialisation) must be the same set before and after. A new kernel entry point
without its signature registered (kernels.jit.warm_with), or called with an argument type its registration does
not name (a read-only or 2-D array, an int for a float), shows here as a new file named after the kernel.

That one is slow (the first compile of every kernel: two minutes on a quiet 2-core machine, unless scripts/test.sh's
copy of its own fresh warm-up is there), bounded by the timeouts below, and skipped when the kernels run interpreted
(UPU5DOF_JIT=0: nothing compiles); the others are fast static checks of the registry."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from upu5dof_ros.core.kernels import jit
from upu5dof_ros.core.warm_up import kernel_modules

ROOT = Path(__file__).resolve().parent.parent


def _run(args, env, timeout):
    done = subprocess.run([sys.executable, *args], cwd=ROOT, env=env, capture_output=True, text=True,
                          timeout=timeout)
    assert done.returncode == 0, f"{args} failed:\n{done.stdout[-2000:]}\n{done.stderr[-4000:]}"
    return done.stdout


def _compiled(cache: Path) -> set:
    return {str(p.relative_to(cache)) for p in cache.rglob("*.nbc")}


@pytest.mark.slow
@pytest.mark.skipif(not jit.JIT, reason="kernels interpreted: nothing compiles")
@pytest.mark.timeout(1500)
def test_nothing_compiles_after_the_warm_up(tmp_path):
    """scripts/test.sh keeps a copy of the cache its warm-up compiled on a fresh clone (UPU5DOF_WARM_SNAPSHOT): the
    workload runs on a copy of that; without it (a test run by hand), the warm-up runs here into a fresh cache."""
    cache = tmp_path / "numba"
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT), "UPU5DOF_JIT": "1"}
    snapshot = Path(os.environ.get("UPU5DOF_WARM_SNAPSHOT", "/nonexistent")) / Path(jit.CACHE_DIR).name
    if snapshot.is_dir():
        shutil.copytree(snapshot, cache / snapshot.name)
    else:
        out = _run(["-m", "upu5dof_ros.warm"], env, timeout=1200)
        assert "kernels ready" in out
    before = _compiled(cache)
    assert before, "the warm-up wrote no compiled file: is NUMBA_CACHE_DIR honoured?"
    assert "workload done" in _run([str(ROOT / "test" / "warm_workload.py")], env, timeout=280)
    new = sorted(_compiled(cache) - before)
    assert new == [], ("compiled after the warm-up (register these argument types with kernels.jit.warm_with "
                       f"where the kernel is defined): {new}")


@pytest.mark.core
def test_every_entry_point_is_registered_once():
    """Each registered kernel appears once in the registry, with at least one signature, and every registered
    function is a kernel of core.kernels (the registry is filled by importing them)."""
    kernel_modules()
    names = [getattr(fn, "py_func", fn).__qualname__ + "@" + getattr(fn, "py_func", fn).__module__
             for fn, _ in jit.ENTRIES]
    assert len(names) == len(set(names))
    assert all(sigs for _, sigs in jit.ENTRIES)
    assert all(name.split("@")[1].startswith("upu5dof_ros.core.kernels.") for name in names)


@pytest.mark.core
def test_warm_with_refuses_a_signature_that_is_not_types():
    with pytest.raises(TypeError, match="tuples of argument types"):
        jit.warm_with([jit.A1])
    with pytest.raises(TypeError, match="tuples of argument types"):
        jit.warm_with((1.0,))


def _called_kernels() -> set:
    """(module, function) of every core.kernels function that core/ (outside kernels/) calls from Python, found in
    the source: `from .kernels import m as k` then `k.f(...)`, and `from .kernels.m import f` then `f(...)`."""
    import ast
    core = ROOT / "upu5dof_ros" / "core"
    found = set()
    for path in core.rglob("*.py"):
        if "kernels" in path.relative_to(core).parts:
            continue
        tree = ast.parse(path.read_text())
        modules, names = {}, {}
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[-1] == "kernels":
                for a in node.names:
                    modules[a.asname or a.name] = a.name
            elif isinstance(node, ast.ImportFrom) and node.module and ".kernels." in "." + node.module:
                mod = node.module.split(".")[-1]
                for a in node.names:
                    names[a.asname or a.name] = (mod, a.name)
        for node in ast.walk(tree):
            if not isinstance(node, ast.Call):
                continue
            f = node.func
            if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id in modules:
                found.add((modules[f.value.id], f.attr))
            elif isinstance(f, ast.Name) and f.id in names:
                found.add(names[f.id])
    return found


def _kernels() -> set:
    """(module, function) of every function decorated @kernel or @batch_kernel in core/kernels/."""
    import ast
    out = set()
    for path in (ROOT / "upu5dof_ros" / "core" / "kernels").glob("*.py"):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.FunctionDef) and any(isinstance(d, ast.Name) and d.id in ("kernel", "batch_kernel")
                                                         for d in node.decorator_list):
                out.add((path.stem, node.name))
    return out


@pytest.mark.core
def test_every_kernel_core_calls_is_registered():
    """The static half of the check above (fast, also interpreted): each kernel core/ calls from Python is
    registered for the warm-up (a new entry point without @warm_with fails here, naming it)."""
    import importlib
    kernel_modules()
    registered = {getattr(fn, "py_func", fn) for fn, _ in jit.ENTRIES}
    called = _called_kernels() & _kernels()
    assert len(called) > 30                                   # the finder finds them (45 at writing)
    missing = []
    for mod, name in sorted(called):
        fn = getattr(importlib.import_module(f"upu5dof_ros.core.kernels.{mod}"), name)
        if getattr(fn, "py_func", fn) not in registered:
            missing.append(f"{mod}.{name}")
    assert missing == []
