"""Mip chains: area-weighted box filter, exact for any size (not only powers of two).

Level n has Vulkan's size max(1, floor(w / 2^n)) x max(1, floor(h / 2^n)), so the chain can
be copied straight into an image's mip levels. Each texel of level n+1 is the area average of
the level-n texels its footprint covers: for an even size that is the plain 2x2 box; for an
odd size w -> floor(w/2) each output texel covers w/floor(w/2) (a little over 2) input
texels, the ones at its ends with fractional weights (a "polyphase box"), so nothing is
dropped or counted twice and the mean of every level equals the mean of level 0.
"""

from __future__ import annotations

import numpy as np


def _taps(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices (k, m) and weights (k, m) taking a length-n axis to max(1, n // 2)."""
    m = max(1, n // 2)
    if n == 2 * m:
        idx = np.stack([np.arange(m) * 2, np.arange(m) * 2 + 1])
        return idx, np.full((2, m), 0.5)
    scale = n / m  # input texels per output texel
    lo = np.arange(m) * scale
    hi = lo + scale
    first = np.floor(lo).astype(int)
    k = int((np.ceil(hi) - first).max())  # 3 for every odd n
    idx = first[None, :] + np.arange(k)[:, None]
    overlap = np.clip(np.minimum(idx + 1, hi[None, :]) - np.maximum(idx, lo[None, :]), 0, None)
    return np.minimum(idx, n - 1), overlap / scale


def _reduce(a: np.ndarray, axis: int) -> np.ndarray:
    n = a.shape[axis]
    if n == 1:
        return a
    idx, w = _taps(n)
    if idx.shape[0] == 2:  # even: the plain pairwise mean, no gather
        sl0 = [slice(None)] * a.ndim
        sl1 = [slice(None)] * a.ndim
        sl0[axis] = slice(0, None, 2)
        sl1[axis] = slice(1, None, 2)
        return 0.5 * (a[tuple(sl0)] + a[tuple(sl1)])
    shape = [1] * a.ndim
    shape[axis] = -1
    out = None
    for i, wt in zip(idx, w, strict=True):
        term = np.take(a, i, axis=axis) * wt.astype(np.float32).reshape(shape)
        out = term if out is None else out + term
    return out


def mip_chain(level0: np.ndarray) -> list[np.ndarray]:
    """Full chain down to 1x1 for a float32 (H, W, C) image (level 0 first)."""
    levels = [np.ascontiguousarray(level0, dtype=np.float32)]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        a = _reduce(_reduce(levels[-1], 0), 1)
        levels.append(np.ascontiguousarray(a, dtype=np.float32))
    return levels
