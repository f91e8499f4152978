"""The count of `object` annotations and `type: ignore` comments in the whole package may only
go down. What remains is where `object` is the exact type (a value checked at run time: scene
fields, JSON/TOML input -- a jobs file's values, a journal's lines --, flag values written as
JSON; ignored arguments such as `*exc` of __exit__; callables whose result is ignored; the
animate pipeline's sentinels) or an ignore a checker genuinely needs (argparse overrides,
attributes added to a KeyboardInterrupt, an aiohttp private, the GL peer narrowed by its
caller, a keyframe track's value). docs/api.md lists them."""

from __future__ import annotations

import ast
import io
import sys
import tokenize
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

PKG = Path(__file__).resolve().parents[1] / "vkparallax"
# 0.4: scene rules, file fields, material checks; 0.5: the scene schema's rules and
# declarations (run-time values, checked before use); 0.6: serve's `pass` and `download
# passes` message values (untrusted JSON, checked by serve/protocol.py like its other fields).
MAX_OBJECT_ANNOTATIONS = 121
MAX_TYPE_IGNORES = 8
# mypy (make lint) passes on the package with nothing switched off: pyproject.toml's "mypy debt"
# block (module, error code pairs) is empty. 93 pairs when the checker came in, all fixed in
# 0.5.0: a new error is fixed, not declared.
MAX_MYPY_DEBT = 0


def _annotations(tree: ast.AST) -> list[ast.expr]:
    out: list[ast.expr] = []
    for n in ast.walk(tree):
        if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef):
            a = n.args
            args = [*a.posonlyargs, *a.args, *a.kwonlyargs, a.vararg, a.kwarg]
            out += [x.annotation for x in args if x is not None and x.annotation is not None]
            if n.returns is not None:
                out.append(n.returns)
        elif isinstance(n, ast.AnnAssign):
            out.append(n.annotation)
    return out


def _names_object(node: ast.expr) -> bool:
    if isinstance(node, ast.Constant) and isinstance(node.value, str):  # "quoted" hints
        node = ast.parse(node.value, mode="eval").body
    return any(isinstance(x, ast.Name) and x.id == "object" for x in ast.walk(node))


def object_annotations(source: str, where: str = "<source>") -> list[str]:
    """'where:line' of every annotation that names `object` (also inside list[...] etc.)."""
    return [f"{where}:{a.lineno}" for a in _annotations(ast.parse(source)) if _names_object(a)]


def type_ignores(source: str, where: str = "<source>") -> list[str]:
    toks = tokenize.generate_tokens(io.StringIO(source).readline)
    return [
        f"{where}:{t.start[0]}"
        for t in toks
        if t.type == tokenize.COMMENT and "type: ignore" in t.string
    ]


def _sources() -> list[tuple[str, str]]:
    out = []
    for p in sorted(PKG.rglob("*.py")):
        rel = p.relative_to(PKG)
        if "__pycache__" in rel.parts:
            continue
        out.append((str(rel), p.read_text()))
    return out


def test_object_annotations_do_not_creep_back():
    found = [x for rel, src in _sources() for x in object_annotations(src, rel)]
    assert len(found) <= MAX_OBJECT_ANNOTATIONS, "\n".join(found)


def test_type_ignores_do_not_creep_back():
    found = [x for rel, src in _sources() for x in type_ignores(src, rel)]
    assert len(found) <= MAX_TYPE_IGNORES, "\n".join(found)


def test_the_counters_see_every_form():
    src = """
def f(a: object, *rest: object, b: list[object] = [], c: "dict[str, object]" = {}) -> object:
    x: tuple[int, object] = (1, 2)  # type: ignore[assignment]
    y: int = 3
    return x  # a comment naming object and type checkers is not counted
def g(v: int) -> int:  # type: ignore
    return v
"""
    assert object_annotations(src) == [f"<source>:{n}" for n in (2, 2, 2, 2, 2, 3)]
    assert type_ignores(src) == ["<source>:3", "<source>:6"]


def mypy_debt(pyproject: str) -> list[str]:
    """'module: code' for every error code switched off per module in [tool.mypy]."""
    overrides = tomllib.loads(pyproject).get("tool", {}).get("mypy", {}).get("overrides", [])
    out = []
    for o in overrides:
        mods = o["module"] if isinstance(o["module"], list) else [o["module"]]
        out += [f"{m}: {c}" for m in mods for c in o.get("disable_error_code", [])]
    return out


def test_mypy_debt_does_not_grow():
    text = (PKG.parent / "pyproject.toml").read_text()
    found = mypy_debt(text)
    assert len(found) <= MAX_MYPY_DEBT, "\n".join(found)
    mypy = tomllib.loads(text)["tool"]["mypy"]
    assert mypy["files"] == ["vkparallax"] and mypy["warn_unused_ignores"] is True
    # No module is exempt wholesale: a debt names its codes, so the rest is still checked.
    assert not any(o.get("ignore_errors") for o in mypy.get("overrides", []))


def test_the_debt_counter_reads_both_forms():
    text = """
[[tool.mypy.overrides]]
module = ["a", "b"]
disable_error_code = ["arg-type"]
[[tool.mypy.overrides]]
module = "c"
disable_error_code = ["misc", "index"]
[[tool.mypy.overrides]]
module = "d"
ignore_missing_imports = true
"""
    assert mypy_debt(text) == ["a: arg-type", "b: arg-type", "c: misc", "c: index"]
