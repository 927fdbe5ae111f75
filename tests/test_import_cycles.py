"""No import cycles between the project's modules, counting imports inside functions (a cycle
closed by a deferred import is still a cycle: the two modules cannot be understood apart).

The graph is read with ``ast`` from the source, module by module: ``model``, ``service``, the
client SDK (``graingrasp_client``) and ``bench``. Imports under ``if TYPE_CHECKING:`` are left
out (they never run). ``from pkg import name`` is an edge to ``pkg.name`` where that is a module,
else to ``pkg``.
"""

from __future__ import annotations

import ast
from pathlib import Path

from tests.harness import REPO

ROOTS = {
    "model": REPO / "model",
    "service": REPO / "service",
    "graingrasp_client": REPO / "clients" / "python" / "graingrasp_client",
    "bench": REPO / "bench",
}


def project_modules() -> dict[str, Path]:
    mods = {}
    for pkg, root in ROOTS.items():
        for f in root.rglob("*.py"):
            parts = [pkg, *f.relative_to(root).with_suffix("").parts]
            if parts[-1] == "__init__":
                parts = parts[:-1]
            mods[".".join(parts)] = f
    return mods


def _imported(module: str, node: ast.Import | ast.ImportFrom, mods: dict[str, Path]) -> list[str]:
    if isinstance(node, ast.Import):
        return [a.name for a in node.names]
    base = node.module or ""
    if node.level:
        package = module if mods[module].name == "__init__.py" else module.rpartition(".")[0]
        for _ in range(node.level - 1):
            package = package.rpartition(".")[0]
        base = f"{package}.{base}" if base else package
    return [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in node.names]


def import_graph(mods: dict[str, Path]) -> dict[str, set[str]]:
    """module -> the project modules it imports (anywhere in its source but TYPE_CHECKING blocks)."""
    graph = {}
    for module, path in mods.items():
        tree = ast.parse(path.read_text(), filename=str(path))
        typing_only = {
            id(n)
            for block in ast.walk(tree)
            if isinstance(block, ast.If) and "TYPE_CHECKING" in ast.unparse(block.test)
            for n in ast.walk(block)
        }
        deps = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)) and id(node) not in typing_only:
                for name in _imported(module, node, mods):
                    while name not in mods and "." in name:  # an attribute of a module: that module
                        name = name.rpartition(".")[0]
                    if name in mods and name != module:
                        deps.add(name)
        graph[module] = deps
    return graph


def cycles(graph: dict[str, set[str]]) -> list[set[str]]:
    """The strongly connected components of more than one module (Tarjan, iterative)."""
    index, low, on_stack, stack, out = {}, {}, set(), [], []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = set()
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        comp.add(w)
                        if w == v:
                            break
                    if len(comp) > 1:
                        out.append(comp)
    return out


def test_the_cycle_finder_finds_a_cycle_closed_inside_a_function():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert cycles(graph) == [{"a", "b", "c"}]
    mods = {"p": Path("p/__init__.py"), "p.x": Path("p/x.py"), "p.y": Path("p/y.py")}
    source = "def f():\n    from .y import thing\n"
    node = next(n for n in ast.walk(ast.parse(source)) if isinstance(n, ast.ImportFrom))
    assert _imported("p.x", node, mods) == ["p.y"]  # a name in p.y: an edge to p.y


def test_the_project_has_no_import_cycles():
    mods = project_modules()
    assert len(mods) > 150 and "model.hand.topology" in mods
    found = cycles(import_graph(mods))
    assert not found, f"import cycles: {[sorted(c) for c in found]}"


def test_model_never_imports_the_service_and_the_sdk_imports_neither():
    graph = import_graph(project_modules())
    for module, deps in graph.items():
        if module.startswith("model"):
            assert not [d for d in deps if d.startswith(("service", "bench"))], module
        if module.startswith("graingrasp_client"):
            assert not [d for d in deps if d.startswith(("model", "service", "bench"))], module


def test_the_parts_the_pipeline_is_made_of_never_import_it():
    """The pipeline composes the learned parts, DCoG and the geometry; none of those reaches back
    up into it (the data engine and the benchmark drive a pipeline, so they may)."""
    graph = import_graph(project_modules())
    parts = ("model.completion", "model.dcog", "model.contact", "model.cvae", "model.classifier", "model.hand")
    for module, deps in graph.items():
        if module.startswith(parts):
            assert "model.pipeline" not in deps and "model.ranking" not in deps, module
