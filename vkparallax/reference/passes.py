"""The render passes of vkparallax.passes in numpy, from the reference's own lookups at the
hits (render.py, shape_render.py): what glsl/passes.glsl writes, computed independently."""

from __future__ import annotations

import numpy as np

from ..passes import layers_of
from ..scene import Scene


def pass_values(
    scene: Scene,
    albedo: np.ndarray,
    ns_world: np.ndarray,
    orm: np.ndarray | None,
    sky: np.ndarray | None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(albedo, normal, ao, occlusion) at N hits: the colour texel as the shading takes it
    (pbr: decoded with the shader's sRGB curve), the world-space shading normal normalised,
    the ORM map's R (1 under lab or without the map: `orm` None) and the visibility of the
    environment (1 without environment occlusion: `sky` None)."""
    n = len(albedo)
    base = scene.shading_model.decode(albedo, shader=True)
    nw = ns_world / np.linalg.norm(ns_world, axis=-1, keepdims=True)
    ao = np.ones(n) if orm is None or not scene.shading_model.samples_orm() else orm[:, 0]
    occ = np.ones(n) if sky is None else sky
    return base, nw, ao, occ


def image_layers(
    mask: np.ndarray, values: tuple[np.ndarray, ...], depth: np.ndarray
) -> dict[str, np.ndarray]:
    """Hits.passes from pass_values at `mask`'s pixels and the (H, W) depth image."""
    albedo, normal, ao, occ = values
    return layers_of(mask, albedo, normal, ao, occ, depth)
