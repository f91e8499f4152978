"""The height field as bilinear cells, shared by the Vulkan path (render/fields.py) and the
numpy reference (reference/cone.py, exact.py): per cell (i, j) the max of its four corner
texels (`top`, repeat addressing), the max-mip pyramid of those tops, and the constants of
the cone map both sides build. Pure numpy; docs/methods.md has the definitions."""

from __future__ import annotations

import numpy as np

CONE_MAX = 256.0
"""Largest stored cone ratio (texels per unit height): past ~|D| more width gains little."""

SAFETY = 2.0**-12
"""Relative narrowing of every stored cone (covers float32 rounding in map and march)."""

RING = 3
"""Nodes on each side of the cell's own node examined per max-mip level (cone.comp too)."""


def cell_tops(heights: np.ndarray) -> np.ndarray:
    """(H, W) float32: per cell (i, j) the max of texels (i|i+1, j|j+1), repeat addressing."""
    h = np.asarray(heights, np.float32)
    right = np.roll(h, -1, axis=1)
    return np.maximum(np.maximum(h, right), np.maximum(np.roll(h, -1, 0), np.roll(right, -1, 0)))


def max_pyramid(top: np.ndarray) -> list[np.ndarray]:
    """Max-mip levels of the cell tops: level k+1 is the 2x2 max of level k, for as long as
    both sides stay even (so that a node's cells never straddle the repeat seam)."""
    levels = [np.asarray(top, np.float32)]
    while all(n % 2 == 0 and n >= 2 for n in levels[-1].shape):
        a = levels[-1]
        levels.append(
            np.maximum(
                np.maximum(a[0::2, 0::2], a[0::2, 1::2]), np.maximum(a[1::2, 0::2], a[1::2, 1::2])
            )
        )
    return levels


HORIZON_AZIMUTHS = 8
"""Azimuths of the environment-occlusion horizons (k * 45 degrees; glsl/horizon.comp)."""

HORIZON_STEPS = 32
"""Distances searched per azimuth, from one texel to HORIZON_REACH, geometrically spaced."""

HORIZON_REACH = 0.5
"""The farthest distance searched (uv units: half a repeat of the map)."""


def horizon_distances(size: tuple[int, int]) -> tuple[float, float]:
    """(first, growth) of the horizon search on a (width, height) map: distance m is
    first * growth^m (uv units), first one texel of the longer side, the last HORIZON_REACH."""
    first = 1.0 / max(size)
    growth = (
        (HORIZON_REACH / first) ** (1.0 / (HORIZON_STEPS - 1)) if first < HORIZON_REACH else 1.0
    )
    return first, growth
