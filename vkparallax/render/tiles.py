"""Which pixels can see the quad: per image row, the exact interval of columns whose rays meet
it (four linear inequalities in the homography of vkparallax/camera.py), grouped into the work-group
tiles that the shader is dispatched over. Pixels outside every tile are background: the
renderer clears them instead of running the shader for them."""

from __future__ import annotations

import numpy as np


def row_spans(
    m: np.ndarray, width: int, height: int, tiling: float
) -> tuple[np.ndarray, np.ndarray]:
    """(first, last) column per row (int arrays of length `height`; first > last = empty) of
    the pixels whose centre rays meet the quad, widened by one pixel on each side so that
    rounding in the shader's own test can never fall outside."""
    y = np.arange(height) + 0.5
    # each condition is a*x + b >= 0 in the pixel-space x of the row
    hu, hv, hw = m
    conds = [
        (hw[0], hw[1] * y + hw[2]),  # q.z >= 0: the ray goes down to the plane
        (hu[0], hu[1] * y + hu[2]),  # u >= 0
        (tiling * hw[0] - hu[0], tiling * (hw[1] * y + hw[2]) - (hu[1] * y + hu[2])),
        (hv[0], hv[1] * y + hv[2]),  # v >= 0
        (tiling * hw[0] - hv[0], tiling * (hw[1] * y + hw[2]) - (hv[1] * y + hv[2])),
    ]
    lo = np.full(height, -np.inf)
    hi = np.full(height, np.inf)
    for a, b in conds:
        a = np.broadcast_to(np.asarray(a, np.float64), (height,))
        b = np.asarray(b, np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            root = -b / a
        pos, neg, zero = a > 0, a < 0, a == 0
        lo = np.where(pos, np.maximum(lo, root), lo)
        hi = np.where(neg, np.minimum(hi, root), hi)
        dead = zero & (b < 0)
        lo = np.where(dead, np.inf, lo)
        hi = np.where(dead, -np.inf, hi)
    ok = lo <= hi
    first = np.floor(np.clip(lo, -2, width + 2) - 0.5).astype(np.int64) - 1
    last = np.ceil(np.clip(hi, -2, width + 2) - 0.5).astype(np.int64) + 1
    first = np.clip(first, 0, width)
    last = np.clip(last, -1, width - 1)
    first = np.where(ok, first, 1)
    last = np.where(ok, last, 0)
    return first, last


def tiles(
    m: np.ndarray,
    width: int,
    height: int,
    tiling: float,
    tile: tuple[int, int],
    out: np.ndarray | None = None,
) -> int | np.ndarray:
    """Origins (x, y) of the tile_w x tile_h tiles covering every row span; written into `out`
    (int32 (N, 2) view of the tile buffer) when given, returning the count, else returned."""
    tw, th = tile
    first, last = row_spans(m, width, height, tiling)
    bands = -(-height // th)
    pad = bands * th - height
    if pad:
        first = np.concatenate([first, np.full(pad, 1)])
        last = np.concatenate([last, np.zeros(pad, np.int64)])
    bf = first.reshape(bands, th).min(axis=1)
    bl = last.reshape(bands, th).max(axis=1)
    x0 = (bf // tw) * tw
    counts = np.where(bl >= bf, (bl - x0) // tw + 1, 0)
    total = int(counts.sum())
    band = np.repeat(np.arange(bands), counts)
    start = np.cumsum(counts) - counts
    k = np.arange(total) - np.repeat(start, counts)
    xs = x0[band] + k * tw
    ys = band * th
    if out is None:
        return np.stack([xs, ys], axis=1).astype(np.int32)
    out[:total, 0] = xs
    out[:total, 1] = ys
    return total
