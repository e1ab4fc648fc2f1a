"""Import hygiene: tasks do not load the hardware adapters or numba, and no module imports cycle."""

import ast
import subprocess
import sys
from pathlib import Path

import activetouch

PACKAGE = Path(activetouch.__file__).parent
HEAVY = ("cv2", "socket", "activetouch.hardware.sim.abb_controller", "numba")


def test_importing_a_task_leaves_opencv_sockets_the_controller_and_numba_out():
    task_modules = sorted(
        f"activetouch.tasks.{p.stem}"
        for p in (PACKAGE / "tasks").glob("*.py")
        if p.stem != "__init__"
    )
    assert "activetouch.tasks.perception" in task_modules
    code = (
        "import importlib, sys\n"
        f"for name in {task_modules!r}:\n"
        "    importlib.import_module(name)\n"
        f"    loaded = [m for m in {HEAVY!r} if m in sys.modules]\n"
        "    if loaded:\n"
        "        sys.exit(f'{name} imports {loaded}')\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr + run.stdout


def module_names() -> dict[str, Path]:
    names = {}
    for path in PACKAGE.rglob("*.py"):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        names[".".join(parts)] = path
    return names


def import_graph(modules: dict[str, Path]) -> dict[str, set[str]]:
    """Module-level imports among activetouch modules, ``TYPE_CHECKING`` blocks included
    (an annotation-only import is still a dependency); imports inside functions are the
    documented way to defer one and are left out."""
    graph = {}
    for name, path in modules.items():
        edges: set[str] = set()

        def visit(body, edges=edges):
            for node in body:
                if isinstance(node, ast.Import):
                    edges.update(a.name for a in node.names if a.name in modules)
                elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                    for a in node.names:
                        full = f"{node.module}.{a.name}"
                        if full in modules:
                            edges.add(full)
                        elif node.module in modules:
                            edges.add(node.module)
                elif isinstance(node, ast.If | ast.Try):
                    visit(node.body)
                    visit(node.orelse)

        visit(ast.parse(path.read_text()).body)
        graph[name] = edges - {name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def connect(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph[v]:
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return found


def test_no_import_cycles():
    assert cycles(import_graph(module_names())) == []


def test_the_cycle_finder_finds_one():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]
