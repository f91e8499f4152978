"""TIFF maps through tifffile: Pillow reads a 16-bit RGB(A) TIFF as 8 bits without a word and
cannot read float RGB at all, so tifffile (pure Python, numpy only; imported only when a TIFF
is read) reads every TIFF it has a decoder for (none, deflate, packbits, lzma). A compression
it lacks without the optional `imagecodecs` package (LZW, JPEG) goes to Pillow when Pillow is
exact for that layout (8-bit, 16-bit grey, float grey), and is an error saying so otherwise.

Returns a `LoadedImage`: uint8/uint16 as stored, float data as float32 (bits 16, finite)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from .images import MODES, ImageInfo, LoadedImage, check_finite


def _tifffile(where: str):  # noqa: ANN202 (the module)
    try:
        import tifffile
    except ImportError:
        raise InputError(
            f"cannot read {where}: the tifffile package is not installed (pip install tifffile)"
        ) from None
    return tifffile


def probe_tiff(path: Path) -> ImageInfo | None:
    """The first page's header: size, mode and bits (no pixel decoded)."""
    try:
        import tifffile

        with tifffile.TiffFile(str(path)) as t:
            p = t.pages[0]
            if not isinstance(p, tifffile.TiffPage):
                return None
            shape, dtype = p.shape, np.dtype(p.dtype)
            spp = int(p.samplesperpixel)
    except Exception:
        return None
    if len(shape) < 2:
        return None
    if spp > 1 and len(shape) >= 3 and shape[0] == spp and shape[-1] != spp:  # planar
        h, w = shape[1], shape[2]
    else:
        h, w = shape[0], shape[1]
    c = min(spp, 4)
    bits = 8 if dtype.itemsize == 1 else 16
    return ImageInfo(path, int(w), int(h), MODES[c], bits, dtype.itemsize * spp * 2)


def read_tiff_map(path: Path, where: str, max_size: int) -> LoadedImage | None:
    """A TIFF map at its stored precision (module docstring); None: Pillow reads it exactly
    where tifffile lacks its decoder (read.read_image then does)."""
    tifffile = _tifffile(where)
    info = probe_tiff(path)
    if info is None:
        raise InputError(f"cannot read {where}: not a valid TIFF file (expected a TIFF image)")
    if not (1 <= info.width <= max_size and 1 <= info.height <= max_size):
        raise InputError(
            f"cannot read {where}: {info.width}x{info.height} pixels is out of range "
            f"(expected 1..{max_size} on each side)"
        )
    try:
        with tifffile.TiffFile(str(path)) as t:
            page = t.pages[0]
            a = page.asarray()
            planar = int(page.planarconfig) == 2 and a.ndim == 3
    except ValueError as e:
        if "imagecodecs" not in str(e):
            raise InputError(f"cannot read {where}: broken or truncated TIFF data ({e})") from None
        _pillow_is_exact(where, info, str(e))
        return None
    except Exception as e:  # tifffile raises many kinds on a corrupt file
        raise InputError(f"cannot read {where}: broken or truncated TIFF data ({e})") from None
    if planar:
        a = np.moveaxis(a, 0, -1)
    if a.ndim == 2:
        a = a[..., None]
    if a.ndim != 3:
        raise InputError(f"cannot read {where}: a TIFF of shape {a.shape} (expected one image)")
    a = a[..., :4]
    return _stored(path, a, where)


def _stored(path: Path, a: np.ndarray, where: str) -> LoadedImage:
    """Samples as LoadedImage keeps them: uint8/uint16 as is, other ints to 16 bits, float
    as float32 (finite)."""
    mode = MODES[a.shape[2]]
    if a.dtype == np.uint8:
        return LoadedImage(path, np.ascontiguousarray(a), mode, 8)
    if a.dtype == np.uint16:
        return LoadedImage(path, np.ascontiguousarray(a), mode, 16)
    if a.dtype.kind == "f":
        f = a.astype(np.float32, copy=False)
        check_finite(f, where)
        return LoadedImage(path, f, mode, 16)
    if a.dtype.kind in "ui":  # 32-bit integers: 65535 = 1, as Pillow's mode 'I' is read
        return LoadedImage(path, np.clip(a, 0, 65535).astype(np.uint16), mode, 16)
    raise InputError(f"cannot read {where}: TIFF samples of type {a.dtype} are not read")


def _pillow_is_exact(where: str, info: ImageInfo, why: str) -> None:
    """InputError for a TIFF tifffile cannot decode here and Pillow would read at 8 bits."""
    if info.bits > 8 and info.channels > 1:
        raise InputError(
            f"cannot read {where}: a {info.mode} TIFF of more than 8 bits with a compression "
            f"tifffile reads only with imagecodecs ({why.split(' requires')[0]}); Pillow "
            "would read it at 8 bits: pip install imagecodecs, or save it uncompressed or "
            "with deflate"
        )
