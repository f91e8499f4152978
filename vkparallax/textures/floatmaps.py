"""Map files Pillow does not read exactly: OpenEXR (float) and TIFF (8/16/32-bit, float).

- **OpenEXR** through the OpenEXR bindings (the `exr` extra): RGB, RGBA, Y, YA or any single
  channel, half or float, any compression and scanline or tiled, as OpenEXR reads them. The
  header is read first (its data window gives the size, checked before any pixel is
  decoded). Values stay float32; NaN or infinite texels are an error naming the map and
  their count (a silent 0 or 1 would render wrong).
- **TIFF** through tifffile: Pillow reads a 16-bit RGB(A) TIFF as 8 bits without a word and
  cannot read float RGB at all, so tifffile (pure Python, numpy only) reads every TIFF it
  has a decoder for (none, deflate, packbits, lzma). A compression it lacks without the
  optional `imagecodecs` package (LZW, JPEG) goes to Pillow when Pillow is exact for that
  layout (8-bit, 16-bit grey, float grey), and is an error saying so otherwise.

Both return a `io.LoadedImage`: uint8/uint16 as stored, float data as float32 (bits 16).
What a float value means is the caller's: a data map is clipped to 0..1, a signed normal
map (any value below 0) is re-encoded as n * 0.5 + 0.5 by `as_encoded_normals`, a float
colour map is linear and is sRGB-encoded to 16 bits by `srgb16`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import InputError
from ..png import band_rows
from .images import ImageInfo, LoadedImage

MODES = {1: "L", 2: "LA", 3: "RGB", 4: "RGBA"}


# --- OpenEXR ---------------------------------------------------------------------------


def _openexr(where: str):  # noqa: ANN202 (the module)
    try:
        import OpenEXR
    except ImportError:
        raise InputError(
            f"cannot read {where}: the OpenEXR Python bindings are not installed "
            "(pip install 'vkparallax[exr]')"
        ) from None
    return OpenEXR


def _exr_layout(names: list[str]) -> list[str] | None:
    """The channels to read, in order (R, G, B[, A] / Y[, A] / one channel), or None."""
    have = set(names)
    for want in (["R", "G", "B", "A"], ["R", "G", "B"], ["Y", "A"], ["Y"]):
        if set(want) <= have:
            return want
    return names if len(names) == 1 else None


def probe_exr(path: Path) -> ImageInfo | None:
    """The header of an OpenEXR map: size and the mode read_exr_map gives."""
    try:
        import OpenEXR

        f = OpenEXR.File(str(path), header_only=True)
        hdr = f.header()
        lo, hi = hdr["dataWindow"]
        names = [c.name for c in hdr["channels"]]
    except Exception:
        return None
    layout = _exr_layout(names)
    if layout is None:
        return None
    w, h = int(hi[0] - lo[0] + 1), int(hi[1] - lo[1] + 1)
    # OpenEXR hands back each channel (half or float) and the stacked float32 copy
    return ImageInfo(path, w, h, MODES[len(layout)], 16, 8 * len(layout))


def read_exr_map(path: Path, where: str, max_size: int) -> LoadedImage:
    """(H, W, C) float32 of an OpenEXR map; InputError naming `where` otherwise."""
    exr = _openexr(where)
    info = probe_exr(path)
    if info is None:
        raise InputError(
            f"cannot read {where}: not an OpenEXR file with R,G,B(,A), Y(,A) or a single channel"
        )
    if not (1 <= info.width <= max_size and 1 <= info.height <= max_size):
        raise InputError(
            f"cannot read {where}: {info.width}x{info.height} pixels is out of range "
            f"(expected 1..{max_size} on each side)"
        )
    try:
        with exr.File(str(path), separate_channels=True) as f:
            chans = f.channels()
            layout = _exr_layout(list(chans))
            assert layout is not None
            out = np.empty((info.height, info.width, len(layout)), np.float32)
            for i, name in enumerate(layout):
                out[..., i] = chans[name].pixels
                del chans[name]
    except (RuntimeError, ValueError, OSError, KeyError, AssertionError) as e:
        raise InputError(f"cannot read {where}: broken or truncated OpenEXR data ({e})") from None
    check_finite(out, where)
    return LoadedImage(path, out, MODES[len(layout)], 16)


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


# --- TIFF ------------------------------------------------------------------------------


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
    where tifffile lacks its decoder (io.read_image then does)."""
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


# --- what float values mean ------------------------------------------------------------


def as_encoded_normals(img: LoadedImage) -> LoadedImage:
    """A float normal map holding signed vectors (any value below 0) as n * 0.5 + 0.5, the
    encoding an 8-bit normal map has; a float map already in 0..1 as is."""
    if img.data.dtype != np.float32 or float(img.data[..., :3].min()) >= 0.0:
        return img
    out = img.data.copy()
    out[..., :3] = np.clip(out[..., :3] * 0.5 + 0.5, 0.0, 1.0)
    return LoadedImage(img.path, out, img.mode, img.bits)


def srgb16(img: LoadedImage) -> LoadedImage:
    """A float (linear) colour map sRGB-encoded to uint16, a band at a time; others as is."""
    if img.data.dtype != np.float32:
        return img
    a = img.data
    out = np.empty(a.shape, np.uint16)
    step = band_rows(a.shape[1], a.shape[2])
    colour = min(3, a.shape[2]) if img.mode not in ("L", "LA") else 1
    for r0 in range(0, a.shape[0], step):
        x = np.clip(a[r0 : r0 + step].astype(np.float64), 0.0, 1.0)
        c = x[..., :colour]
        x[..., :colour] = np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
        out[r0 : r0 + step] = np.rint(x * 65535)
    return LoadedImage(img.path, out, img.mode, 16)
