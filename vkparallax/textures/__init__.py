"""Textures: materials (built-in procedural sets, user files, manifests), loading, mips, baking.

Public entry points: `load_material(name_or_path)`, `material_from_files(...)`,
`builtin_names()`, `list_materials()`; `Material` and `TextureData` are what the renderers use.
"""

from __future__ import annotations

from ..errors import VkParallaxError
from .material import Material, TextureData
from .sets import load_material as _load
from .sets import (
    material_from_files,
    material_from_folder,
    material_from_manifest,
    user_materials,
)

__all__ = [
    "Material",
    "TextureData",
    "builtin_names",
    "list_materials",
    "load_material",
    "material_from_files",
    "material_from_folder",
    "material_from_manifest",
    "user_materials",
]


def builtin_names() -> list[str]:
    """Names of the built-in procedural materials, the default first."""
    from .procedural import BUILTIN

    return list(BUILTIN)


def load_material(name: str) -> Material:
    """A built-in material by name, a named user material ($VKPARALLAX_MATERIAL_PATH), or a
    material folder / .toml / .json manifest path (UsageError naming the choices if unknown).

    Built-ins are cached: treat the returned Material as read-only."""
    return _load(name)


def list_materials(extra: list | None = None) -> list[tuple[str, Material | Exception]]:
    """Every named material, built-ins first, then those in the folders `extra` and
    $VKPARALLAX_MATERIAL_PATH: (name, Material) or (name, the error loading it)."""
    from .procedural import BUILTIN

    out: list[tuple[str, Material | Exception]] = [(n, f()) for n, f in BUILTIN.items()]
    for name, path in user_materials(extra).items():
        if name in BUILTIN:
            continue
        try:
            out.append((name, _load(path)))
        except VkParallaxError as e:
            out.append((name, e))
    return out
