"""Reading image files (Pillow's formats here; TIFF: tiff.py, OpenEXR: exr.py), with errors a
person can act on: the file's kind (a folder, a FIFO) and its header's size are checked before
a pixel is decoded.

Every reader returns the pixels in their storage type (uint8, or uint16 when the file stored
more than 8 bits, so a 16-bit height map keeps its precision all the way to the GPU:
R16_UNORM) -- never a float copy of the whole image: a 16384x8192 RGB file is 384 MB as
uint8 and would be 1.5 GB as float32. Consumers convert row bands (`LoadedImage.float_rows`).
Pillow decodes 16-bit PNG colour (RGB, RGBA) and grey+alpha to 8 bits; `_png16` works around
that by letting Pillow's own decoder unfilter the rows with a raw mode that keeps both bytes.
"""

from __future__ import annotations

import struct
import warnings
import zlib
from pathlib import Path
from typing import BinaryIO

import numpy as np
from PIL import Image, ImageFile, ImageOps, UnidentifiedImageError

from ..errors import InputError
from ..tonemap import quantise
from .bands import band_rows
from .exr import probe_exr, read_exr, read_exr_map
from .images import FORMATS as FORMATS  # (re-exported: the readers' table)
from .images import ImageInfo, LoadedImage
from .tiff import probe_tiff, read_tiff_map

MAX_SIZE = 16384
"""Largest accepted width or height (the Vulkan limit of most devices)."""

_EXPECTED = "a PNG, JPEG, TGA, BMP, DDS, WebP, TIFF or OpenEXR image"


def read_image(path: str | Path, what: str = "image") -> LoadedImage:
    """Decode one image file; InputError naming the file and `what` it should be otherwise."""
    path = Path(path)
    where = f"{what} {path}"
    if not path.exists():
        raise InputError(f"cannot read {where}: no such file (expected {_EXPECTED})")
    if path.is_dir():
        raise InputError(f"cannot read {where}: it is a folder (expected {_EXPECTED})")
    if not path.is_file():  # never opened: a FIFO would wait for a writer, a device never end
        raise InputError(
            f"cannot read {where}: not a regular file (a FIFO, socket or device; "
            f"expected {_EXPECTED})"
        )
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
        if fmt in ("TIFF", "OpenEXR"):
            fp.close()
            read = read_tiff_map if fmt == "TIFF" else read_exr_map
            img = read(path, where, MAX_SIZE)
            return read_with_pillow(path, fmt, where) if img is None else img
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


def read_with_pillow(path: Path, fmt: str, where: str) -> LoadedImage:
    """Decode `path` as `fmt` through Pillow (read_image's path for Pillow's formats)."""
    try:
        fp = path.open("rb")
    except OSError as e:
        raise InputError(f"cannot read {where}: {e.strerror or e}") from None
    with fp:
        im = _open(fp, fmt, where)
        try:
            return _decode(im, fp, fmt, path)
        except (OSError, SyntaxError, ValueError, EOFError, struct.error, zlib.error) as e:
            raise InputError(f"cannot read {where}: broken or truncated {fmt} data ({e})") from None


def _open(fp: BinaryIO, fmt: str, where: str) -> Image.Image:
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


def _sniff(fp: BinaryIO) -> str | None:
    """The format Pillow recognises the bytes as, if any (for the error message)."""
    try:
        fp.seek(0)
        with Image.open(fp) as im:
            return im.format
    except Exception:
        return None


def probe(path: str | Path) -> ImageInfo | None:
    """The header of an image file without decoding it (milliseconds, any size); None when
    it cannot be read (read_image then says why)."""
    path = Path(path)
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None or not path.is_file():
        return None
    if fmt in ("TIFF", "OpenEXR"):
        return (probe_tiff if fmt == "TIFF" else probe_exr)(path)
    try:
        with path.open("rb") as fp, warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            im = Image.open(fp, formats=[fmt])
            w, h, mode = im.size[0], im.size[1], im.mode
            raw = im.tile[0].args if len(im.tile) == 1 and fmt == "PNG" else None
    except Exception:
        return None
    if fmt == "JPEG" and mode not in ("L", "RGB"):
        mode = "RGB"
    deep = raw in _PNG16
    bits = 16 if deep or mode.startswith("I") or mode == "F" else 8
    out = {"1": "L", "P": "RGBA", "PA": "RGBA", "La": "LA", "RGBa": "RGBA"}.get(mode, mode)
    out = _PNG16[raw][0] if deep and isinstance(raw, str) else out
    if out.startswith("I") or out == "F":
        out = "L"
    elif out not in ("L", "LA", "RGB", "RGBA"):
        out = "RGB"
    # Pillow's image while it is copied out: 1, 2 or 4 bytes a pixel, plus the converted
    # copy of a palette / bilevel image and the turned copy of a JPEG (EXIF orientation).
    bpp = {"1": 2, "L": 1, "P": 5, "PA": 6, "I;16": 2, "I;16B": 2, "I;16L": 2, "I;16N": 2}
    return ImageInfo(path, w, h, out, bits, bpp.get(mode, 4) * (2 if fmt == "JPEG" else 1))


def _array(im: Image.Image, dtype: type | None = None) -> np.ndarray:
    """`im` as a numpy array, copied in row bands: np.asarray of a whole image goes through
    tobytes(), which holds the encoded chunks and their join (two more image copies)."""
    w, h = im.size
    first = np.asarray(im.crop((0, 0, w, 1)))
    shape = (h, w) + first.shape[2:]
    out = np.empty(shape, dtype or first.dtype)
    step = band_rows(w, int(np.prod(shape[2:], dtype=np.int64)), first.itemsize)
    for r0 in range(0, h, step):
        r1 = min(h, r0 + step)
        out[r0:r1] = np.asarray(im.crop((0, r0, w, r1)))
    return out


def _decode(im: Image.Image, fp: BinaryIO, fmt: str, path: Path) -> LoadedImage:
    if fmt == "PNG":
        deep = _png16(im, fp)
        if deep is not None:
            return LoadedImage(path, deep[0], deep[1], 16)
    im.load()
    if fmt == "JPEG":
        im = ImageOps.exif_transpose(im)
    mode = im.mode
    if mode in ("I;16", "I;16B", "I;16L", "I;16N"):
        return LoadedImage(path, _array(im, np.uint16)[..., None], "L", 16)
    if mode in ("I", "F"):
        a = _array(im)
        if mode == "I":  # 32-bit integers, 65535 = 1 (x / 65535 rounds as in float32)
            a = np.clip(a, 0, 65535).astype(np.uint16)
        else:
            a = np.clip(a, 0, 1).astype(np.float32)
        return LoadedImage(path, a[..., None], "L", 16)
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
    a = _array(im)
    if a.ndim == 2:
        a = a[..., None]
    return LoadedImage(path, a, mode, 8)


# Pillow's raw modes for a 16-bit PNG: decoding once with the big-endian and once with the
# little-endian unpacker gives the high and the low byte of every sample.
_PNG16 = {"RGBA;16B": ("RGBA", 4), "RGB;16B": ("RGB", 3), "LA;16B": ("LA", 2)}


def _png16(im: Image.Image, fp: BinaryIO) -> tuple[np.ndarray, str] | None:
    """16-bit RGB/RGBA/LA PNG at full precision (uint16), or None for any other PNG."""
    if not isinstance(im, ImageFile.ImageFile) or len(im.tile) != 1:
        return None
    tile = im.tile[0]
    if not isinstance(tile.args, str) or tile.args not in _PNG16:
        return None
    mode, channels = _PNG16[tile.args]
    w, h = im.size
    out = np.empty((h, w, channels), np.uint16)

    def decode(rawmode: str) -> Image.Image:
        fp.seek(0)
        again = Image.open(fp, formats=["PNG"])
        again.tile = [tile._replace(args=rawmode)]
        again.load()
        return again

    step = band_rows(w, 4, 2)
    if mode == "LA":
        # 4 bytes a pixel, like 8-bit RGBA: unfilter as RGBA and pair the bytes up.
        b = decode("RGBA")
        for r0 in range(0, h, step):
            r1 = min(h, r0 + step)
            x = np.asarray(b.crop((0, r0, w, r1))).astype(np.uint16)
            out[r0:r1, :, 0] = x[..., 0] << 8 | x[..., 1]
            out[r0:r1, :, 1] = x[..., 2] << 8 | x[..., 3]
        del b  # (not close(): that closes the caller's file)
        return out, mode
    for rawmode, shift in ((tile.args, 8), (tile.args.replace("16B", "16L"), 0)):
        b = decode(rawmode)
        for r0 in range(0, h, step):
            r1 = min(h, r0 + step)
            part = np.asarray(b.crop((0, r0, w, r1)))[..., :channels].astype(np.uint16) << shift
            if shift:
                out[r0:r1] = part
            else:
                out[r0:r1] |= part
        del b  # (not close(): that closes the caller's file)
    return out, mode


def read_rgba(path: Path) -> np.ndarray:
    """(H, W, 4) uint8 of an image file, for comparing and showing renders (compare, the
    contact sheet; a map keeps its precision through read_image); InputError naming the file
    otherwise. An .exr (the linear radiance vkparallax writes) is read as its values clipped
    to [0, 1] at 8 bits, not through a display transform: the figures are then in units of
    1/255 of radiance 1."""
    if not path.is_file():
        raise InputError(f"cannot read {path}: no such file")
    if path.suffix.lower() == ".exr":
        return _read_exr_rgba(path)
    try:
        with Image.open(path) as im:
            return np.asarray(im.convert("RGBA"))
    except (UnidentifiedImageError, OSError, ValueError) as e:
        raise InputError(f"cannot read {path}: not an image Pillow can decode ({e})") from None


def _read_exr_rgba(path: Path) -> np.ndarray:
    try:
        data = np.asarray(read_exr(path), np.float64)
    except (RuntimeError, OSError, ValueError) as e:
        raise InputError(f"cannot read {path}: not an OpenEXR image ({e})") from None
    out = np.full(data.shape[:2] + (4,), 255, np.uint8)
    out[..., : data.shape[2]] = quantise(np.nan_to_num(data[..., :4], nan=0.0))
    return out
