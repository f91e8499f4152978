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
           with the background (`with_background`) where the ray missed, alpha 1 everywhere.
    """

    image: np.ndarray
    uv: np.ndarray
    depth: np.ndarray
    mask: np.ndarray
    taps: np.ndarray | None = None
    radiance: np.ndarray | None = None


def background_radiance(scene: object) -> np.ndarray:
    """(3,) the radiance of the background colour: `--background` is a display colour, so
    pbr's is its sRGB decoding (it shows as given), lab's the colour itself."""
    from .tonemap import srgb_decode

    bg = np.asarray(scene.background, np.float64)  # type: ignore[attr-defined]
    return srgb_decode(bg) if scene.shading == "pbr" else bg  # type: ignore[attr-defined]


def with_background(radiance: np.ndarray, scene: object) -> np.ndarray:
    """(H, W, 4) float32: pixels with alpha 0 (off the surface) get the background's
    radiance; alpha 1 everywhere."""
    off = radiance[..., 3] <= 0
    from .environment.background import shows_environment

    if shows_environment(scene):  # type: ignore[arg-type]
        from .environment.background import background_radiance as env_radiance

        radiance[off, :3] = env_radiance(scene)[off]  # type: ignore[arg-type]
    else:
        radiance[off, :3] = background_radiance(scene).astype(np.float32)
    radiance[..., 3] = 1.0
    return radiance
