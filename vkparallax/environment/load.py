"""Reading environments and caching their prefiltered stacks.

`.exr` files are read with OpenEXR's Python bindings (the `exr` extra). `.hdr` (Radiance
RGBE) files are decoded here: Pillow cannot read them, and the maintained readers that can
(imageio's FreeImage plugin, OpenCV) are large native dependencies this project does not
otherwise need; the format is small (a text header, then scanlines of RGBE pixels, flat or
in the "new" run-length encoding, both handled below).

A stack is prefiltered once per environment: kept in memory for the process and on disk
under the cache folder ($VKPARALLAX_CACHE, else $XDG_CACHE_HOME/vkparallax, else
~/.cache/vkparallax), keyed by the SHA-256 of the file's bytes (or of a built-in's name and
the prefilter's version), so a second process reads it back instead of convolving again."""

from __future__ import annotations

import hashlib
import os
import re
from pathlib import Path

import numpy as np

from ..errors import UsageError
from . import rgb9e5
from .irradiance import DEGREE, N_TERMS
from .prefilter import ENV_B, ENV_LEVELS, MIRROR_MAX, EnvStack, Layout, prefilter
from .procedural import BUILTIN
from .sun import Sun, extract

VERSION = f"3-octa{ENV_B}x{ENV_LEVELS}-mirror{MIRROR_MAX}-rgb9e5-irr{DEGREE}"
"""Part of every cache key: a change of the prefilter makes new files."""
_MEMORY: dict[str, EnvStack] = {}


def cache_dir() -> Path:
    """Where prefiltered stacks are kept between processes."""
    env = os.environ.get("VKPARALLAX_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "vkparallax"


def _bad(path: Path, why: str) -> UsageError:
    return UsageError(f"bad value --environment {path}: {why}")


def read_hdr(path: Path) -> np.ndarray:
    """(H, W, 3) float32 radiance of a Radiance .hdr (RGBE) file."""
    data = Path(path).read_bytes()
    if not data.startswith((b"#?RADIANCE", b"#?RGBE")):
        raise _bad(path, "not a Radiance .hdr file (no #?RADIANCE header)")
    end = data.find(b"\n\n")
    if end < 0:
        raise _bad(path, "truncated header")
    header = data[:end].decode("latin-1")
    if "FORMAT=" in header and "32-bit_rle_rgbe" not in header:
        raise _bad(path, "only the RGBE format is supported, not XYZE")
    line_end = data.find(b"\n", end + 2)
    m = re.fullmatch(r"-Y (\d+) \+X (\d+)", data[end + 2 : line_end].decode("latin-1").strip())
    if not m:
        raise _bad(path, "expected the standard '-Y H +X W' orientation line")
    h, w = int(m.group(1)), int(m.group(2))
    body = np.frombuffer(data, np.uint8, offset=line_end + 1)
    rgbe = np.empty((h, w, 4), np.uint8)
    pos = 0
    try:
        for y in range(h):
            head = body[pos : pos + 4]
            if 8 <= w < 32768 and head[0] == 2 and head[1] == 2 and not head[2] & 0x80:
                pos += 4
                for c in range(4):
                    x = 0
                    while x < w:
                        n = int(body[pos])
                        pos += 1
                        if n > 128:
                            rgbe[y, x : x + n - 128, c] = body[pos]
                            x, pos = x + n - 128, pos + 1
                        else:
                            rgbe[y, x : x + n, c] = body[pos : pos + n]
                            x, pos = x + n, pos + n
                        if n == 0 or x > w:
                            raise ValueError
            else:
                rgbe[y] = body[pos : pos + 4 * w].reshape(w, 4)
                pos += 4 * w
    except (ValueError, IndexError):
        raise _bad(path, "corrupt or truncated pixel data") from None
    e = rgbe[..., 3].astype(np.int32)
    scale = np.where(e > 0, np.ldexp(1.0, e - 136), 0.0)
    return (rgbe[..., :3] * scale[..., None]).astype(np.float32)


def read_environment_file(path: Path) -> np.ndarray:
    """(H, W, 3) radiance of an .hdr / .exr file; UsageError (one line) if unreadable or not
    equirectangular (2:1)."""
    path = Path(path)
    if not path.is_file():
        raise _bad(path, "no such file")
    if path.suffix.lower() == ".exr":
        from ..output import read_exr

        try:
            img = read_exr(path)[..., :3].astype(np.float32)
        except UsageError:
            raise
        except Exception as e:  # the bindings raise plain RuntimeErrors for bad files
            raise _bad(path, f"cannot read it as OpenEXR ({e})") from None
    elif path.suffix.lower() == ".hdr":
        img = read_hdr(path)
    else:
        raise _bad(path, "expected an .hdr or .exr file")
    h, w = img.shape[:2]
    if w != 2 * h:
        raise _bad(path, f"it is {w}x{h}: an equirectangular map is twice as wide as high")
    if not np.isfinite(img).all() or img.min() < 0:
        raise _bad(path, "it holds negative or non-finite radiance")
    return img


def load_environment(name: str) -> np.ndarray:
    """The equirect radiance image of a built-in name or a file."""
    if name in BUILTIN:
        return BUILTIN[name]()
    return read_environment_file(Path(name))


def _key(name: str, sun: bool = False) -> str:
    if name in BUILTIN:
        raw = f"builtin:{name}".encode()
    else:
        raw = Path(name).read_bytes()
    raw += VERSION.encode() + (b"-sun" if sun else b"")
    return hashlib.sha256(raw).hexdigest()[:32]


def _sun_of(values: np.ndarray) -> Sun | None:
    """The Sun of its cached (7,) record (direction, irradiance, solid angle; empty: none)."""
    if values.shape != (7,):
        return None
    v = [float(x) for x in values]
    return Sun((v[0], v[1], v[2]), (v[3], v[4], v[5]), v[6])


def environment_stack(name: str, sun: bool = False) -> EnvStack | None:
    """The prefiltered stack of an environment (None for `none`), cached in memory and on
    disk. `sun`: the stack of the environment with its sun taken out (`--sun auto`,
    environment/sun.py), the sun kept with it."""
    if name == "none":
        return None
    if name not in BUILTIN and not Path(name).is_file():
        raise _bad(Path(name), "no such file")
    key = _key(name, sun)
    hit = _MEMORY.get(key)
    if hit is not None:
        return hit
    file = cache_dir() / "environments" / f"{key}.npz"
    texels = irr = None
    found: Sun | None = None
    try:  # the texels kept packed (RGB9E5: exact, a quarter of the float32 bytes)
        with np.load(file) as z:
            packed, irr, sun_record = z["packed"], z["irradiance"], z["sun"]
        if packed.dtype != np.uint32 or packed.ndim != 2 or irr.shape != (N_TERMS, 3):
            raise ValueError
        Layout.of(packed)
        texels = np.ones((*packed.shape, 4), np.float32)
        texels[..., :3] = rgb9e5.unpack(packed)
        found = _sun_of(sun_record)
    except (OSError, ValueError, KeyError):
        texels = None
    if texels is None:
        image = load_environment(name)
        if sun:
            found, image = extract(image)
        texels, irr = prefilter(image)
        record = np.array([] if found is None else [*found.direction, *found.irradiance])
        if found is not None:
            record = np.append(record, found.solid_angle)
        try:
            file.parent.mkdir(parents=True, exist_ok=True)
            tmp = file.with_name(f".{key}-{os.getpid()}.npz")
            with open(tmp, "wb") as f:
                np.savez(f, packed=rgb9e5.pack(texels[..., :3]), irradiance=irr, sun=record)
            os.replace(tmp, file)
        except OSError:
            pass  # a read-only cache only costs the prefilter next time
    texels.setflags(write=False)
    irr = np.asarray(irr, np.float64)
    irr.setflags(write=False)
    stack = _MEMORY[key] = EnvStack(texels, irr, name, key, found)
    return stack
