"""The layers: ``physics`` at the bottom, ``rl`` and ``controllers`` above it, ``colf_mb`` and
``studies`` on top. Nothing below imports anything above, and no modules of the lower layers
import each other in a cycle. Every import statement counts, at module level or inside a
function, since a deferred import is still a dependency."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
LOWER = ("physics", "rl", "controllers")
UPPER = ("colf_mb", "studies")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


MODULES = {_module_name(p): p for pkg in LOWER + UPPER for p in (ROOT / pkg).rglob("*.py")}


def _imports(name: str, path: Path) -> set[str]:
    """Project modules that ``name`` imports (``from a import b`` names the module ``a.b`` if it
    is one, else ``a``)."""
    found = set()
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[: len(package) - node.level + 1] + ([node.module] if node.module else []))
            for alias in node.names:
                full = f"{base}.{alias.name}"
                found.add(full if full in MODULES else base)
    return {m for m in found if m.split(".")[0] in LOWER + UPPER}


GRAPH = {name: _imports(name, path) for name, path in MODULES.items() if name.split(".")[0] in LOWER}


def test_graph_is_not_empty():
    assert len(GRAPH) > 40 and GRAPH["rl.runner"] >= {"rl.checkpoint", "rl.config"}
    assert "physics.env" in GRAPH["physics"]


def test_lower_layers_import_nothing_above_them():
    upward = {name: sorted(d for d in deps if d.split(".")[0] in UPPER) for name, deps in GRAPH.items()}
    assert {n: d for n, d in upward.items() if d} == {}
    physics_up = {name: sorted(d for d in deps if d.split(".")[0] in ("rl", "controllers"))
                  for name, deps in GRAPH.items() if name.split(".")[0] == "physics"}
    assert {n: d for n, d in physics_up.items() if d} == {}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on_stack, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in graph:
                continue
            if w not in index:
                visit(w)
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
                out.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_cycle_finder_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_lower_layers_have_no_import_cycles():
    assert _cycles(GRAPH) == []
