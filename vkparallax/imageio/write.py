"""Writing images: the write(tmp) functions of every image a command or library part saves
(output.py's `atomic_write` and `Outputs` put them in place), chosen by the name's extension,
and the checks of an output name made before any work.

- a render's 8-bit image: PNG, JPEG, WebP, AVIF, BMP, TGA through the encoders of encode.py
  (`image_writer`, IMAGE_FORMATS); its linear radiance as OpenEXR (exr.py: `exr_writer`);
  16 bits as PNG (`png16_writer`: Pillow writes 16-bit greyscale PNGs but not 16-bit RGB(A)
  ones, so png.py's encoder does);
- the hit depth (.npy / 16-bit grey .png: `depth_writer`);
- texture maps (`write_image`: PNG at 8 or 16 bits, JPEG, TGA, BMP, WebP, DDS raw/BC1/BC3).

OpenEXR is optional (the `exr` extra): its bindings are imported only when an .exr is asked
for, and their absence is one line naming the extra (exit 2) before any work."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO

import numpy as np
from PIL import Image

from ..errors import InputError, UsageError
from .bands import band_rows
from .encode import DEFAULT as DEFAULT_ENCODING
from .encode import Encoding, check_format, encode, write_bytes
from .exr import openexr
from .images import FORMATS
from .png import write_png

IMAGE_FORMATS: dict[str, str] = {
    ".png": "PNG",
    ".jpg": "JPEG",
    ".jpeg": "JPEG",
    ".bmp": "BMP",
    ".tga": "TGA",
    ".webp": "WEBP",
    ".avif": "AVIF",
    ".exr": "EXR",
}
"""The image files a render can write: extension -> Pillow format (the one table every
command's image outputs and their error message come from; JPEG and BMP drop alpha). EXR is
not Pillow's: a frame's linear radiance (spec §7), written by exr.exr_writer
(output.frame_writer picks it); an 8-bit image cannot be saved as one."""


def accepted_extensions() -> str:
    """The accepted image extensions as an error message lists them."""
    return ", ".join(IMAGE_FORMATS)


BIT_DEPTHS = (8, 16)
HDR_SUFFIXES = tuple(k for k, v in IMAGE_FORMATS.items() if v == "EXR")
"""Output extensions written as linear radiance (not through Pillow)."""


def is_hdr(path: Path) -> bool:
    """Whether an output name asks for linear radiance (.exr)."""
    return Path(path).suffix.lower() in HDR_SUFFIXES


DEPTH_PNG_MAX = 65534
"""16-bit depth PNG: depth / height_scale * DEPTH_PNG_MAX; 65535 marks pixels off the quad."""


def check_output(path: Path, bit_depth: int = 8, flag: str = "--output") -> None:
    """UsageError, before any work, for an output name the writers cannot write: an unknown
    extension, .exr without the OpenEXR bindings, 16 bits to anything but .png (an .exr
    included: its depth is --exr-type)."""
    if bit_depth not in BIT_DEPTHS:
        raise UsageError(f"bad value --bit-depth {bit_depth}: expected 8 or 16")
    if is_hdr(path):
        if bit_depth != 8:
            raise UsageError(
                f"bad value --bit-depth {bit_depth}: {path} is an .exr, whose channels are "
                "floats (--exr-type half or float); --bit-depth 16 writes a .png"
            )
        openexr()
        return
    fmt = image_format(path, flag)
    if bit_depth not in BIT_DEPTHS:
        raise UsageError(f"bad value --bit-depth {bit_depth}: expected 8 or 16")
    if bit_depth == 16 and fmt != "PNG":
        raise UsageError(f"bad value {flag} {path}: --bit-depth 16 writes PNG, expected a .png")
    check_format(fmt, path)


def needs_radiance(path: Path, bit_depth: int = 8) -> bool:
    """Whether writing `path` needs the render's linear radiance (.exr, 16-bit PNG)."""
    return is_hdr(path) or bit_depth == 16


def png16_writer(rgba16: np.ndarray, encoding: Encoding | None = None) -> Callable[[Path], None]:
    """A write(tmp) saving (H, W, 3|4) uint16 as a 16-bit PNG (png.py: Pillow cannot) at
    the zlib level of `encoding` (encode.py)."""
    data = np.ascontiguousarray(rgba16, np.uint16)
    level = (encoding or DEFAULT_ENCODING).zlib_level
    return lambda tmp: write_png(tmp, data, level)


def image_format(path: Path, flag: str = "--output") -> str:
    """The Pillow format for an output name (UsageError listing IMAGE_FORMATS for any
    other extension); `-` (stdout) is PNG."""
    if str(path) == "-":  # the output name for stdout (output.STDOUT)
        return "PNG"
    fmt = IMAGE_FORMATS.get(Path(path).suffix.lower())
    if fmt is None:
        raise UsageError(
            f"bad value {flag} {path}: expected an image name ending in one of "
            f"{accepted_extensions()} (or - for PNG on stdout)"
        )
    return fmt


def image_writer(
    rgba: np.ndarray, path: Path, encoding: Encoding | None = None
) -> Callable[[Path | BinaryIO], None]:
    """A write(tmp) function saving (H, W, 4) uint8 in the format `path`'s extension names,
    encoded as `encoding` says (encode.py: --png-level, --quality; None: the defaults)."""
    fmt = image_format(path)
    if fmt == "EXR":
        raise UsageError(
            f"bad value {path}: .exr holds a render's linear radiance (render and batch "
            "frames); expected an 8-bit image name here such as .png"
        )
    check_format(fmt, path)
    pixels = np.ascontiguousarray(rgba, np.uint8)
    enc = encoding or DEFAULT_ENCODING
    return lambda tmp: write_bytes(tmp, encode(pixels, fmt, enc))


def rgba_png_writer(rgba: np.ndarray) -> Callable[[Path], None]:
    """A write(tmp) saving (H, W, 4) uint8 as an RGBA PNG at Pillow's default zlib level (the
    magnified diff images of compare and the tests: small files, no speed to win)."""
    img = np.ascontiguousarray(rgba, np.uint8)
    return lambda tmp: Image.fromarray(img, "RGBA").save(tmp, format="PNG")


def depth_writer(depth: np.ndarray, height_scale: float, path: Path) -> Callable[[Path], None]:
    """A write(tmp) for per-pixel depth (H, W) float, UV units, NaN off the quad: .npy as is
    (float32), .png as 16-bit grey normalised by height_scale (DEPTH_PNG_MAX)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".npy":
        d = depth.astype(np.float32)

        def write_npy(tmp: Path) -> None:
            with open(tmp, "wb") as f:
                np.save(f, d)

        return write_npy
    if suffix != ".png":
        raise UsageError(f"bad value --depth-out {path}: expected a .png or .npy file name")
    q = depth_png_values(depth, height_scale)
    return lambda tmp: Image.fromarray(q).save(tmp, format="PNG")


def depth_png_values(depth: np.ndarray, height_scale: float) -> np.ndarray:
    """The (H, W) uint16 grey of a depth PNG: depth / height_scale * DEPTH_PNG_MAX, 65535
    off the quad (also what `view` and `serve` show, reduced to 8 bits: vkparallax.passes)."""
    scale = DEPTH_PNG_MAX / height_scale if height_scale > 0 else 0.0
    with np.errstate(invalid="ignore"):
        q = np.clip(np.rint(np.nan_to_num(depth, nan=0.0) * scale), 0, DEPTH_PNG_MAX)
    return np.where(np.isfinite(depth), q, 65535).astype(np.uint16)


WRITE_FORMATS = {k: v for k, v in FORMATS.items() if v not in ("TIFF", "OpenEXR")}
"""The extensions write_image writes (through Pillow)."""

DDS_FORMATS = ("raw", "bc1", "bc3")
"""DDS encodings we write. Not BC2: Pillow 13's DXT3 encoder scrambles the alpha nibbles
(a constant alpha 100 comes back as 68/102 alternating); BC2 files load fine."""


_DDS_PILLOW = {"bc1": "DXT1", "bc3": "DXT5"}


def write_image(path: str | Path, pixels: np.ndarray, *, dds_format: str = "raw") -> None:
    """Write (H, W[, C]) uint8/uint16 pixels; the format follows the extension.

    PNG keeps 16 bits; other formats are written at 8 bits. DDS: uncompressed, or BC1/BC3
    (Pillow's encoder). Not atomic: wrap in vkparallax.output.atomic_write."""
    path = Path(path)
    a = np.asarray(pixels)
    if a.ndim == 2:
        a = a[..., None]
    ext = path.suffix.lower()
    if ext not in WRITE_FORMATS:
        raise InputError(
            f"cannot write {path}: unsupported extension (expected one of "
            f"{', '.join(WRITE_FORMATS)})"
        )
    if ext == ".png":
        write_png(path, a)
        return
    if a.dtype == np.uint16:
        a8 = np.empty(a.shape, np.uint8)
        step = band_rows(a.shape[1], a.shape[2], 8)
        for r0 in range(0, a.shape[0], step):
            a8[r0 : r0 + step] = np.rint(a[r0 : r0 + step] / 257.0)
        a = a8
    mode = {1: "L", 2: "LA", 3: "RGB", 4: "RGBA"}[a.shape[2]]
    im = Image.fromarray(a[..., 0] if a.shape[2] == 1 else a, mode)
    fmt = WRITE_FORMATS[ext]
    if fmt == "JPEG" and mode in ("LA", "RGBA"):
        im = im.convert("L" if mode == "LA" else "RGB")
    kw: dict = {}
    if dds_format not in DDS_FORMATS:
        raise ValueError(f"write_image: dds_format {dds_format!r} not in {DDS_FORMATS}")
    if fmt == "DDS" and dds_format != "raw":
        kw["pixel_format"] = _DDS_PILLOW[dds_format]
        if im.mode != "RGBA":
            im = im.convert("RGBA")
    if fmt == "JPEG":
        kw["quality"] = 95
    im.save(path, format=fmt, **kw)
