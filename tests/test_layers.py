"""The house's arrows point down: the command line sits on top and nothing imports it; the GPU
path never imports its own oracle (the numpy reference); the low modules import none of the
rooms above them. Checked on every module's imports (also those inside functions)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "vkparallax"

LOW = ("errors", "scene", "camera", "output", "imageio", "heightfield", "hits", "signals")
LOW += ("timing", "scene_fields", "scene_schema", "scene_rules", "shading_model", "argtypes")
LOW += ("tonemap",)
"""Modules every room may use; they import nothing from the rooms."""

FORBIDDEN = {
    "render": {"reference", "cli", "bench", "present"},
    "vk": {"reference", "cli", "bench", "present", "render", "textures"},
    "textures": {"render", "vk", "reference", "cli", "bench", "present"},
    "reference": {"render", "vk", "cli", "bench", "present"},
    "present": {"cli"},
    "bench": {"cli"},
    **{low: {"render", "vk", "reference", "cli", "bench", "present", "textures"} for low in LOW},
}
"""room (top-level package or module of vkparallax) -> rooms it must not import."""


def _modules() -> list[Path]:
    return sorted(p for p in PKG.rglob("*.py") if "__pycache__" not in p.parts)


def _room(path: Path) -> str:
    rel = path.relative_to(PKG)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _imported_rooms(path: Path) -> set[str]:
    """The vkparallax rooms a module imports (absolute or relative, at any depth)."""
    tree = ast.parse(path.read_text(), str(path))
    rel = path.relative_to(PKG)
    package = list(rel.parts[:-1])  # the module's package inside vkparallax
    out: set[str] = set()
    for node in ast.walk(tree):
        names: list[list[str]] = []
        if isinstance(node, ast.Import):
            names = [a.name.split(".") for a in node.names if a.name.startswith("vkparallax")]
        elif isinstance(node, ast.ImportFrom):
            mod = (node.module or "").split(".") if node.module else []
            if node.level == 0:
                names = [mod] if mod and mod[0] == "vkparallax" else []
            else:
                base = package[: len(package) - (node.level - 1)] if node.level > 1 else package
                full = base + mod
                if full:
                    names = [full]
                else:  # `from .. import textures`
                    names = [[a.name] for a in node.names]
        for parts in names:
            if parts and parts[0] == "vkparallax":
                parts = parts[1:]
            if parts:
                out.add(parts[0])
    return out


def test_the_checker_sees_relative_and_nested_imports():
    rooms = _imported_rooms(PKG / "cli" / "render.py")
    assert {"output", "backends", "scene", "errors"} <= rooms


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PKG)))
def test_no_arrow_points_up(path):
    room = _room(path)
    rooms = _imported_rooms(path) - {room}
    if room not in ("cli", "__main__"):  # `python -m vkparallax` is the top of the house
        assert "cli" not in rooms, f"{path.relative_to(PKG)} imports vkparallax.cli"
    bad = rooms & FORBIDDEN.get(room, set())
    assert not bad, f"{path.relative_to(PKG)} ({room}) imports {sorted(bad)}"
