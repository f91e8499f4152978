"""Image encoders: the one place that turns pixels into PNG, JPEG, WebP, AVIF, BMP or TGA bytes
(write.image_writer, write.png16_writer and animate's frame folders call it), chosen by
measurement (docs/performance.md, "Encoding"; tools/figures/png_encoders.py).

PNG, 8-bit, `--png-level`:
- `fast` (the default): fpng (the `fpng` package, Rich Geldreich's fpng), 5 ms for a 1080p
  RGBA frame against 82 ms for Pillow at level 1 and 290 ms at Pillow's default 6, files
  ~1.2x Pillow level 6's -- the encoder no longer dominates a batch;
- `0`-`9`: Pillow's zlib levels (Pillow is built with zlib-ng), for smaller files.
PNG, 16-bit: imageio/png.py (Pillow cannot write 16-bit RGB(A); fpng writes 8 bits only) at the
zlib level given, `fast` as level 1.
JPEG, WebP, AVIF: Pillow (AVIF built in since Pillow 11.2), `--quality` 1-100 (default:
Pillow's own per format: JPEG 75, WebP 80, AVIF 75).

Each (format, level, quality) maps to exactly one encoder, never to "whichever is installed":
the bytes of an output are the same on every install (tests compare files)."""

from __future__ import annotations

import io
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import BinaryIO

import numpy as np

from ..errors import UsageError

PNG_LEVELS = ("fast", *(str(n) for n in range(10)))
"""The values of --png-level."""
FAST = "fast"
QUALITY_FORMATS = ("JPEG", "WEBP", "AVIF")
"""Pillow formats that take --quality."""


def png_level(text: str | int) -> str:
    """A --png-level value checked (UsageError), as its canonical string."""
    v = str(text).strip().lower()
    if v not in PNG_LEVELS:
        raise UsageError(f"bad value --png-level {text}: expected fast or 0-9")
    return v


def quality(text: str | int | None) -> int | None:
    """A --quality value checked (UsageError): 1-100, or None for the format's default."""
    if text is None:
        return None
    try:
        q = int(str(text).strip())
    except ValueError:
        q = 0
    if not 1 <= q <= 100:
        raise UsageError(f"bad value --quality {text}: expected an integer 1-100")
    return q


@dataclass(frozen=True)
class Encoding:
    """How images are encoded: the PNG level (`fast` or 0-9) and the lossy quality (None:
    the format's default). Plain values, so it travels to batch workers."""

    png_level: str = FAST
    quality: int | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "png_level", png_level(self.png_level))
        object.__setattr__(self, "quality", quality(self.quality))

    @property
    def zlib_level(self) -> int:
        """The zlib level of the PNGs that take one (16-bit, `fast` as 1)."""
        return 1 if self.png_level == FAST else int(self.png_level)


DEFAULT = Encoding()


def _fpng() -> Callable[[np.ndarray], bytes]:
    try:
        import fpng
    except ImportError:  # a core dependency: a broken install, said in one line
        raise UsageError(
            "--png-level fast needs the fpng package (a vkparallax dependency): pip install "
            "fpng, or give --png-level 0-9"
        ) from None
    return fpng.from_ndarray


def png8(rgba: np.ndarray, enc: Encoding = DEFAULT) -> bytes:
    """PNG bytes of (H, W, 4) uint8 RGBA (8 bits per channel, alpha kept)."""
    a = np.ascontiguousarray(rgba, np.uint8)
    if a.ndim != 3 or a.shape[2] != 4:
        raise ValueError(f"png8: expected (H, W, 4) uint8, got {a.shape}")
    if enc.png_level == FAST:
        return _fpng()(a)
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(a, "RGBA").save(buf, format="PNG", compress_level=int(enc.png_level))
    return buf.getvalue()


def png16(pixels: np.ndarray, enc: Encoding = DEFAULT) -> bytes:
    """PNG bytes of (H, W, 1..4) uint16 (or uint8) pixels at the zlib level of `enc`."""
    from .png import encode_png

    return encode_png(pixels, level=enc.zlib_level)


def encode(rgba: np.ndarray, fmt: str, enc: Encoding = DEFAULT) -> bytes:
    """(H, W, 4) uint8 RGBA as `fmt` (a Pillow format name: PNG, JPEG, WEBP, AVIF, BMP, TGA);
    JPEG and BMP drop alpha."""
    if fmt == "PNG":
        return png8(rgba, enc)
    from PIL import Image

    img = Image.fromarray(np.ascontiguousarray(rgba, np.uint8), "RGBA")
    if fmt in ("JPEG", "BMP"):
        img = img.convert("RGB")
    kw: dict[str, object] = {}
    if fmt in QUALITY_FORMATS and enc.quality is not None:
        kw["quality"] = enc.quality
    buf = io.BytesIO()
    img.save(buf, format=fmt, **kw)
    return buf.getvalue()


def check_format(fmt: str, shown: Path | str) -> None:
    """UsageError, before any work, for a format this Pillow cannot write (AVIF before
    Pillow 11.2)."""
    if fmt == "AVIF":
        from PIL import features

        if not features.check("avif"):
            raise UsageError(
                f"bad value {shown}: this Pillow cannot write AVIF (needs Pillow >= 11.2 "
                "built with libavif); expected another extension such as .webp"
            )


def write_bytes(dest: Path | BinaryIO, data: bytes) -> None:
    """`data` into a path or an open binary file (the writers' two kinds of target)."""
    if isinstance(dest, (str, Path)):
        with open(dest, "wb") as f:
            f.write(data)
    else:
        dest.write(data)
