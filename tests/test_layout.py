"""The package's layout: no import cycle among vibro's modules, counting imports inside functions.

Imports under ``if TYPE_CHECKING:`` are annotations only, never run, and are not counted.
Importing ``vibro.a.b`` runs the package ``vibro.a`` first, so that counts as an import of it
too (all but ``vibro`` itself, which a caller has always imported before any of its modules).
"""

import ast
from pathlib import Path

import vibro

ROOT = Path(vibro.__file__).parent


def _module_name(path: Path) -> str:
    parts = path.relative_to(ROOT.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path, modules: set[str]) -> set[str]:
    """The vibro modules that ``path`` imports anywhere in its body (functions included)."""
    found = set()
    package = _module_name(path) if path.name == "__init__.py" else _module_name(path).rpartition(".")[0]
    for node in _runtime_nodes(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + [base])
            # ``from pkg import name`` imports pkg.name when that is a module, else pkg
            found |= {f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names}
    return {p for m in found if m in modules for p in _with_packages(m) if p in modules}


def _with_packages(module: str) -> list[str]:
    """``module`` and the packages importing it runs: vibro.a.b -> [vibro.a.b, vibro.a]."""
    parts = module.split(".")
    return [".".join(parts[:k]) for k in range(len(parts), 1, -1)]


def _runtime_nodes(tree: ast.AST):
    """Every node of ``tree`` but those under ``if TYPE_CHECKING:``."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and ast.unparse(node.test) in ("TYPE_CHECKING", "typing.TYPE_CHECKING"):
            yield from (n for child in node.orelse for n in [child, *_runtime_nodes(child)])
            continue
        yield node
        yield from _runtime_nodes(node)


def import_graph() -> dict[str, set[str]]:
    paths = sorted(ROOT.rglob("*.py"))
    modules = {_module_name(p) for p in paths}
    return {_module_name(p): _imports(p, modules) - {_module_name(p)} for p in paths}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return found


def test_the_cycle_finder_finds_a_cycle():
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def test_no_import_cycles():
    graph = import_graph()
    assert len(graph) > 30  # every module was read
    assert cycles(graph) == []


def test_a_module_import_counts_its_packages():
    assert _with_packages("vibro.engines.mujoco.options") == [
        "vibro.engines.mujoco.options",
        "vibro.engines.mujoco",
        "vibro.engines",
    ]


def test_subpackages_import_nothing():
    """A subpackage's ``__init__`` is its docstring: importing any of its modules runs nothing else
    (the public API is ``vibro/__init__.py`` alone)."""
    inits = [p for p in ROOT.rglob("__init__.py") if p.parent != ROOT]
    assert len(inits) >= 8
    for init in inits:
        body = ast.parse(init.read_text()).body
        assert all(isinstance(node, ast.Expr) for node in body), init
