"""OpenEXR files through OpenEXR's Python bindings (the `exr` extra), imported only when an
.exr is asked for (`openexr`); their absence is one line naming the extra.

- **Frames** (`exr_writer`, `read_exr`): a render's linear radiance (spec §7), RGBA, half or
  float channels, ZIP compression, the render passes as more channels; read back as stored.
- **Maps** (`read_exr_map`, `probe_exr`): RGB, RGBA, Y, YA or any single channel, half or
  float, any compression and scanline or tiled, as OpenEXR reads them. The header is read
  first (its data window gives the size, checked before any pixel is decoded). Values stay
  float32; NaN or infinite texels are an error naming the map and their count (a silent 0
  or 1 would render wrong).
- **Environments** (`read_radiance`, `probe_radiance`): the layouts HDRIs ship in: RGB and
  RGBA (alpha dropped), Y-only (luminance: grey), half and float channels, every compression
  the library reads (PIZ, DWAA/DWAB, ZIP/ZIPS, PXR24, B44/B44A, RLE, ...), scanline and tiled
  files; the first part of a multi-part file. The header is read first (`header_only`), and
  its data window checked against the memory budget (the caller's `Limits`:
  environment/limits.py) before a pixel is decoded.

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
from collections.abc import Callable, Iterator
from contextlib import contextmanager, redirect_stderr, redirect_stdout
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

from ..errors import InputError, UsageError
from .images import MODES, ImageInfo, Limits, LoadedImage, check_finite

EXR_TYPES = ("half", "float")
"""The channel types of a written frame (--exr-type)."""


def openexr(where: str | None = None) -> ModuleType:
    """The OpenEXR module, or the error naming the extra that installs it: UsageError, or for
    a map (`where`: what it is) InputError naming it."""
    try:
        import OpenEXR
    except ImportError:
        if where is not None:
            raise InputError(
                f"cannot read {where}: the OpenEXR Python bindings are not installed "
                "(pip install 'vkparallax[exr]')"
            ) from None
        raise UsageError(
            "cannot write or read .exr: the OpenEXR Python bindings are not installed "
            "(pip install 'vkparallax[exr]')"
        ) from None
    return OpenEXR


# --- frames ----------------------------------------------------------------------------


def exr_writer(
    radiance: np.ndarray, exr_type: str = "half", layers: dict[str, np.ndarray] | None = None
) -> Callable[[Path], None]:
    """A write(tmp) saving (H, W, 4) linear radiance (alpha: coverage) as an RGBA OpenEXR,
    16-bit half or 32-bit float channels, ZIP compression; `layers`: more channels by name,
    (H, W) each, in the same type (the render passes: passes.exr_channels)."""
    if exr_type not in EXR_TYPES:
        raise UsageError(f"bad value --exr-type {exr_type}: expected half or float")
    exr = openexr()
    dtype = np.float16 if exr_type == "half" else np.float32
    channels = {"RGBA": np.ascontiguousarray(radiance, dtype)}
    for name, plane in (layers or {}).items():
        channels[name] = np.ascontiguousarray(plane, dtype)
    header = {"compression": exr.ZIP_COMPRESSION, "type": exr.scanlineimage}

    def write(tmp: Path) -> None:
        with exr.File(header, channels) as f:
            f.write(str(tmp))

    return write


def read_exr(path: Path) -> np.ndarray:
    """(H, W, C) float array of an OpenEXR's RGB(A) channels, in their stored type."""
    exr = openexr()
    with exr.File(str(path)) as f:
        channels = f.channels()
        for name in ("RGBA", "RGB"):
            if name in channels:
                return np.asarray(channels[name].pixels)
        if {"R", "G", "B"} <= set(channels):
            return np.stack([np.asarray(channels[c].pixels) for c in "RGB"], axis=-1)
    raise UsageError(f"cannot read {path}: it has no R, G, B channels")


# --- maps ------------------------------------------------------------------------------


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
    exr = openexr(where)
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


# --- environments ----------------------------------------------------------------------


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


def _open(path: Path, header_only: bool, limits: Limits):  # noqa: ANN202 (an OpenEXR.File)
    exr = openexr()
    try:
        with _quiet():
            return exr.File(str(path), separate_channels=True, header_only=header_only)
    except Exception as e:  # the bindings raise plain RuntimeErrors for bad files
        raise limits.bad(path, f"cannot read it as OpenEXR ({' '.join(str(e).split())})") from None


def _pick(path: Path, names: list[str], limits: Limits) -> tuple[str, ...]:
    if {"R", "G", "B"} <= set(names):
        return ("R", "G", "B")
    if "Y" in names and not {"RY", "BY"} & set(names):
        return ("Y",)
    if "Y" in names:
        raise limits.bad(
            path, "luminance-chroma (Y, RY, BY) EXR files are not supported: save it as RGB"
        )
    shown = ", ".join(names[:8]) + (", ..." if len(names) > 8 else "")
    raise limits.bad(path, f"it has no R, G, B or Y channels (it has {shown or 'none'})")


def probe_radiance(path: Path, limits: Limits) -> ExrHeader:
    """The data window's size and the channels to read, from the header alone."""
    with _open(path, True, limits) as f:  # (closing it empties its header: copy first)
        try:
            header = f.header()
            lo, hi = (np.array(v, np.int64) for v in header["dataWindow"])
            chans = header["channels"]
            names = [str(c.name) for c in chans]
            sampling = {str(c.name): (int(c.xSampling), int(c.ySampling)) for c in chans}
        except (KeyError, TypeError, ValueError, AttributeError):
            raise limits.bad(path, "its header has no valid data window or channel list") from None
    use = _pick(path, names, limits)
    for c in use:
        if sampling[c] != (1, 1):
            raise limits.bad(
                path, f"channel {c} is subsampled {sampling[c]}: expected one per pixel"
            )
    width, height = int(hi[0] - lo[0] + 1), int(hi[1] - lo[1] + 1)
    return ExrHeader(width=width, height=height, channels=use)


def read_radiance(path: Path, limits: Limits) -> np.ndarray:
    """(H, W, 3) float32 radiance of an OpenEXR environment, as it is stored (negative and
    non-finite values included: environment/load.py decides what to do with them)."""
    path = Path(path)
    head = probe_radiance(path, limits)
    w, h = head.width, head.height
    limits.check_size(path, w, h, decode_bpp=16)  # the library's own channels, float32 at most
    with _open(path, False, limits) as f:
        try:
            with _quiet():
                chans = f.channels()
                planes = [chans[c].pixels for c in head.channels]
        except Exception as e:
            raise limits.bad(path, f"cannot read its pixels ({' '.join(str(e).split())})") from None
    out = np.empty((h, w, 3), np.float32)
    for i, p in enumerate(planes * 3 if len(planes) == 1 else planes):
        p = np.asarray(p)
        if p.shape != (h, w):
            raise limits.bad(
                path, f"channel {head.channels[min(i, len(planes) - 1)]} is not {w}x{h}"
            )
        if p.dtype.kind != "f":
            raise limits.bad(
                path, f"channel {head.channels[min(i, len(planes) - 1)]} holds integers"
            )
        out[..., i] = p
    return out
