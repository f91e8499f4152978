"""The material preview a texture library shows for each material: the material on a sphere,
on a cube and as a flat swatch, side by side and labelled (`vkparallax preview`). Each tile
is square, framed for a thumbnail: the closed shapes by their spec §6 preview camera brought
in so that the shape fills the tile, the swatch by the quad seen almost from above."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

from .passes import pass_rgba8
from .scene import Scene, height_scale_of
from .shapes import BOUNDING_RADIUS

if TYPE_CHECKING:
    import numpy as np

    from .scene import MaterialDefaults

TILE = 256
"""Default tile side in pixels (a thumbnail is three tiles wide)."""

TILES = ("sphere", "cube", "flat")
"""The tiles, left to right."""

FILL = 0.85
"""Share of the tile's height the shape's bounding sphere covers."""


def _framed(shape: str, fov: float) -> tuple[float, float, float]:
    """An eye along spec §6's preview direction normalize(1, 1, 2) at the distance where the
    shape's bounding sphere fills FILL of a `fov` view."""
    r = BOUNDING_RADIUS[shape]
    if shape == "cube":  # the cube's corners never all face the camera: frame its faces
        r = 1.25
    d = r / math.sin(math.atan(FILL * math.tan(math.radians(fov) / 2)))
    k = d / math.sqrt(6.0)
    return (k, k, 2.0 * k)


def preview_scenes(scene: Scene) -> list[Scene]:
    """The three tiles' scenes from `scene` (its shading, marching and size: one tile)."""
    fov = 30.0
    scene = scene.replace(silhouette=False)
    out = [
        scene.replace(shape=s, eye=_framed(s, fov), target=(0.0, 0.0, 0.0), fov=fov)
        for s in ("sphere", "cube")
    ]
    out.append(scene.replace(shape="quad", eye=(0.0, 2.9, 0.9), target=(0.0, 0.0, 0.08), fov=fov))
    return out


def labels(name: str) -> list[str]:
    """The tiles' labels: the material's name, then the shape."""
    return [f"{name} \N{MIDDLE DOT} {t}" if i == 0 else t for i, t in enumerate(TILES)]


FIXED = ("shape", "eye", "target", "fov", "silhouette")
"""Scene flags a preview sets itself (each tile has its own shape and camera)."""


def expand_materials(items: list[str]) -> list[str]:
    """Each argument, or the materials inside a folder that is not itself a material."""
    from .textures.sets import MANIFEST_NAMES, user_materials

    out: list[str] = []
    for item in items:
        p = Path(item)
        if p.is_dir() and not any((p / n).is_file() for n in MANIFEST_NAMES):
            inside = [str(m) for m in user_materials([p]).values() if m.parent == p]
            if inside:
                out += inside
                continue
        out.append(item)
    return out


def pass_rows(
    tiles: list[Scene],
    passes: list[dict[str, np.ndarray]],
    names: tuple[str, ...],
    label: str,
    material: MaterialDefaults,
) -> dict[str, np.ndarray]:
    """`preview --passes`: per pass, the row of the tiles' pass pictures (passes.pass_rgba8:
    each tile's own shading and height scale; alpha 0 where a ray misses), labelled as the
    thumbnail is."""
    from .output import row

    out = {}
    for name in names:
        cells = [
            pass_rgba8(
                name, p, pbr=s.shading_model.physical, height_scale=height_scale_of(s, material)
            )
            for s, p in zip(tiles, passes, strict=True)
        ]
        out[name] = row(cells, labels(label))
    return out
