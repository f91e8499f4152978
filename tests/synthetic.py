"""Tiny synthetic materials whose renders have known answers."""

from __future__ import annotations

import numpy as np

from vkparallax.textures import Material


def material(
    height: np.ndarray,
    color: np.ndarray | None = None,
    normal: np.ndarray | None = None,
    height_scale: float = 0.1,
    name: str = "synthetic",
) -> Material:
    h, w = height.shape
    if color is None:
        color = np.full((h, w, 4), 200, np.uint8)
    if normal is None:
        normal = np.zeros((h, w, 3), np.float32)
        normal[..., 2] = 1.0
    return Material(
        name=name,
        color=color,
        normal=normal,
        height=height.astype(np.float32),
        height_scale=height_scale,
    )


def raised_block(n: int = 64, lo: int = 24, hi: int = 40, height_scale: float = 0.1) -> Material:
    """Floor at height 0 (white), a square block of height 1 (red) in texels [lo, hi)."""
    height = np.zeros((n, n), np.float32)
    height[lo:hi, lo:hi] = 1.0
    color = np.full((n, n, 4), 255, np.uint8)
    color[lo:hi, lo:hi, 1:3] = 0
    return material(height, color, height_scale=height_scale, name="raised-block")
