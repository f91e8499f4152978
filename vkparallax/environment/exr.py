"""Reading OpenEXR environments through OpenEXR's Python bindings (the `exr` extra).

The layouts HDRIs ship in: RGB and RGBA (alpha dropped), Y-only (luminance: grey), half and
float channels, every compression the library reads (PIZ, DWAA/DWAB, ZIP/ZIPS, PXR24, B44/
B44A, RLE, ...), scanline and tiled files; the first part of a multi-part file. The header is
read first (`header_only`), and its data window checked against the memory budget
(limits.check_size) before a pixel is decoded."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .limits import bad, check_size


@dataclass(frozen=True)
class ExrHeader:
    width: int
    height: int
    channels: tuple[str, ...]
    """The channels read, in order: R, G, B or Y."""


def _open(path: Path, header_only: bool):  # noqa: ANN202 (an OpenEXR.File)
    from ..output import openexr

    exr = openexr()
    try:
        return exr.File(str(path), separate_channels=True, header_only=header_only)
    except Exception as e:  # the bindings raise plain RuntimeErrors for bad files
        raise bad(path, f"cannot read it as OpenEXR ({' '.join(str(e).split())})") from None


def _pick(path: Path, names: list[str]) -> tuple[str, ...]:
    if {"R", "G", "B"} <= set(names):
        return ("R", "G", "B")
    if "Y" in names and not {"RY", "BY"} & set(names):
        return ("Y",)
    if "Y" in names:
        raise bad(path, "luminance-chroma (Y, RY, BY) EXR files are not supported: save it as RGB")
    shown = ", ".join(names[:8]) + (", ..." if len(names) > 8 else "")
    raise bad(path, f"it has no R, G, B or Y channels (it has {shown or 'none'})")


def probe(path: Path) -> ExrHeader:
    """The data window's size and the channels to read, from the header alone."""
    with _open(path, header_only=True) as f:  # (closing it empties its header: copy first)
        try:
            header = f.header()
            lo, hi = (np.array(v, np.int64) for v in header["dataWindow"])
            chans = header["channels"]
            names = [str(c.name) for c in chans]
            sampling = {str(c.name): (int(c.xSampling), int(c.ySampling)) for c in chans}
        except (KeyError, TypeError, ValueError, AttributeError):
            raise bad(path, "its header has no valid data window or channel list") from None
    use = _pick(path, names)
    for c in use:
        if sampling[c] != (1, 1):
            raise bad(path, f"channel {c} is subsampled {sampling[c]}: expected one per pixel")
    width, height = int(hi[0] - lo[0] + 1), int(hi[1] - lo[1] + 1)
    return ExrHeader(width=width, height=height, channels=use)


def read_exr(path: Path) -> np.ndarray:
    """(H, W, 3) float32 radiance of an OpenEXR file, as it is stored (negative and
    non-finite values included: load.py decides what to do with them)."""
    path = Path(path)
    head = probe(path)
    w, h = head.width, head.height
    check_size(path, w, h, decode_bpp=16)  # the library's own channels, float32 at most
    with _open(path, header_only=False) as f:
        try:
            chans = f.channels()
            planes = [chans[c].pixels for c in head.channels]
        except Exception as e:
            raise bad(path, f"cannot read its pixels ({' '.join(str(e).split())})") from None
    out = np.empty((h, w, 3), np.float32)
    for i, p in enumerate(planes * 3 if len(planes) == 1 else planes):
        p = np.asarray(p)
        if p.shape != (h, w):
            raise bad(path, f"channel {head.channels[min(i, len(planes) - 1)]} is not {w}x{h}")
        if p.dtype.kind != "f":
            raise bad(path, f"channel {head.channels[min(i, len(planes) - 1)]} holds integers")
        out[..., i] = p
    return out
