"""Tiny materials with closed-form answers (flat, constant, a raised block, a constant tilted
normal), for tests and for checking methods where the right answer is known."""

from __future__ import annotations

import numpy as np

from ..textures.material import Material


def make_material(
    height: np.ndarray,
    *,
    color: np.ndarray | tuple[int, int, int] = (255, 255, 255),
    normal: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 1.0),
    height_scale: float = 0.05,
    name: str = "synthetic",
) -> Material:
    """A Material from a height map (H, W) in [0, 1]; colour (H, W, 3|4) uint8 or one RGB,
    normal (H, W, 3) or one tangent-space vector (normalised here)."""
    h = np.asarray(height, np.float32)
    shape = h.shape
    c = np.asarray(color)
    if c.ndim == 1:
        c = np.broadcast_to(c[:3], shape + (3,))
    if c.shape[-1] == 3:
        c = np.dstack([c, np.full(c.shape[:2], 255)])
    n = np.asarray(normal, np.float64)
    if n.ndim == 1:
        n = np.broadcast_to(n, shape + (3,))
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    return Material(
        name=name,
        color=np.ascontiguousarray(c, np.uint8),
        normal=np.ascontiguousarray(n, np.float32),
        height=np.ascontiguousarray(h),
        height_scale=height_scale,
    )


def block_heights(size: int = 64, lo: float = 0.25, hi: float = 0.75) -> np.ndarray:
    """(size, size) heights: 1 on the texels whose centres lie in [lo, hi]^2 (UV), 0 outside."""
    c = (np.arange(size) + 0.5) / size
    inside = (c >= lo) & (c <= hi)
    return (inside[:, None] & inside[None, :]).astype(np.float32)


def mip_level(material: Material, level: int) -> Material:
    """`material` at a coarser resolution: its uploaded mip `level` as a new level 0 (colour,
    normal, height, same height scale and 16-bit height precision). For measurements that
    want marching methods free of mip smoothing on a small image (a smaller map at the same
    size on screen samples level 0)."""
    tex = material.texture_levels()
    color = tex["color"].levels[level]
    n = tex["normal"].as_float(level)[..., :3] * 2.0 - 1.0
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return Material(
        name=f"{material.name}@{level}",
        color=np.ascontiguousarray(color, np.uint8),
        normal=np.ascontiguousarray(n, np.float32),
        height=np.ascontiguousarray(tex["height"].as_float(level)[..., 0], np.float32),
        height_scale=material.height_scale,
        height_bits=16,
    )
