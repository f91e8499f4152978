"""Imports inside functions are kept only where they pay: each names a module that the
importing module does not load otherwise and that costs start-up time (measured: the time to
import it after its importer, median of 3 fresh processes, `python -X importtime` to see
what it pulls; figures taken on the shared 2-core machine while other jobs ran, so upper
bounds), or an optional extra (vkparallax/extras.py: a missing one is one line, not an
ImportError at import), or a developer-only package. LAZY lists each such module with its
reason; a function-level import of anything else fails here, and the count may only go down.
An import whose module is already loaded with its importer belongs at the top."""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "vkparallax"
MAX_FUNCTION_IMPORTS = 166

LAZY: dict[str, str] = {
    "OpenEXR": "optional extra 'exr'",
    "PIL.Image": "start-up: 48 ms",
    "PIL.ImageDraw": "start-up: 22 ms",
    "PIL.ImageFont": "start-up: 16 ms",
    "PIL.PngImagePlugin": "start-up: 45 ms",
    "PIL.features": "start-up: 47 ms",
    "argparse": "start-up: 23 ms",
    "av": "optional extra 'video'",
    "difflib": "start-up: 10 ms",
    "fpng": "start-up: 332 ms",
    "glfw": "start-up: 345 ms",
    "hashlib": "start-up: 25 ms",
    "matplotlib.pyplot": "optional extra 'bench'",
    "matplotlib.ticker": "optional extra 'bench'",
    "moderngl": "optional extra 'bench'",
    "ray": "optional extra 'cluster'",
    "ray._private.ray_constants": "optional extra 'cluster'",
    "ray._private.services": "optional extra 'cluster'",
    "selenium": "dev only: the browser driver of the lab's tests",
    "selenium.webdriver": "dev only: the browser driver of the lab's tests",
    "selenium.webdriver.chrome.service": "dev only: the browser driver of the lab's tests",
    "socket": "start-up: 28 ms",
    "subprocess": "start-up: 10 ms",
    "tifffile": "start-up: 92 ms",
    "tqdm": "start-up: 129 ms",
    "vkparallax.animate": "start-up: 254 ms",
    "vkparallax.animate.args": "start-up: 199 ms",
    "vkparallax.animate.images": "start-up: 190 ms",
    "vkparallax.animate.pipeline": "start-up: 238 ms",
    "vkparallax.animate.record": "start-up: 1093 ms",
    "vkparallax.animate.timeline": "start-up: 231 ms",
    "vkparallax.animate.writers": "start-up: 98 ms",
    "vkparallax.backends": "start-up: 2 ms",
    "vkparallax.batch": "start-up: 698 ms",
    "vkparallax.batch.cluster": "start-up: 24 ms",
    "vkparallax.batch.local": "start-up: 109 ms",
    "vkparallax.batch.summary": "start-up: 463 ms",
    "vkparallax.bench.config": "start-up: 98 ms",
    "vkparallax.bench.files": "start-up: 92 ms",
    "vkparallax.bench.peer_gl": "start-up: 47 ms",
    "vkparallax.bench.peer_glsl": "start-up: 1025 ms",
    "vkparallax.bench.plot": "start-up: 1232 ms",
    "vkparallax.bench.report": "start-up: 1232 ms",
    "vkparallax.bench.sweep": "start-up: 1232 ms",
    "vkparallax.budget": "start-up: 16 ms",
    "vkparallax.environment": "start-up: 279 ms (cli/serve.py)",
    "vkparallax.environment.dfg_data": "start-up: 0.5 ms (the DFG texels: pbr only)",
    "vkparallax.environment.procedural": "start-up: 187 ms",
    "vkparallax.flags": "start-up: 924 ms",
    "vkparallax.output": "start-up: 34 ms",
    "vkparallax.passes": "start-up: 2 ms",
    "vkparallax.imageio.encode": "start-up: 2 ms",
    "vkparallax.imageio.exr": "start-up: 17 ms (after vkparallax.cli)",
    "vkparallax.imageio.png": "start-up: 1.9 ms",
    "vkparallax.imageio.read": "start-up: 40 ms (after vkparallax.cli)",
    "vkparallax.imageio.write": "start-up: 31 ms (after vkparallax.cli)",
    "vkparallax.present.app": "start-up: 138 ms",
    "vkparallax.present.controls": "start-up: 29 ms",
    "vkparallax.present.presenter": "start-up: 1121 ms",
    "vkparallax.present.swapchain": "start-up: 122 ms",
    "vkparallax.present.window": "start-up: 11 ms",
    "vkparallax.preview": "start-up: 1.1 ms",
    "vkparallax.reference": "start-up: 443 ms",
    "vkparallax.reference.metrics": "start-up: 348 ms",
    "vkparallax.reference.pbr": "start-up: 262 ms",
    "vkparallax.reference.shape_render": "start-up: 48 ms",
    "vkparallax.scene": "start-up: 240 ms (numpy: `import vkparallax` without it)",
    "vkparallax.render": "start-up: 645 ms",
    "vkparallax.serve": "start-up: 3197 ms",
    "vkparallax.serve.costs": "start-up: 2997 ms",
    "vkparallax.serve.protocol": "start-up: 2923 ms",
    "vkparallax.status": "start-up: 9 ms",
    "vkparallax.textures": "start-up: 492 ms",
    "vkparallax.textures.catalog": "start-up: 71 ms",
    "vkparallax.textures.library": "start-up: 32 ms",
    "vkparallax.textures.occlusion": "start-up: 5 ms",
    "vkparallax.textures.procedural": "start-up: 48 ms",
    "vkparallax.textures.sets": "start-up: 612 ms",
    "vkparallax.tonemap": "start-up: 2 ms",
    "vkparallax.vk.context": "start-up: 181 ms",
    "vkparallax.vk.early": "start-up: 70 ms (the binding: where a command opens a device)",
    "vkparallax.vk.spirv": "start-up: 28 ms",
}


def _module(path: Path) -> str:
    parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_module(name: str) -> bool:
    p = PKG.parent.joinpath(*name.split("."))
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def _third_party_module(name: str) -> bool:
    """Whether `name` (a.b.c) is a module file of an installed package, found without
    importing anything (find_spec of a top-level name only searches the path)."""
    top, *rest = name.split(".")
    spec = importlib.util.find_spec(top)
    for loc in (spec.submodule_search_locations or []) if spec else []:
        p = Path(loc, *rest)
        if p.with_suffix(".py").is_file() or (p / "__init__.py").is_file():
            return True
        if any(p.parent.glob(p.name + ".*.so")):
            return True
    return False


def function_imports(source: str, me: str, package: str) -> list[tuple[int, str]]:
    """(line, module) for every module each import statement inside a function names: `import
    a.b` -> a.b; `from .x import y` -> the package's x.y where that is a module of vkparallax,
    else x; `from PIL import ImageDraw` -> PIL.ImageDraw (a submodule costs its own load)."""
    out: list[tuple[int, str]] = []
    seen: set[int] = set()
    for fn in ast.walk(ast.parse(source)):
        if not isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        for n in ast.walk(fn):
            if id(n) in seen or not isinstance(n, ast.Import | ast.ImportFrom):
                continue
            seen.add(id(n))
            if isinstance(n, ast.Import):
                out += [(n.lineno, a.name) for a in n.names]
                continue
            if n.level:
                base = package.split(".")
                mod = ".".join(base[: len(base) - (n.level - 1)] + ([n.module] if n.module else []))
            else:
                mod = n.module or ""
            names = set()
            for a in n.names:
                sub = f"{mod}.{a.name}"
                local = mod.split(".")[0] == "vkparallax"
                names.add(sub if (_is_module(sub) if local else _third_party_module(sub)) else mod)
            out += [(n.lineno, t) for t in sorted(names)]
    return out


def _found() -> list[tuple[str, int, str]]:
    rows = []
    for p in sorted(PKG.rglob("*.py")):
        if "__pycache__" in p.parts:
            continue
        me = _module(p)
        package = me if p.name == "__init__.py" else me.rpartition(".")[0]
        rel = str(p.relative_to(PKG.parent))
        rows += [(rel, line, t) for line, t in function_imports(p.read_text(), me, package)]
    return rows


def test_every_function_level_import_is_justified():
    bad = [f"{f}:{line} imports {t}" for f, line, t in _found() if t not in LAZY]
    assert not bad, (
        "an import inside a function names a module LAZY does not list: move it to the top "
        "(free where its module is loaded with the importer anyway), or measure its start-up "
        "cost and list it with the reason:\n" + "\n".join(bad)
    )


def test_the_count_of_function_level_imports_does_not_grow():
    statements = {(f, line) for f, line, _ in _found()}
    assert len(statements) <= MAX_FUNCTION_IMPORTS, len(statements)


def test_every_listed_module_is_still_imported_lazily():
    used = {t for _, _, t in _found()}
    assert not set(LAZY) - used, sorted(set(LAZY) - used)


def test_the_extras_are_the_packages_extras():
    from vkparallax.extras import EXTRAS

    for t, why in LAZY.items():
        top = t.split(".")[0]
        if top in EXTRAS:
            assert why == f"optional extra '{EXTRAS[top]}'", t
        else:
            assert why.startswith(("start-up: ", "dev only: ")), t


def test_the_reader_sees_every_form():
    src = """
import os
def f():
    import json, vkparallax.scene
    from PIL import ImageDraw, Image
    from .. import scene
    from ..errors import UsageError
    def g():
        from . import textures
"""
    got = function_imports(src, "vkparallax.cli.x", "vkparallax.cli")
    assert got == [
        (4, "json"),
        (4, "vkparallax.scene"),
        (5, "PIL.Image"),
        (5, "PIL.ImageDraw"),
        (6, "vkparallax.scene"),
        (7, "vkparallax.errors"),
        (9, "vkparallax.cli"),
    ]
