"""Mip chains (placeholder box filter; the textures issue owns and refines this module)."""

from __future__ import annotations

import numpy as np


def mip_chain(level0: np.ndarray) -> list[np.ndarray]:
    """Full chain down to 1x1 for a float32 (H, W, C) image, 2x2 box filter.

    Odd sizes: the last row/column is folded into the previous one."""
    levels = [np.ascontiguousarray(level0, dtype=np.float32)]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        a = levels[-1]
        h, w = a.shape[:2]
        nh, nw = max(1, h // 2), max(1, w // 2)
        a = a[: nh * 2 if h > 1 else 1, : nw * 2 if w > 1 else 1]
        if h > 1:
            a = 0.5 * (a[0::2] + a[1::2])
        if w > 1:
            a = 0.5 * (a[:, 0::2] + a[:, 1::2])
        levels.append(a.astype(np.float32))
    return levels
