"""The `--shading pbr` constants of one scene and material, computed once here for both
renderers (the shader's parameter block and the numpy reference), so they cannot differ:
the roughness and metallic factors and the environment's rotation, and which of the
shader's terms the material makes constant (`constant_terms`).

Factors (glTF's roughnessFactor / metallicFactor): a material's roughness or metal map is
multiplied by `--roughness` / `--metallic` (default 1); a material without that map has 1
in its place, so the flag is the constant (default roughness 0.5, metallic 0)."""

from __future__ import annotations

import math
import weakref
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from .environment.layout import ENV_LEVELS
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


MIRROR_MARGIN = 1e-3
"""How far above the mirror layer's reach (roughness 1 / (ENV_LEVELS - 1)) the lowest
roughness must be for F_NO_MIRROR: a float rounding of the texel or the factor cannot
bring a lobe below it."""

_ORM_RANGE: dict[int, tuple[weakref.ref, float, float]] = {}


def _orm_range(orm: np.ndarray) -> tuple[float, float]:
    """(lowest roughness, highest metallic) texel of an ORM array as the shader reads it
    (0..1; cached by array: a material's maps are read-only)."""
    hit = _ORM_RANGE.get(id(orm))
    if hit is not None and hit[0]() is orm:
        return hit[1], hit[2]
    scale = 1.0 if np.issubdtype(orm.dtype, np.floating) else float(np.iinfo(orm.dtype).max)
    rough = float(np.clip(orm[..., 1].min() / scale, 0.0, 1.0))
    metal = float(np.clip(orm[..., 2].max() / scale, 0.0, 1.0))
    key = id(orm)
    _ORM_RANGE[key] = (weakref.ref(orm, lambda _: _ORM_RANGE.pop(key, None)), rough, metal)
    return rough, metal


def constant_terms(scene: Scene, material: Material, bits: Mapping[str, int]) -> int:
    """The pbr shader's flag bits (render/abi.py's, by name in `bits`) for terms this material
    cannot reach, each a specialization constant that removes work from every pixel with the
    same image: F_DIELECTRIC where metallic is 0 at every texel (the metal blend of f0 and
    the diffuse colour is constant), F_NO_MIRROR where every texel's roughness keeps the
    specular lobe at or above layer 1 (the mirror layer's coordinate is never needed). Every
    filtered texel lies between the map's extremes, so a bound on the texels holds for
    every pixel."""
    rough_f, metal_f = factors(scene, material)
    orm = material.orm
    rough, metal = (1.0, 1.0) if orm is None else _orm_range(orm)
    f = 0
    if metal * metal_f == 0.0:
        f |= bits["F_DIELECTRIC"]
    if rough * rough_f >= 1.0 / (ENV_LEVELS - 1) + MIRROR_MARGIN:
        f |= bits["F_NO_MIRROR"]
    return f
