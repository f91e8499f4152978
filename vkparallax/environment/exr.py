"""Reading OpenEXR environments through OpenEXR's Python bindings (the `exr` extra).

The layouts HDRIs ship in: RGB and RGBA (alpha dropped), Y-only (luminance: grey), half and
float channels, every compression the library reads (PIZ, DWAA/DWAB, ZIP/ZIPS, PXR24, B44/
B44A, RLE, ...), scanline and tiled files; the first part of a multi-part file. The header is
read first (`header_only`), and its data window checked against the memory budget
(limits.check_size) before a pixel is decoded.

The library prints its own warnings about a corrupt file ("Warning: Exception raised reading
pixel data ...") on the process's stdout before it raises; while it reads, file descriptors 1
and 2 go to a temporary file instead (`_quiet`), so that `-o -` stays an image and a bad
file is still the one line the CLI prints. (A line another thread writes in those
milliseconds would go there too: environments are read at start-up or between frames, where
nothing else prints.)"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager, redirect_stderr, redirect_stdout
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


@contextmanager
def _quiet() -> Iterator[None]:
    """File descriptors 1 and 2 (and sys.stdout/stderr) to a temporary file, and back, while
    the library runs: it prints its warnings on stdout, where `-o -` writes an image."""
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        saved = [os.dup(1), os.dup(2)]
    except (OSError, ValueError, AttributeError):
        yield  # no descriptors to keep clean
        return
    with tempfile.TemporaryFile("w+") as sink:
        for fd in (1, 2):
            os.dup2(sink.fileno(), fd)
        try:
            with redirect_stdout(sink), redirect_stderr(sink):
                yield
                sys.stdout.flush()
        finally:
            for fd, old in zip((1, 2), saved, strict=True):
                os.dup2(old, fd)
                os.close(old)


def _open(path: Path, header_only: bool):  # noqa: ANN202 (an OpenEXR.File)
    from ..output import openexr

    exr = openexr()
    try:
        with _quiet():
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
            with _quiet():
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
