"""What a render produced per pixel, beyond its colour: shared by the Vulkan renderer and the
numpy reference so the two can be compared field by field."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Hits:
    """Per-pixel results of one render.

    image: (H, W, 4) uint8 RGBA, the PNG.
    uv:    (H, W, 2) float32, final texture coordinates at the hit (unwrapped: *not* reduced
           modulo the tiling; u = (x+1)/2*tiling - offset), NaN where the ray missed the quad.
    depth: (H, W) float32, depth of the hit below the polygon in UV units (0 without parallax),
           NaN where the ray missed.
    mask:  (H, W) bool, True where the ray hit the quad from above.
    taps:  (H, W) int32 or None, height-map taps of each pixel's march (a cell fetch of cone
           and exact counts as one tap; the Vulkan renderer's, for the tap ceiling).
    radiance: (H, W, 4) float32 or None (asked for by .exr and 16-bit outputs): the colour
           before any display transform -- lab's unclamped colour, pbr's linear radiance --
           with the background (environment.background.with_background) where the ray
           missed, alpha 1 everywhere.
    passes: dict or None (asked for by --passes): the render passes by name (albedo, normal,
           depth, ao, occlusion), (H, W, 3) or (H, W) float32, NaN where the ray missed; see
           vkparallax.passes for what each holds.
    """

    image: np.ndarray
    uv: np.ndarray
    depth: np.ndarray
    mask: np.ndarray
    taps: np.ndarray | None = None
    radiance: np.ndarray | None = None
    passes: dict[str, np.ndarray] | None = None
