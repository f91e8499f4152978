"""What the image readers give: a decoded image (`LoadedImage`) and a header (`ImageInfo`);
the finite-values check of float maps; what an environment reader is given to check a
declared size with (`Limits`).

Their own module so that every reader (read.py for Pillow's formats, exr.py and tiff.py for
OpenEXR and TIFF, hdr.py for Radiance) shares them without importing another reader; and the
extensions the readers take (`FORMATS`), which write.py checks names by without importing
the readers (a render's start: docs/performance.md §7).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from ..errors import InputError
from .bands import band_rows

FORMATS = {
    ".png": "PNG",
    ".jpg": "JPEG",
    ".jpeg": "JPEG",
    ".tga": "TGA",
    ".bmp": "BMP",
    ".dds": "DDS",
    ".webp": "WEBP",
    ".tif": "TIFF",
    ".tiff": "TIFF",
    ".exr": "OpenEXR",
}
"""File extension -> the format that must decode it (Pillow's name; TIFF is read by tifffile
and OpenEXR by the OpenEXR bindings: tiff.py, exr.py)."""

MODES = {1: "L", 2: "LA", 3: "RGB", 4: "RGBA"}
"""Channels -> the mode of a LoadedImage."""


@dataclass
class LoadedImage:
    """A decoded image: `data` (H, W, C), C = len(mode) ('L', 'LA', 'RGB', 'RGBA'), uint8, or
    uint16 when the file stored more than 8 bits per channel (bits = 16), or float32 for a
    float file (OpenEXR, float TIFF; bits = 16 too), finite, as stored: what a value outside
    0..1 means is the map's (textures/floatmaps.py). UNORM: the value is data / top."""

    path: Path | None  # None: pixels made in memory, no file
    data: np.ndarray
    mode: str
    bits: int

    @property
    def size(self) -> tuple[int, int]:
        """(width, height)."""
        return self.data.shape[1], self.data.shape[0]

    @property
    def has_alpha(self) -> bool:
        return self.mode.endswith("A")

    @property
    def top(self) -> float:
        """The stored value that means 1.0 (255, 65535, or 1 for float data)."""
        return float(np.iinfo(self.data.dtype).max) if self.data.dtype.kind == "u" else 1.0

    def float_rows(self, r0: int, r1: int) -> np.ndarray:
        """Rows r0..r1 as float32 in [0, 1] (the same values for any band split)."""
        return self.data[r0:r1].astype(np.float32) / self.top

    @property
    def pixels(self) -> np.ndarray:
        """The whole image as float32 in [0, 1]: a new array of 4 bytes per value each time
        (for small images and tests; large-image code works on `float_rows` bands)."""
        return self.float_rows(0, self.data.shape[0])


@dataclass
class ImageInfo:
    """What a file's header says: size, the mode read_image will give, bits, and the bytes
    per pixel of Pillow's own decoded image (for memory estimates)."""

    path: Path
    width: int
    height: int
    mode: str
    bits: int
    pillow_bpp: int

    @property
    def channels(self) -> int:
        return len(self.mode)


class Limits(Protocol):
    """The size rule and the error of the caller of a radiance reader (hdr.read_hdr,
    exr.read_radiance): environment/limits.py is one. The reader calls `check_size` with the
    size its header declares before it decodes a pixel, and raises `bad(path, why)`'s error
    for a file it cannot read."""

    def bad(self, path: Path | str, why: str) -> Exception: ...

    def check_size(
        self, path: Path | str, width: int, height: int, decode_bpp: int = 0
    ) -> None: ...


def check_finite(a: np.ndarray, where: str) -> None:
    """InputError with the count when float texels are NaN or infinite (a band at a time)."""
    bad = 0
    step = band_rows(a.shape[1], a.shape[2] if a.ndim == 3 else 1)
    for r0 in range(0, a.shape[0], step):
        bad += int(np.count_nonzero(~np.isfinite(a[r0 : r0 + step])))
    if bad:
        raise InputError(
            f"cannot use {where}: {bad} texel value{'s' if bad > 1 else ''} NaN or infinite "
            "(expected finite values; re-export the map)"
        )
