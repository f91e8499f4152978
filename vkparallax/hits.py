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
    """

    image: np.ndarray
    uv: np.ndarray
    depth: np.ndarray
    mask: np.ndarray
    taps: np.ndarray | None = None
