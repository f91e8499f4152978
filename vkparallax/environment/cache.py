"""The on-disk cache of prefiltered environment stacks (spec §7.4, docs/hardening.md round 4).

Where: $VKPARALLAX_CACHE, else $XDG_CACHE_HOME/vkparallax, else ~/.cache/vkparallax, in an
`environments` folder. A missing $HOME is never created: without VKPARALLAX_CACHE or
XDG_CACHE_HOME and with a $HOME that is not an existing absolute folder, there is no disk
cache (each process prefilters again).

An entry is one file `{key}.env`, written here rather than as an .npz so that reading it
parses nothing (no zip directory, no decompression, no pickle) and its size says at once
whether it is whole: MAGIC, the SHA-256 of the payload, then the payload -- a fixed header
(the mirror layer's size, whether a sun was taken out and the sun: direction, irradiance,
solid angle; what the reader clamped: the count of negative values and the most negative one,
so a cached environment warns as a decoded one does), the irradiance coefficients (float64)
and the stack's texels packed as RGB9E5 (the format the prefilter rounds them to: exact, a
quarter of the float32 bytes; prefilter.Layout gives their shape from the mirror size). On
read the size the header implies, the checksum and that every value is finite are checked;
an entry that fails is reported (`Bad`) and rebuilt by the caller.

Writing: a random temp name in the same folder, created with O_CREAT | O_EXCL | O_NOFOLLOW
(mkstemp; a link planted at any name is never followed or written through), then renamed
over the entry (a rename replaces a link, never its target). A write that fails (a full
disk, a read-only folder, a folder where the entry should be) removes its temp file and
leaves the cache as it was: the render goes on with the stack it computed."""

from __future__ import annotations

import hashlib
import os
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import rgb9e5
from .irradiance import N_TERMS
from .prefilter import ENV_N, MIRROR_MAX, Layout

FORMAT = "entry4-sha256"
"""Part of every cache key beside the prefilter's VERSION (load.py): the entry's layout."""
MAGIC = b"VKPENV4\n"
_HEAD = np.dtype([("mirror", "<u4"), ("has_sun", "<u4"), ("sun", "<f8", 7), ("clamped", "<f8", 2)])
_START = len(MAGIC) + 32
_I_BYTES = N_TERMS * 3 * 8
TEXELS = (*Layout(ENV_N).shape, 4)
"""The texels' shape of the smallest stack (a mirror layer of ENV_N texels a side)."""


def size(mirror: int) -> int:
    """The size in bytes of an entry whose mirror layer is `mirror` texels a side."""
    h, w = Layout(mirror).shape
    return _START + _HEAD.itemsize + _I_BYTES + 4 * h * w


SIZE = size(ENV_N)
"""The size of the smallest entry."""
MAX_SIZE = size(MIRROR_MAX)


@dataclass(frozen=True)
class Entry:
    texels: np.ndarray
    """(*Layout.shape, 4) float32, alpha 1, RGB exact in RGB9E5."""
    irradiance: np.ndarray
    """(N_TERMS, 3) float64."""
    negatives: int = 0
    """How many values the reader clamped to 0."""
    lowest: float = 0.0
    """The most negative of them (0 when none)."""
    sun: tuple[float, ...] | None = None
    """The sun taken out (direction 3, irradiance 3, solid angle; None: none)."""


class Bad(Exception):
    """An entry that is there but cannot be used (why: the message)."""


def cache_dir() -> Path | None:
    """Where prefiltered stacks are kept between processes (None: no disk cache)."""
    env = os.environ.get("VKPARALLAX_CACHE")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg and os.path.isabs(xdg):
        return Path(xdg) / "vkparallax"
    home = os.environ.get("HOME")
    if home is None:
        try:
            home = str(Path.home())
        except RuntimeError:
            return None
    if not os.path.isabs(home) or not os.path.isdir(home):
        return None  # never create $HOME (nor a cache relative to the working directory)
    return Path(home) / ".cache" / "vkparallax"


def entry_path(key: str) -> Path | None:
    """The file of `key`'s entry (None: no disk cache)."""
    root = cache_dir()
    return None if root is None else root / "environments" / f"{key}.env"


def encode(entry: Entry) -> bytes:
    """The bytes of an entry file (no check of its values: `write` checks)."""
    head = np.zeros((), _HEAD)
    head["mirror"] = Layout.of(entry.texels).mirror
    head["has_sun"] = entry.sun is not None
    head["sun"] = entry.sun if entry.sun is not None else np.zeros(7)
    head["clamped"] = (entry.negatives, entry.lowest)
    payload = (
        head.tobytes()
        + np.ascontiguousarray(entry.irradiance, "<f8").tobytes()
        + np.ascontiguousarray(rgb9e5.pack(entry.texels[..., :3]), "<u4").tobytes()
    )
    return MAGIC + hashlib.sha256(payload).digest() + payload


def _finite(entry: Entry) -> bool:
    sun = () if entry.sun is None else entry.sun
    values = (entry.texels, entry.irradiance, np.asarray(sun, np.float64))
    return all(bool(np.isfinite(v).all()) for v in values)


def decode(data: bytes) -> Entry:
    """The entry of a file's bytes; Bad (why) when it is not a whole, intact, finite one."""
    if not data:
        raise Bad("empty")
    if len(data) < _START + _HEAD.itemsize:
        raise Bad(f"truncated or wrong size ({len(data)} bytes)")
    if not data.startswith(MAGIC):
        raise Bad("not an entry of this version")
    head = np.frombuffer(data, _HEAD, 1, _START)[0]
    mirror = int(head["mirror"])
    if not ENV_N <= mirror <= MIRROR_MAX or len(data) != size(mirror):
        raise Bad(f"truncated or wrong size ({len(data)} bytes)")
    payload = data[_START:]
    if hashlib.sha256(payload).digest() != data[len(MAGIC) : _START]:
        raise Bad("its checksum does not match its content")
    at = _START + _HEAD.itemsize
    irr = np.frombuffer(data, "<f8", N_TERMS * 3, at).reshape(N_TERMS, 3)
    shape = Layout(mirror).shape
    packed = np.frombuffer(data, "<u4", shape[0] * shape[1], at + _I_BYTES).reshape(shape)
    texels = np.ones((*shape, 4), np.float32)
    texels[..., :3] = rgb9e5.unpack(packed)
    neg, low = (float(v) for v in head["clamped"])
    sun = tuple(float(v) for v in head["sun"]) if head["has_sun"] else None
    if not np.isfinite(low) or not 0 <= neg < 2**53 or int(head["has_sun"]) > 1:
        raise Bad("it holds non-finite values")
    entry = Entry(texels, irr.astype(np.float64), int(neg), low, sun)
    if not _finite(entry):
        raise Bad("it holds non-finite values")
    return entry


def read_private(file: Path, low: int, high: int) -> bytes | None:
    """The bytes of `file`, None when there is none; Bad (why) when it is not a regular file
    of this user's (a link, a FIFO, a device, a folder: never followed, never waited on) or
    its size is not within [low, high] bytes. Shared with the pipeline cache (vk/)."""
    try:
        fd = os.open(file, os.O_RDONLY | os.O_NOFOLLOW | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        return None
    except OSError as e:
        raise Bad(f"cannot open it ({e.strerror or e})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise Bad("not a regular file")
        if hasattr(os, "geteuid") and st.st_uid != os.geteuid():
            raise Bad("it belongs to another user")
        if not low <= st.st_size <= high:
            raise Bad(
                "empty" if not st.st_size else f"truncated or wrong size ({st.st_size} bytes)"
            )
        data = b""
        while len(data) < st.st_size:
            chunk = os.read(fd, st.st_size - len(data))
            if not chunk:
                break
            data += chunk
    except OSError as e:
        raise Bad(f"cannot read it ({e.strerror or e})") from None
    finally:
        os.close(fd)
    return data


def read(file: Path) -> Entry | None:
    """The entry in `file`, None when there is none; Bad when there is one that cannot be
    used (not a regular file of this user's, truncated, corrupt, not finite)."""
    data = read_private(file, SIZE, MAX_SIZE)
    return None if data is None else decode(data)


def write(file: Path, entry: Entry) -> bool:
    """Put `entry` at `file` (atomically; see the module docstring); whether it was written.
    Never raises for a cache that cannot be written; an entry that is not finite is not
    written."""
    if not _finite(entry):
        return False
    return write_private(file, encode(entry))


def write_private(file: Path, data: bytes) -> bool:
    """`data` into `file` through a random temp name beside it (mkstemp: O_EXCL, no link
    followed) renamed over it; whether it was written. Never raises: a read-only or full
    cache only costs the work again next time. Shared with the pipeline cache (vk/)."""
    tmp = None
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{file.stem}-", suffix=".tmp", dir=file.parent)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, file)
        tmp = None
        return True
    except OSError:
        return False
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
