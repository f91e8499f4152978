"""The `--shading pbr` constants of one scene and material, computed once here for both
renderers (the shader's parameter block and the numpy reference), so they cannot differ:
the roughness and metallic factors and the environment's rotation.

Factors (glTF's roughnessFactor / metallicFactor): a material's roughness or metal map is
multiplied by `--roughness` / `--metallic` (default 1); a material without that map has 1
in its place, so the flag is the constant (default roughness 0.5, metallic 0)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from .scene import Scene

if TYPE_CHECKING:
    from .textures.material import Material

DEFAULT_ROUGHNESS = 0.5
DEFAULT_METALLIC = 0.0


def factors(scene: Scene, material: Material | None) -> tuple[float, float]:
    """(roughness, metallic) factors of a pbr render."""
    maps = () if material is None else material.orm_maps
    r = scene.roughness
    m = scene.metallic
    if r is None:
        r = 1.0 if "roughness" in maps else DEFAULT_ROUGHNESS
    if m is None:
        m = 1.0 if "metallic" in maps else DEFAULT_METALLIC
    return float(r), float(m)


def rotation(scene: Scene) -> tuple[float, float]:
    """(cos, sin) of the environment's rotation about +Y."""
    a = math.radians(scene.environment_rotation)
    return math.cos(a), math.sin(a)
