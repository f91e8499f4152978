"""Textures: materials (built-in procedural sets, user files, manifests), loading, mips, baking."""

from __future__ import annotations

from .material import Material, TextureData

__all__ = ["Material", "TextureData", "builtin_names", "load_material"]


def builtin_names() -> list[str]:
    """Names of the built-in procedural materials, the default first."""
    from .procedural import BUILTIN

    return list(BUILTIN)


def load_material(name: str) -> Material:
    """A built-in material by name (UsageError naming the choices if unknown)."""
    from ..errors import UsageError
    from .procedural import BUILTIN

    if name not in BUILTIN:
        raise UsageError(f"unknown material {name!r}: expected one of {', '.join(BUILTIN)}")
    return BUILTIN[name]()
