"""The package's shape, held (docs/architecture.md): imports run one way through the layers, nothing outside core/
reads the kernels, no two modules import each other (directly or through others), and no source file is over 400 lines.

The import graph is built from the source with ast (every import statement, also those inside functions), so the
test does not depend on what happens to be imported at run time."""
import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "upu5dof_ros"
MAX_LINES = 400

#: The layers, lowest first: a module may import its own layer and those below it, never one above.
LAYERS = {"core": 0, "config": 1, "parameter_table": 1, "analysis": 2, "sim": 2, "description": 2, "sweep": 2,
          "recording": 2, "nodes": 3}
TOP = 4          # the commands: cli*.py, launch.py, warm.py, parameters_doc.py


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def modules() -> dict:
    return {module_name(p): p for p in PACKAGE.rglob("*.py") if "__pycache__" not in p.parts}


def imports_of(name: str, path: Path, known: dict) -> set:
    """The package modules that `name` imports (a `from pkg import mod` counts as importing pkg.mod)."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[:len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        else:
            continue
        for target in targets:
            while target not in known and "." in target:
                target = target.rsplit(".", 1)[0]
            if target in known and target != name and target.startswith("upu5dof_ros."):
                out.add(target)
    return out


def graph() -> dict:
    known = modules()
    return {name: imports_of(name, path, known) for name, path in known.items()}


def layer(name: str) -> int:
    parts = name.split(".")
    return LAYERS.get(parts[1], TOP) if len(parts) > 1 else TOP


def cycles(g: dict) -> list:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, found, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))
    for v in sorted(g):
        if v not in index:
            visit(v)
    return found


def test_no_import_circle():
    assert cycles(graph()) == []


def test_the_cycle_finder_finds_one():
    """The check above can fail: a two-module and a three-module circle are found, a chain is not."""
    assert cycles({"a": {"b"}, "b": {"a"}, "c": set()}) == [["a", "b"]]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": {"c"}, "c": set()}) == []


def test_imports_run_down_the_layers():
    upward = [f"{m} -> {t}" for m, targets in graph().items() for t in targets if layer(t) > layer(m)]
    assert upward == []


def test_only_core_reads_the_kernels():
    outside = [f"{m} -> {t}" for m, targets in graph().items() for t in targets
               if t.startswith("upu5dof_ros.core.kernels") and not m.startswith("upu5dof_ros.core")]
    assert outside == []


def test_the_graph_sees_relative_and_function_level_imports(tmp_path):
    """imports_of resolves `from ..x import y` and an import inside a function (what the checks above rely on)."""
    src = tmp_path / "m.py"
    src.write_text("from ..core.kernels import layout\n\ndef f():\n    from ..config import Settings\n")
    known = {"upu5dof_ros.nodes.m": src, "upu5dof_ros.core.kernels.layout": src, "upu5dof_ros.config": src,
             "upu5dof_ros.core.kernels": src, "upu5dof_ros.core": src}
    assert imports_of("upu5dof_ros.nodes.m", src, known) == {"upu5dof_ros.core.kernels.layout", "upu5dof_ros.config"}


@pytest.mark.parametrize("folder", ["upu5dof_ros", "test", "benchmarks", "launch", "scripts"])
def test_no_source_file_is_over_400_lines(folder):
    long = [f"{p.relative_to(ROOT)}: {n}" for p in (ROOT / folder).rglob("*.py") if "__pycache__" not in p.parts
            and (n := len(p.read_text().splitlines())) > MAX_LINES]
    assert long == []
