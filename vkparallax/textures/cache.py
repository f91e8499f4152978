"""The built-in materials kept on disk between processes: building one (textures/procedural.py:
noise by FFT, the normals baked from the height) costs 0.16-0.36 s of numpy, reading its
5 MB back a few milliseconds (docs/performance.md §7).

An entry is `materials/{name}-{key}.mat` in the cache folder (diskcache.py: VKPARALLAX_CACHE,
else $XDG_CACHE_HOME/vkparallax, else ~/.cache/vkparallax; a missing $HOME is never created),
sealed (MAGIC, SHA-256, payload) and written by diskcache's rules. The payload is the arrays
the builder handed to Material -- colour, normal, height, ORM, their exact bytes --, the
textures with their mips as the material makes them for the renderers (`texture_levels`,
`orm_texture`: another 0.05-0.1 s of numpy a process) and its metadata (name, height scale,
description, ...) as JSON in a `meta` array: so a cached material is the built one, bit for
bit. The key hashes the name, this format, numpy's version and the source of every module of
this package (a change of how a set is built makes a new entry; the built-in's entries of
other keys are then removed). An entry that cannot be used (truncated, corrupt, not finite,
not a regular file of this user's) gives one warning line and is built and written again.
VKPARALLAX_MATERIAL_CACHE=0 turns it off."""

from __future__ import annotations

import functools
import hashlib
import json
import os
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .. import diskcache, status
from .material import Material, TextureData

MAGIC = b"VKPMAT2\n"
SMALLEST, LARGEST = len(MAGIC) + 36, 1 << 28
ENV = "VKPARALLAX_MATERIAL_CACHE"
"""0 / off: build every built-in afresh (no disk cache for materials)."""


@functools.cache
def _sources() -> bytes:
    """The SHA-256 of this package's source files (what a built-in is made by)."""
    h = hashlib.sha256()
    for p in sorted(Path(__file__).parent.glob("*.py")):
        h.update(p.name.encode() + b"\0" + p.read_bytes())
    return h.digest()


def key(name: str) -> str:
    """The cache key of built-in `name`."""
    h = hashlib.sha256(MAGIC + name.encode() + b"\0" + np.__version__.encode() + b"\0")
    h.update(_sources())
    return h.hexdigest()[:40]


def entry_path(name: str) -> Path | None:
    """The file of built-in `name`'s entry (None: no disk cache)."""
    return diskcache.entry_path("materials", f"{name}-{key(name)}.mat")


def encode(m: Material) -> bytes:
    """The bytes of an entry for a built material (arrays, not RowMaps)."""
    meta = {
        "name": m.name,
        "height_scale": m.height_scale,
        "height_bits": m.height_bits,
        "description": m.description,
        "defaults": m.defaults,
        "orm_maps": list(m.orm_maps),
        "tiles": m.tiles,
    }
    arrays = {"color": m.color, "normal": m.normal, "height": m.height}
    if m.orm is not None:
        arrays["orm"] = m.orm
    textures = dict(m.texture_levels())
    orm = m.orm_texture()
    if orm is not None:
        textures["orm"] = orm
    meta["textures"] = {k: [t.format, len(t.levels)] for k, t in textures.items()}
    for k, t in textures.items():
        arrays |= {f"{k}.{i}": level for i, level in enumerate(t.levels)}
    arrays["meta"] = np.frombuffer(json.dumps(meta).encode(), np.uint8)
    return diskcache.seal(MAGIC, diskcache.pack_arrays(arrays))


def decode(data: bytes) -> Material:
    """The material of an entry's bytes; diskcache.Bad (why) when it is not a whole one."""
    a = diskcache.unpack_arrays(diskcache.unseal(MAGIC, data))
    try:
        meta = json.loads(a.pop("meta").tobytes())
        m = Material(
            name=meta["name"],
            color=a["color"],
            normal=a["normal"],
            height=a["height"],
            height_scale=meta["height_scale"],
            height_bits=meta["height_bits"],
            description=meta["description"],
            defaults=meta["defaults"],
            orm=a.get("orm"),
            orm_maps=tuple(meta["orm_maps"]),
            tiles=meta["tiles"],
        )
        textures = {
            k: TextureData(fmt, [a[f"{k}.{i}"] for i in range(n)])
            for k, (fmt, n) in meta["textures"].items()
        }
        orm = textures.pop("orm", None)
        if set(textures) != {"color", "normal", "height"} or (orm is None) != (m.orm is None):
            raise ValueError("not the textures of this material")
        m._levels, m._orm_levels = textures, orm  # (as texture_levels and orm_texture make)
        return m
    except Exception as e:  # a sealed entry that still does not make a material
        raise diskcache.Bad(f"it does not make a material ({type(e).__name__})") from None


def _drop_stale(file: Path, name: str) -> None:
    """Remove `name`'s entries of other keys (made by other sources: never read again), so
    the folder holds one entry a built-in; a link is removed, never followed."""
    mine = re.compile(rf"{re.escape(name)}-[0-9a-f]{{40}}\.mat")
    for old in file.parent.glob(f"{name}-*.mat"):
        if old.name != file.name and mine.fullmatch(old.name):
            try:
                old.unlink()
            except OSError:
                pass


def on_disk(build: Callable[[], Material]) -> Callable[[], Material]:
    """`build` (a built-in's maker, named as the material) read from the disk cache when
    there is an entry, else built and written there."""
    name = build.__name__

    @functools.wraps(build)
    def cached() -> Material:
        file = None if os.environ.get(ENV, "1") in ("0", "off") else entry_path(name)
        if file is not None:
            try:
                data = diskcache.read(file, SMALLEST, LARGEST)
                if data is not None:
                    return decode(data)
            except diskcache.Bad as e:
                status.status(
                    f"vkparallax: warning: material cache entry {file}: {e}; building again"
                )
        m = build()
        if file is not None and diskcache.write(file, encode(m)):
            _drop_stale(file, name)
        return m

    return cached
