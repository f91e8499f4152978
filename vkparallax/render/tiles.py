"""Which pixels can see the quad: per image row, the exact interval of columns whose rays meet
it (four linear inequalities in the homography of vkparallax/camera.py), cut into the 8-pixel
row segments the render kernel is dispatched over (`segments`; glsl/classify.comp sorts them
into magnified ones and the rest on the device). Pixels outside every segment are background:
the renderer fills them instead of running the shader for them. `tiles` is the 16x4
work-group tiling of 0.1, kept for its tests and for comparison."""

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


def segments(
    m: np.ndarray,
    width: int,
    height: int,
    tiling: float,
    seg: int,
    group: int,
    out: np.ndarray | None = None,
) -> int | np.ndarray:
    """Origins (x, y) of `seg`-pixel row segments covering every row span exactly (one
    segment = one subgroup of the shader on lavapipe: 8 lanes of one row), padded with
    segments at y = height (no pixel) to a multiple of `group` segments (one work group).
    Written into `out` (int32 (N, 2) view of the segment buffer) when given, returning the
    count, else returned. Against work-group tiles this shades only the span's pixels plus at
    most seg - 1 per row: at 1920x1080 from the default camera 33% of the pixels instead of the
    45% that 16x4 tiles cover (the quad: 32%)."""
    first, last = row_spans(m, width, height, tiling)
    first = first & ~1  # even: the pixel pairs of a 2-pixel invocation share a 2x2 quad
    counts = np.where(last >= first, (last - first) // seg + 1, 0)
    total = int(counts.sum())
    padded = -(-total // group) * group
    row = np.repeat(np.arange(height), counts)
    start = np.cumsum(counts) - counts
    k = np.arange(total) - np.repeat(start, counts)
    xs = first[row] + k * seg
    if out is None:
        res = np.empty((padded, 2), np.int32)
    else:
        res = out
    res[:total, 0] = xs
    res[:total, 1] = row
    res[total:padded, 0] = 0
    res[total:padded, 1] = height
    return res[:padded] if out is None else padded
