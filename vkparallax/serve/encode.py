"""Frame encoding for the page (Pillow), chosen by the server per frame:

- `jpeg` (or `webp`) while the scene is moving: a few ms for 800x600 (measured on this
  2-core machine: JPEG q90 2-4 ms, 37-44 dB on the built-in sets; WebP q90 27-117 ms);
- `png` once it settles: lossless, so the canvas holds exactly the rendered pixels. RGB (the
  frames are opaque), zlib level 1 with the RLE strategy: 40-45 ms at 800x600 against 54-81
  ms for RGBA at level 1 and 54-420 ms at Pillow's default 6 -- the same pixels;
- `download`: the bytes `vkparallax render -o out.png` writes (its own image writer)."""

from __future__ import annotations

import io
import zlib
from pathlib import Path

import numpy as np
from PIL import Image

LIVE_FORMATS = ("jpeg", "webp")
JPEG_QUALITY = 90
WEBP_QUALITY = 90
PNG_LEVEL = 1
MIME = {"png": "image/png", "jpeg": "image/jpeg", "webp": "image/webp"}


def encode(rgba: np.ndarray, fmt: str) -> bytes:
    """(H, W, 4) uint8 -> image bytes in `fmt` (png | jpeg | webp). Frames are opaque: the
    lossy formats drop alpha, PNG keeps RGBA as `render` writes it."""
    img = Image.fromarray(np.ascontiguousarray(rgba), "RGBA")
    buf = io.BytesIO()
    if fmt == "png":
        if rgba[..., 3].min() == 255:  # opaque (every frame of ours): RGB is 1/4 less to pack
            img = img.convert("RGB")
        img.save(buf, format="PNG", compress_level=PNG_LEVEL, compress_type=zlib.Z_RLE)
    elif fmt == "jpeg":
        img.convert("RGB").save(buf, format="JPEG", quality=JPEG_QUALITY)
    elif fmt == "webp":
        img.convert("RGB").save(buf, format="WEBP", quality=WEBP_QUALITY)
    else:
        raise ValueError(f"encode: unknown format {fmt!r}")
    return buf.getvalue()


def render_png(rgba: np.ndarray) -> bytes:
    """The PNG file `vkparallax render -o x.png` writes for these pixels (its writer)."""
    from ..imageio.write import image_writer

    buf = io.BytesIO()
    image_writer(rgba, Path("x.png"))(buf)
    return buf.getvalue()
