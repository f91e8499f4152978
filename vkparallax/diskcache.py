"""The files of vkparallax's on-disk caches, and the rules every one of them keeps: the
prefiltered environment stacks (environment/cache.py), the built-in materials
(textures/cache.py), the relief's horizons (render/fields.py) and the driver's pipelines
(vk/pipeline_cache.py) all live under one folder, each kind in its own sub-folder.

Where: $VKPARALLAX_CACHE, else $XDG_CACHE_HOME/vkparallax, else ~/.cache/vkparallax. A missing
$HOME is never created: without VKPARALLAX_CACHE or XDG_CACHE_HOME and with a $HOME that is not
an existing absolute folder there is no disk cache (each process builds again).

Reading (`read`): opened with O_NOFOLLOW | O_NONBLOCK (a planted link is never followed, a
FIFO never waited on), and refused (`Bad`) unless it is a regular file of this user's within
the sizes the caller allows. A sealed entry (`seal` / `unseal`) is MAGIC, the SHA-256 of the
payload, then the payload, so a truncated or corrupt file is told from a whole one.

Writing (`write`): a random temp name in the same folder, created with O_CREAT | O_EXCL |
O_NOFOLLOW (mkstemp), then renamed over the entry (a rename replaces a link, never its
target). A write that fails (a full disk, a read-only folder, a folder where the entry should
be) removes its temp file and leaves the cache as it was; it never raises.

`pack_arrays` / `unpack_arrays`: named numpy arrays as one payload that reading parses
without a zip directory, decompression or pickle: a count, then per array its name, dtype,
shape and bytes (little-endian)."""

from __future__ import annotations

import hashlib
import os
import stat
import struct
import tempfile
from pathlib import Path

import numpy as np


class Bad(Exception):
    """An entry that is there but cannot be used (why: the message)."""


def cache_dir() -> Path | None:
    """The cache folder (None: no disk cache)."""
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


def entry_path(kind: str, name: str) -> Path | None:
    """The file `name` in the cache's `kind` folder (None: no disk cache)."""
    root = cache_dir()
    return None if root is None else root / kind / name


def read(file: Path, smallest: int, largest: int) -> bytes | None:
    """The bytes of `file`, None when there is none; Bad when there is one that cannot be
    used (not a regular file of this user's, a size outside smallest..largest, unreadable)."""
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
        if not smallest <= st.st_size <= largest:
            raise Bad(
                "empty" if not st.st_size else f"truncated or wrong size ({st.st_size} bytes)"
            )
        chunks, got = [], 0
        while got < st.st_size:
            chunk = os.read(fd, st.st_size - got)
            if not chunk:
                break
            chunks.append(chunk)
            got += len(chunk)
        data = chunks[0] if len(chunks) == 1 else b"".join(chunks)
    except OSError as e:
        raise Bad(f"cannot read it ({e.strerror or e})") from None
    finally:
        os.close(fd)
    return data


def write(file: Path, data: bytes) -> bool:
    """Put `data` at `file` atomically (see the module docstring); whether it was written.
    Never raises for a cache that cannot be written."""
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
        return False  # a read-only or full cache only costs the build next time
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass


def prune(folder: Path, pattern: str, keep: int) -> None:
    """Remove all but the `keep` most recently written files of `folder` matching `pattern`
    (a cache whose keys are open-ended, e.g. one entry per height map, stays bounded); a link
    is removed, never followed; a file that cannot be removed is left."""
    try:
        found = [(p.lstat().st_mtime, p) for p in folder.glob(pattern)]
    except OSError:
        return
    for _, old in sorted(found, reverse=True)[keep:]:
        try:
            old.unlink()
        except OSError:
            pass


def seal(magic: bytes, payload: bytes) -> bytes:
    """An entry's bytes: `magic`, the payload's SHA-256, the payload."""
    return magic + hashlib.sha256(payload).digest() + payload


def unseal(magic: bytes, data: bytes) -> memoryview:
    """The payload of a sealed entry (a view of `data`: no copy of its megabytes); Bad (why)
    when it is not one of this `magic` or its checksum does not match."""
    if not data:
        raise Bad("empty")
    if len(data) < len(magic) + 32:
        raise Bad(f"truncated or wrong size ({len(data)} bytes)")
    if not data.startswith(magic):
        raise Bad("not an entry of this version")
    payload = memoryview(data)[len(magic) + 32 :]
    if hashlib.sha256(payload).digest() != data[len(magic) : len(magic) + 32]:
        raise Bad("its checksum does not match its content")
    return payload


_NAME = struct.Struct("<16s8sI")  # name, dtype (numpy's str, e.g. "<f4"), ndim
_DTYPES = ("|u1", "<u2", "<u4", "<i4", "<f2", "<f4", "<f8")
"""The dtypes an array payload may hold (nothing that needs an object or a pickle)."""


def pack_arrays(arrays: dict[str, np.ndarray]) -> bytes:
    """Named arrays (names of at most 16 ASCII bytes, dtypes of _DTYPES) as one payload."""
    out = [struct.pack("<I", len(arrays))]
    for name, a in arrays.items():
        a = np.ascontiguousarray(a)
        a = a.astype(a.dtype.newbyteorder("<"), copy=False)
        if a.dtype.str not in _DTYPES:
            raise ValueError(f"pack_arrays: {name}: dtype {a.dtype.str} is not one of {_DTYPES}")
        out.append(_NAME.pack(name.encode("ascii"), a.dtype.str.encode(), a.ndim))
        out.append(struct.pack(f"<{a.ndim}Q", *a.shape))
        out.append(a.tobytes())
    return b"".join(out)


def unpack_arrays(payload: bytes | memoryview) -> dict[str, np.ndarray]:
    """The arrays of `pack_arrays`' payload (read-only views of it); Bad when it does not
    parse to the last byte or holds non-finite floats."""
    out: dict[str, np.ndarray] = {}
    try:
        (count,) = struct.unpack_from("<I", payload, 0)
        at = 4
        for _ in range(count):
            raw_name, raw_dtype, ndim = _NAME.unpack_from(payload, at)
            at += _NAME.size
            dtype = raw_dtype.rstrip(b"\0").decode("ascii")
            if dtype not in _DTYPES or ndim > 4:
                raise Bad("it holds an array of an unknown kind")
            shape = struct.unpack_from(f"<{ndim}Q", payload, at)
            at += 8 * ndim
            n = int(np.prod(shape, dtype=np.uint64))
            a = np.frombuffer(payload, dtype, n, at).reshape(shape)
            at += a.nbytes
            if a.dtype.kind == "f" and not np.isfinite(a).all():
                raise Bad("it holds non-finite values")
            out[raw_name.rstrip(b"\0").decode("ascii")] = a
    except (struct.error, ValueError, UnicodeDecodeError):
        raise Bad("truncated or malformed") from None
    if at != len(payload):
        raise Bad(f"truncated or wrong size ({len(payload)} bytes of payload)")
    return out
