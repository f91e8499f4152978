"""The package's import graph has no circle: every import of every module of vkparallax
(at module level, inside functions and under `if TYPE_CHECKING:` alike -- an import moved
into a function or kept for a hint hides a circle from Python, not from a reader or a type
checker), read statically with ast, module by module. A
circle means two modules that cannot be understood, tested or moved one without the other;
the layering test (tests/test_layers.py) checks the direction of the arrows between rooms,
this one that no arrows close a loop at any depth."""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "vkparallax"


def _name(path: Path) -> str:
    parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    return {_name(p): p for p in sorted(PKG.rglob("*.py")) if "__pycache__" not in p.parts}


def _target(name: str, known: dict[str, Path]) -> str | None:
    """The module of vkparallax that `name` (a dotted name, maybe ending in an attribute)
    is, or the nearest package above it that is one."""
    parts = name.split(".")
    while parts:
        if ".".join(parts) in known:
            return ".".join(parts)
        parts.pop()
    return None


def imports(path: Path, known: dict[str, Path]) -> set[str]:
    """The vkparallax modules one module imports: `import a.b`, `from a import b` (b a
    module, else a), relative or absolute, wherever the statement is."""
    me = _name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join([*base, *([node.module] if node.module else [])])
            else:
                mod = node.module or ""
            names = [f"{mod}.{a.name}" for a in node.names if a.name != "*"] or [mod]
        for n in names:
            t = _target(n, known)
            if t is not None and t != me:
                out.add(t)
    return out


def graph() -> dict[str, set[str]]:
    known = _modules()
    return {name: imports(path, known) for name, path in known.items()}


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """Every strongly connected component of more than one module (Tarjan), each as a path
    through it, so a failure shows the circle to cut."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(edges.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_the_graph_sees_relative_function_level_and_from_imports():
    g = graph()
    assert "vkparallax.batch.worker" in g["vkparallax.batch.proc"]  # inside serve()
    assert "vkparallax.errors" in g["vkparallax.batch.spec"]  # from ..errors import ...
    assert "vkparallax.textures" in g["vkparallax.batch.product"]  # from ..textures import
    assert "vkparallax.animate.timeline" in g["vkparallax.batch.items"]  # if TYPE_CHECKING:
    assert cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_circle():
    found = cycles(graph())
    assert not found, "import circles: " + "; ".join(" <-> ".join(c) for c in found)
