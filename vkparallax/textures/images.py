"""What the image readers give: a decoded image (`LoadedImage`) and a header (`ImageInfo`).

Their own module so that every reader (textures/io.py for Pillow's formats,
textures/floatmaps.py for OpenEXR and TIFF) shares them without importing another reader.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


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
