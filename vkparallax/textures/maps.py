"""Maps made in row bands: a colour, height or normal map as a function of a row range.

A 16384x8192 map is 134 M texels: as float64 unit normals that is 3.2 GB, where its texels
are 512 MB. So the maps of a file material (and of `vkparallax bake`) are kept as the decoded
file (uint8/uint16) plus a recipe, and every whole-image step -- normals from a height,
decoding a normal map, blurring a luminance, the mip chain -- runs on a few hundred rows at
a time. Each recipe does, per element, exactly the float operations the whole-array code did,
so the values are the same bits for any band split (tests/test_sizes.py checks that).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from ..imageio.bands import band_rows
from ..imageio.images import LoadedImage


@dataclass(frozen=True)
class RowMap:
    """A (height, width, channels) map whose rows r0..r1 `rows(r0, r1)` computes (float32 or
    float64, shape (r1 - r0, width, channels)); nothing of it is kept between calls."""

    width: int
    height: int
    channels: int
    rows: Callable[[int, int], np.ndarray]

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.height, self.width, self.channels

    def band(self) -> int:
        """Rows per band (about io.BAND_BYTES of float32)."""
        return band_rows(self.width, self.channels)

    def bands(self) -> Iterator[np.ndarray]:
        """Every row, top to bottom, a band at a time."""
        step = self.band()
        for r0 in range(0, self.height, step):
            yield self.rows(r0, min(self.height, r0 + step))

    def full(self, dtype: type = np.float32) -> np.ndarray:
        """The whole map as one array of `dtype` (filled band by band)."""
        out: np.ndarray = np.empty(self.shape, dtype)
        step = self.band()
        for r0 in range(0, self.height, step):
            r1 = min(self.height, r0 + step)
            out[r0:r1] = self.rows(r0, r1)
        return out

    def gather(self, idx: np.ndarray) -> np.ndarray:
        """The rows at indices `idx` (in range, e.g. wrapped around), fetched by runs of
        consecutive indices."""
        idx = np.asarray(idx)
        cut = np.flatnonzero(np.diff(idx) != 1) + 1
        parts = [self.rows(int(run[0]), int(run[-1]) + 1) for run in np.split(idx, cut)]
        return parts[0] if len(parts) == 1 else np.concatenate(parts)

    def map(self, fn: Callable[[np.ndarray], np.ndarray], channels: int | None = None) -> RowMap:
        """This map with `fn` applied to each band (an elementwise step, e.g. 1 - h)."""
        return RowMap(
            self.width,
            self.height,
            self.channels if channels is None else channels,
            lambda r0, r1: fn(self.rows(r0, r1)),
        )


def array_map(a: np.ndarray) -> RowMap:
    """A map over an existing (H, W) or (H, W, C) array (rows are views, not copies)."""
    a = np.asarray(a)
    if a.ndim == 2:
        return RowMap(a.shape[1], a.shape[0], 1, lambda r0, r1: a[r0:r1, :, None])
    return RowMap(a.shape[1], a.shape[0], a.shape[2], lambda r0, r1: a[r0:r1])


def image_map(img: LoadedImage, channels: slice = slice(None)) -> RowMap:
    """A decoded image's channels as float32 in [0, 1] (`img.pixels[..., channels]`)."""
    c = len(range(*channels.indices(img.data.shape[2])))
    hgt, wid = img.data.shape[:2]
    return RowMap(wid, hgt, c, lambda r0, r1: img.float_rows(r0, r1)[..., channels])
