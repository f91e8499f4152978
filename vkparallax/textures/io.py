"""Reading and writing texture image files (Pillow), with errors a person can act on.

Every reader returns float32 pixels in [0, 1] plus the bit depth the file really had, so a
16-bit height map keeps its precision all the way to the GPU (R16_UNORM). Pillow decodes
16-bit PNG colour (RGB, RGBA) and grey+alpha to 8 bits; `_png16` works around that by letting
Pillow's own decoder unfilter the rows with a raw mode that keeps both bytes.
"""

from __future__ import annotations

import struct
import warnings
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageOps, UnidentifiedImageError

from ..errors import InputError

MAX_SIZE = 16384
"""Largest accepted width or height (the Vulkan limit of most devices)."""

FORMATS = {
    ".png": "PNG",
    ".jpg": "JPEG",
    ".jpeg": "JPEG",
    ".tga": "TGA",
    ".bmp": "BMP",
    ".dds": "DDS",
}
"""File extension -> the Pillow format that must decode it."""

_EXPECTED = "a PNG, JPEG, TGA, BMP or DDS image"


@dataclass
class LoadedImage:
    """A decoded image: float32 (H, W, C) in [0, 1], C = len(mode) ('L', 'LA', 'RGB', 'RGBA');
    bits = 16 when the file stored more than 8 bits per channel."""

    path: Path
    pixels: np.ndarray
    mode: str
    bits: int

    @property
    def size(self) -> tuple[int, int]:
        """(width, height)."""
        return self.pixels.shape[1], self.pixels.shape[0]

    @property
    def has_alpha(self) -> bool:
        return self.mode.endswith("A")


def read_image(path: str | Path, what: str = "image") -> LoadedImage:
    """Decode one image file; InputError naming the file and `what` it should be otherwise."""
    path = Path(path)
    where = f"{what} {path}"
    if not path.exists():
        raise InputError(f"cannot read {where}: no such file (expected {_EXPECTED})")
    if path.is_dir():
        raise InputError(f"cannot read {where}: it is a folder (expected {_EXPECTED})")
    ext = path.suffix.lower()
    if ext not in FORMATS:
        raise InputError(
            f"cannot read {where}: unsupported extension {ext or '(none)'!r} "
            f"(expected {', '.join(FORMATS)})"
        )
    try:
        size = path.stat().st_size
        fp = path.open("rb")
    except OSError as e:
        raise InputError(f"cannot read {where}: {e.strerror or e}") from None
    with fp:
        if size == 0:
            raise InputError(f"cannot read {where}: the file is empty (expected {_EXPECTED})")
        fmt = FORMATS[ext]
        im = _open(fp, fmt, where)
        w, h = im.size
        if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
            raise InputError(
                f"cannot read {where}: {w}x{h} pixels is out of range "
                f"(expected 1..{MAX_SIZE} on each side)"
            )
        try:
            return _decode(im, fp, fmt, path)
        except InputError:
            raise
        except (OSError, SyntaxError, ValueError, EOFError, struct.error, zlib.error) as e:
            raise InputError(f"cannot read {where}: broken or truncated {fmt} data ({e})") from None


def _open(fp: object, fmt: str, where: str) -> Image.Image:
    try:
        with warnings.catch_warnings():
            # Pillow warns above MAX_IMAGE_PIXELS and refuses above twice that; the
            # per-side MAX_SIZE check follows, so only the refusal matters here.
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            return Image.open(fp, formats=[fmt])
    except Image.DecompressionBombError:
        raise InputError(
            f"cannot read {where}: too many pixels (expected at most "
            f"{2 * (Image.MAX_IMAGE_PIXELS or 0)}, Pillow's decompression-bomb guard)"
        ) from None
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError, struct.error) as e:
        actual = _sniff(fp)
        if actual and actual != fmt:
            raise InputError(
                f"cannot read {where}: the file holds {actual} data but its extension says "
                f"{fmt} (rename it to match its contents)"
            ) from None
        detail = "" if isinstance(e, UnidentifiedImageError) else f" ({e})"
        raise InputError(
            f"cannot read {where}: not a valid {fmt} file{detail} (expected {_EXPECTED})"
        ) from None


def _sniff(fp: object) -> str | None:
    """The format Pillow recognises the bytes as, if any (for the error message)."""
    try:
        fp.seek(0)  # type: ignore[attr-defined]
        with Image.open(fp) as im:  # type: ignore[arg-type]
            return im.format
    except Exception:
        return None


def _decode(im: Image.Image, fp: object, fmt: str, path: Path) -> LoadedImage:
    if fmt == "PNG":
        deep = _png16(im, fp)
        if deep is not None:
            return LoadedImage(path, deep[0], deep[1], 16)
    im.load()
    if fmt == "JPEG":
        im = ImageOps.exif_transpose(im)
    mode = im.mode
    if mode in ("I;16", "I;16B", "I;16L", "I;16N"):
        a = np.asarray(im).astype(np.float32) / 65535.0
        return LoadedImage(path, a[..., None], "L", 16)
    if mode in ("I", "F"):
        a = np.asarray(im).astype(np.float64)
        a = a / 65535.0 if mode == "I" else a
        return LoadedImage(path, np.clip(a, 0, 1).astype(np.float32)[..., None], "L", 16)
    if mode == "1":
        im, mode = im.convert("L"), "L"
    elif mode in ("P", "PA"):
        alpha = mode == "PA" or "transparency" in im.info
        mode = "RGBA" if alpha else "RGB"
        im = im.convert(mode)
    elif mode in ("La", "RGBa"):
        mode = mode.upper()
        im = im.convert(mode)
    elif mode not in ("L", "LA", "RGB", "RGBA"):
        im, mode = im.convert("RGB"), "RGB"  # CMYK, YCbCr, ...
    a = np.asarray(im, dtype=np.float32) / 255.0
    if a.ndim == 2:
        a = a[..., None]
    return LoadedImage(path, np.ascontiguousarray(a), mode, 8)


# Pillow's raw modes for a 16-bit PNG: decoding once with the big-endian and once with the
# little-endian unpacker gives the high and the low byte of every sample.
_PNG16 = {"RGBA;16B": ("RGBA", 4), "RGB;16B": ("RGB", 3), "LA;16B": ("LA", 2)}


def _png16(im: Image.Image, fp: object) -> tuple[np.ndarray, str] | None:
    """16-bit RGB/RGBA/LA PNG at full precision, or None for any other PNG."""
    if len(im.tile) != 1 or im.tile[0].args not in _PNG16:
        return None
    tile = im.tile[0]
    mode, channels = _PNG16[tile.args]

    def decode(rawmode: str, as_mode: str | None = None) -> np.ndarray:
        fp.seek(0)  # type: ignore[attr-defined]
        again = Image.open(fp, formats=["PNG"])  # type: ignore[arg-type]
        again.tile = [tile._replace(args=rawmode)]
        return np.asarray(again).astype(np.uint16)

    if mode == "LA":
        # 4 bytes a pixel, like 8-bit RGBA: unfilter as RGBA and pair the bytes up.
        b = decode("RGBA")
        v = np.stack([b[..., 0] << 8 | b[..., 1], b[..., 2] << 8 | b[..., 3]], -1)
    else:
        hi = decode(tile.args)[..., :channels]
        lo = decode(tile.args.replace("16B", "16L"))[..., :channels]
        v = hi << 8 | lo
    return (v.astype(np.float32) / 65535.0), mode


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def encode_png(pixels: np.ndarray) -> bytes:
    """PNG bytes of (H, W[, C]) uint8 or uint16 pixels, C in 1..4 (L, LA, RGB, RGBA).

    Pillow cannot write 16-bit RGB(A) or grey+alpha PNGs; this writer can (Up filter)."""
    a = np.asarray(pixels)
    if a.ndim == 2:
        a = a[..., None]
    if a.dtype not in (np.uint8, np.uint16) or a.ndim != 3 or not 1 <= a.shape[2] <= 4:
        raise ValueError(f"encode_png: expected (H, W, 1..4) uint8/uint16, got {a.shape} {a.dtype}")
    h, w, c = a.shape
    depth = 8 if a.dtype == np.uint8 else 16
    ctype = {1: 0, 2: 4, 3: 2, 4: 6}[c]
    rows = np.frombuffer(a.astype(">u2" if depth == 16 else np.uint8).tobytes(), np.uint8)
    rows = rows.reshape(h, -1)
    up = rows.copy()
    up[1:] = rows[1:] - rows[:-1]  # filter 2 (Up), modulo 256 by uint8 wrap-around
    raw = np.concatenate([np.full((h, 1), 2, np.uint8), up], axis=1).tobytes()
    return (
        b"\x89PNG\r\n\x1a\n"
        + _png_chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, ctype, 0, 0, 0))
        + _png_chunk(b"IDAT", zlib.compress(raw, 6))
        + _png_chunk(b"IEND", b"")
    )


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
    if ext not in FORMATS:
        raise InputError(
            f"cannot write {path}: unsupported extension (expected one of {', '.join(FORMATS)})"
        )
    if ext == ".png":
        path.write_bytes(encode_png(a))
        return
    if a.dtype == np.uint16:
        a = np.rint(a / 257.0).astype(np.uint8)
    mode = {1: "L", 2: "LA", 3: "RGB", 4: "RGBA"}[a.shape[2]]
    im = Image.fromarray(a[..., 0] if a.shape[2] == 1 else a, mode)
    fmt = FORMATS[ext]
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
