"""Whole-image work in row bands: the size of a band, so that no reader or writer makes a
float copy of a whole large image (a 16384x8192 RGB file is 384 MB as uint8, 1.5 GB as
float32)."""

from __future__ import annotations

BAND_BYTES = 8 << 20
"""Size of the row bands that whole-image work is done in (float32 bytes per band)."""


def band_rows(width: int, channels: int, itemsize: int = 4) -> int:
    """Rows per band so that one band of `channels` values of `itemsize` bytes is about
    BAND_BYTES."""
    return max(1, BAND_BYTES // max(1, width * channels * itemsize))
