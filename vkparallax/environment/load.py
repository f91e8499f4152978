"""Reading environments and caching their prefiltered stacks.

Files: `.hdr` (Radiance RGBE: imageio/hdr.py) and `.exr` (OpenEXR: imageio/exr.py); each
reader checks the size its header declares against the memory budget before it decodes (the
rule of limits.py, which `read_hdr` and `read_exr` here give it). What a
file holds is then checked here, as HDRIs ship (docs/pbr.md, "Environment files"):

- NaN or infinite values, or values above MAX_RADIANCE (no light is that bright; the
  prefilter's float32 sums would overflow): an error naming the count;
- negative values (lossy EXR compression -- DWAA/DWAB, PIZ of half data -- leaves a few tiny
  ones; some processing leaves larger lobes) are clamped to 0; when they are more than
  rounding noise -- the most negative one below -NOISE times the image's mean luminance
  (Rec. 709) -- one warning line says how many and the lowest (not with -q).

A stack is prefiltered once per environment: kept in memory for the process and on disk
(cache.py), keyed by the SHA-256 of the file's bytes (or of a built-in's name) with the
prefilter's VERSION and the entry FORMAT, so a second process reads it back instead of
convolving again. A cache entry that cannot be used (truncated, empty, corrupt, not finite)
is reported in one line and rebuilt."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np

from .. import status
from ..imageio import exr, hdr
from ..imageio.hdr import HdrHeader, max_body
from . import cache, limits
from .irradiance import DEGREE
from .limits import bad
from .prefilter import ENV_B, ENV_LEVELS, MIRROR_MAX, EnvStack, prefilter
from .procedural import BUILTIN
from .sun import Sun, extract

__all__ = [
    "cache_dir",
    "environment_stack",
    "load_environment",
    "read_environment_file",
    "read_exr",
    "read_hdr",
]

VERSION = f"3-octa{ENV_B}x{ENV_LEVELS}-mirror{MIRROR_MAX}-rgb9e5-irr{DEGREE}"
"""Part of every cache key: a change of the prefilter makes new files."""
NOISE = 1e-3
"""Negative values whose lowest is above -NOISE x the mean luminance are rounding noise:
clamped without a word."""
MAX_RADIANCE = 1e30
"""The largest value accepted in a file."""
_LUMA = np.array([0.2126, 0.7152, 0.0722])
_MEMORY: dict[str, EnvStack] = {}
_WARNED: set[str] = set()
cache_dir = cache.cache_dir


def read_hdr(path: Path) -> np.ndarray:
    """(H, W, 3) float32 radiance of a Radiance .hdr file, as stored, within limits.py's rule
    (UsageError naming --environment otherwise)."""
    return hdr.read_hdr(path, limits)


def read_exr(path: Path) -> np.ndarray:
    """(H, W, 3) float32 radiance of an OpenEXR environment, as stored (negative and
    non-finite values included), within limits.py's rule."""
    return exr.read_radiance(path, limits)


def _probe_hdr(path: Path) -> hdr.HdrHeader:
    return hdr.probe(path, limits)


def _probe_exr(path: Path) -> exr.ExrHeader:
    return exr.probe_radiance(path, limits)


def _reader(path: Path):  # noqa: ANN202 (the reader and the header probe of a suffix)
    suffix = path.suffix.lower()
    if suffix == ".exr":
        return read_exr, _probe_exr
    if suffix == ".hdr":
        return read_hdr, _probe_hdr
    raise bad(path, "expected an .hdr or .exr file")


def _exists(path: Path) -> None:
    if not path.is_file():
        raise bad(path, "not a regular file" if path.exists() else "no such file")


def _clamp(path: Path, img: np.ndarray) -> tuple[int, float]:
    """Check the values (in place: negatives to 0); (how many negatives to report, the lowest
    of them) -- (0, 0.0) when there are none or they are rounding noise."""
    bad_values = np.count_nonzero(~np.isfinite(img))
    if bad_values:
        raise bad(path, f"it holds {bad_values} non-finite radiance values (NaN or infinity)")
    big = np.count_nonzero(img > MAX_RADIANCE)
    if big:
        raise bad(path, f"it holds {big} values above {MAX_RADIANCE:g}, too large for radiance")
    neg = img < 0
    count = int(np.count_nonzero(neg))
    if not count:
        return 0, 0.0
    lowest = float(img.min())
    np.maximum(img, 0, out=img)
    mean = float(img.reshape(-1, 3).mean(0, dtype=np.float64) @ _LUMA)
    return (count, lowest) if lowest < -NOISE * mean or mean <= 0 else (0, 0.0)


def _report(path: Path | str, negatives: int, lowest: float) -> None:
    line = (
        f"vkparallax: warning: --environment {path}: {negatives} negative values clamped to 0 "
        f"(the lowest {lowest:.3g})"
    )
    if negatives and line not in _WARNED:
        _WARNED.add(line)
        status.warning(line)


def _read(path: Path) -> tuple[np.ndarray, int, float]:
    _exists(path)
    read, _ = _reader(path)
    img = read(path)
    negatives, lowest = _clamp(path, img)
    return img, negatives, lowest


def read_environment_file(path: Path | str) -> np.ndarray:
    """(H, W, 3) float32 radiance of an .hdr / .exr file, negatives clamped to 0 (a warning
    when they are more than noise); UsageError (one line) if unreadable, too large for the
    memory, not equirectangular (2:1) or not finite."""
    img, negatives, lowest = _read(Path(path))
    _report(path, negatives, lowest)
    return img


def load_environment(name: str) -> np.ndarray:
    """The equirect radiance image of a built-in name or a file."""
    if name in BUILTIN:
        return BUILTIN[name]()
    return read_environment_file(Path(name))


def _extent(path: Path) -> int | None:
    """How many bytes of the file its reader can use (None: all), from its header: a .hdr
    is read no further than its scanlines can reach, so bytes after that are not hashed
    either; a file that is not one fails here, before any hashing."""
    header = _reader(path)[1](path)
    if isinstance(header, HdrHeader):
        return header.offset + max_body(header.width, header.height)
    return None


def _key(name: str, extent: int | None = None, sun: bool = False) -> str:
    """The cache key of a built-in or a file (its first `extent` bytes, None: all); `sun`:
    of its stack with the sun taken out."""
    h = hashlib.sha256()
    if name in BUILTIN:
        h.update(f"builtin:{name}".encode())
    else:
        try:
            with open(name, "rb") as f:
                left = -1 if extent is None else extent
                while left:
                    chunk = f.read(1 << 20 if left < 0 else min(left, 1 << 20))
                    if not chunk:
                        break
                    h.update(chunk)
                    left = left - len(chunk) if left > 0 else left
        except OSError as e:
            raise bad(name, f"cannot read it ({e.strerror or e})") from None
    h.update(VERSION.encode() + cache.FORMAT.encode() + (b"-sun" if sun else b""))
    return h.hexdigest()[:32]


def _build(name: str, sun: bool = False) -> cache.Entry:
    """Read and prefilter an environment (`sun`: with its sun taken out, environment/sun.py);
    UsageError when the stack is not finite."""
    if name in BUILTIN:
        img, negatives, lowest = BUILTIN[name](), 0, 0.0
    else:
        img, negatives, lowest = _read(Path(name))
    found = None
    if sun:
        found, img = extract(img)
    with np.errstate(all="ignore"):
        texels, irr = prefilter(img)
    record = None if found is None else (*found.direction, *found.irradiance, found.solid_angle)
    entry = cache.Entry(texels, np.asarray(irr, np.float64), negatives, lowest, record)
    if not (np.isfinite(entry.texels).all() and np.isfinite(entry.irradiance).all()):
        raise bad(name, "its radiance cannot be prefiltered (the result is not finite)")
    return entry


def _sun_of(record: tuple[float, ...] | None) -> Sun | None:
    """The Sun of a cache entry's record (direction, irradiance, solid angle; None: none)."""
    if record is None:
        return None
    v = [float(x) for x in record]
    return Sun((v[0], v[1], v[2]), (v[3], v[4], v[5]), v[6])


def environment_stack(name: str, sun: bool = False) -> EnvStack | None:
    """The prefiltered stack of an environment (None for `none`), cached in memory and on
    disk. `sun`: the stack of the environment with its sun taken out (`--sun auto`,
    environment/sun.py), the sun kept with it."""
    if name == "none":
        return None
    extent = None
    if name not in BUILTIN:
        path = Path(name)
        _exists(path)
        extent = _extent(path)
    key = _key(name, extent, sun)
    hit = _MEMORY.get(key)
    if hit is not None:
        return hit
    file = cache.entry_path(key)
    entry = None
    if file is not None:
        try:
            entry = cache.read(file)
        except cache.Bad as e:
            status.warning(
                f"vkparallax: warning: environment cache entry {file}: {e}; prefiltering again"
            )
    if entry is None:
        entry = _build(name, sun)
        if file is not None:
            cache.write(file, entry)
    _report(name, entry.negatives, entry.lowest)
    texels, irr = entry.texels, entry.irradiance
    texels.setflags(write=False)
    irr.setflags(write=False)
    stack = _MEMORY[key] = EnvStack(texels, irr, name, key, _sun_of(entry.sun))
    return stack
