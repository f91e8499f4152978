"""Mip chains: area-weighted box filter, exact for any size (not only powers of two).

Level n has Vulkan's size max(1, floor(w / 2^n)) x max(1, floor(h / 2^n)), so the chain can
be copied straight into an image's mip levels. Each texel of level n+1 is the area average of
the level-n texels its footprint covers: for an even size that is the plain 2x2 box; for an
odd size w -> floor(w/2) each output texel covers w/floor(w/2) (a little over 2) input
texels, the ones at its ends with fractional weights (a "polyphase box"), so nothing is
dropped or counted twice and the mean of every level equals the mean of level 0.
"""

from __future__ import annotations

from collections.abc import Iterable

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
    out: np.ndarray | None = None
    for i, wt in zip(idx, w, strict=True):
        term = np.take(a, i, axis=axis) * wt.astype(np.float32).reshape(shape)
        out = term if out is None else out + term
    assert out is not None  # (idx has k >= 2 rows of taps)
    return out


def mip_chain(level0: np.ndarray) -> list[np.ndarray]:
    """Full chain down to 1x1 for a float32 (H, W, C) image (level 0 first)."""
    levels = [np.ascontiguousarray(level0, dtype=np.float32)]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        a = _reduce(_reduce(levels[-1], 0), 1)
        levels.append(np.ascontiguousarray(a, dtype=np.float32))
    return levels


def level_sizes(width: int, height: int) -> list[tuple[int, int]]:
    """(width, height) of every level, level 0 first (Vulkan's sizes)."""
    sizes = [(width, height)]
    while sizes[-1] != (1, 1):
        w, h = sizes[-1]
        sizes.append((max(1, w // 2), max(1, h // 2)))
    return sizes


class _Rows:
    """One reduction level n -> n+1 fed level-n float32 rows in order: gives the level-(n+1)
    rows they complete, with the very operations `_reduce(_reduce(a, 0), 1)` does on the
    whole level (elementwise, so the values are bit-identical for any band split)."""

    def __init__(self, height: int) -> None:
        self.n, self.m = height, max(1, height // 2)
        if height > 1:
            self.idx, self.wts = _taps(height)
            self.need = self.idx.max(axis=0)  # last input row each output row reads
        self.buf: np.ndarray | None = None
        self.start = 0  # input row index of buf[0]
        self.done = 0  # output rows given out so far

    def feed(self, rows: np.ndarray) -> np.ndarray | None:
        if self.n == 1:
            return _reduce(rows, 1)
        buf = rows if self.buf is None else np.concatenate([self.buf, rows])
        end = self.start + buf.shape[0]
        j0 = self.done
        j1 = j0 + int(np.searchsorted(self.need[j0:], end, side="left"))
        out = None
        if j1 > j0:
            if self.idx.shape[0] == 2:  # even: the plain pairwise mean
                a = buf[2 * j0 - self.start : 2 * j1 - self.start]
                out = 0.5 * (a[0::2] + a[1::2])
            else:
                for i, wt in zip(self.idx[:, j0:j1], self.wts[:, j0:j1], strict=True):
                    term = np.take(buf, i - self.start, axis=0) * wt.astype(np.float32).reshape(
                        -1, 1, 1
                    )
                    out = term if out is None else out + term
            assert out is not None  # (both branches give rows: j1 > j0)
            out = _reduce(out, 1)
            self.done = j1
        keep = int(self.idx[:, j1].min()) if j1 < self.m else end
        self.buf = buf[keep - self.start :] if keep < end else None
        self.start = keep
        return out


def quantise_rows(rows: np.ndarray, dtype: type) -> np.ndarray:
    """[0, 1] floats -> UNORM texels of `dtype` (uint8 / uint16), rounded to nearest."""
    top = float(np.iinfo(dtype).max)
    return np.clip(np.rint(rows * top), 0, top).astype(dtype)


def texel_levels(
    bands: Iterable[np.ndarray],
    width: int,
    height: int,
    channels: int,
    dtype: type,
    level0: np.ndarray | None = None,
) -> list[np.ndarray]:
    """The quantised mip chain of an image given as float32 (rows, W, C) level-0 bands, top
    to bottom: the texels `quantise(mip_chain(level 0))` gives, bit for bit, with only a few
    rows of each level ever in float. `level0`: the level-0 texels when the caller already
    has them (its bands then only feed the reduction)."""
    sizes = level_sizes(width, height)
    out: list[np.ndarray] = [np.empty((h, w, channels), dtype) for w, h in sizes]
    if level0 is not None:
        out[0] = level0
    filled = [0] * len(sizes)
    reducers = [_Rows(h) for _, h in sizes[:-1]]
    for band in bands:
        level = 0
        rows: np.ndarray | None = band
        while rows is not None and rows.shape[0]:
            r = filled[level]
            if level or level0 is None:
                out[level][r : r + rows.shape[0]] = quantise_rows(rows, dtype)
            filled[level] = r + rows.shape[0]
            rows = reducers[level].feed(rows) if level < len(reducers) else None
            level += 1
    if filled != [h for _, h in sizes]:
        raise ValueError(f"texel_levels: got {filled} rows per level, expected {sizes}")
    return out
