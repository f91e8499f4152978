"""The ORM texture with the relief's environment visibility in its alpha (textures/
occlusion.py), kept on disk beside the horizons it is made from (render/fields.py), so that
a pbr render's first frame reads it back instead of reading the horizons, turning them into
slopes, the slopes into a visibility per texel and that into mips (~0.1 s on 2 cores for a
512x512 map; docs/performance.md §7).

Kept where the horizons are (a CPU device, maps up to fields.HORIZON_CACHE_MAX texels:
`HeightFields.horizon_file`), as `occlusion/{key}.orm` in the cache folder by diskcache.py's
rules, the last KEEP of them. The key hashes the horizons' key (height map, shader, device),
the height scale, the material's ORM levels, numpy's version and the textures package's
sources (what makes the texture): a read entry holds the bits this process would make. A bad
entry is one warning line and is made and written again. VKPARALLAX_OCCLUSION_CACHE=0 turns
it off."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np

from .. import diskcache, status
from ..textures.cache import _sources as textures_sources
from ..textures.material import TextureData

MAGIC = b"VKPORM1\n"
ENV = "VKPARALLAX_OCCLUSION_CACHE"
KEEP = 16
"""Entries kept (the most recently written): a few height scales of a few materials."""


def entry(horizons: Path | None, height_scale: float, orm: TextureData | None) -> Path | None:
    """The file of this texture (None: no disk cache; `horizons` is the horizons' entry,
    HeightFields.horizon_file, None where they are not kept)."""
    if horizons is None or os.environ.get(ENV, "1") in ("0", "off"):
        return None
    h = hashlib.sha256(MAGIC + horizons.name.encode() + b"\0" + np.__version__.encode())
    h.update(repr(float(height_scale)).encode() + b"\0" + textures_sources())
    if orm is not None:
        h.update(orm.format.encode())
        for lv in orm.levels:
            h.update(repr((lv.shape, lv.dtype.str)).encode())
            h.update(np.ascontiguousarray(lv).data)
    return diskcache.entry_path("occlusion", f"{h.hexdigest()[:40]}.orm")


def read(file: Path, like: TextureData | None, size: tuple[int, int]) -> TextureData | None:
    """The texture in `file` (None: none there, or a bad entry, reported in one line). `like`:
    the material's ORM texture, whose format and level shapes the entry must have; without
    one the texture is RGBA8 at the height map's `size` (w, h) with its mips."""
    w, h = size
    largest = 4096 + (sum(lv.nbytes for lv in like.levels) if like is not None else 8 * w * h)
    try:
        data = diskcache.read(file, len(MAGIC), largest)
        if data is None:
            return None
        arrays = diskcache.unpack_arrays(diskcache.unseal(MAGIC, data))
        fmt = bytes(arrays.pop("format", np.zeros(0, np.uint8))).decode("ascii", "replace")
        levels = [arrays[f"level{i}"] for i in range(len(arrays)) if f"level{i}" in arrays]
        if not levels or len(levels) != len(arrays) or not fmt:
            raise diskcache.Bad("it holds no ORM texture")
        shapes = [lv.shape[:2] for lv in levels]
        if like is not None:
            ok = fmt == like.format and shapes == [lv.shape[:2] for lv in like.levels]
        else:
            ok = fmt == "R8G8B8A8_UNORM" and shapes[0] == (h, w)
        if not ok:
            raise diskcache.Bad("it holds another ORM texture")
        return TextureData(fmt, levels)
    except diskcache.Bad as e:
        status.status(f"vkparallax: warning: occlusion cache entry {file}: {e}; making it again")
        return None


def write(file: Path, tex: TextureData) -> None:
    """Keep `tex` in `file` (the oldest entries beyond KEEP removed)."""
    arrays = {"format": np.frombuffer(tex.format.encode("ascii"), np.uint8)}
    arrays |= {f"level{i}": lv for i, lv in enumerate(tex.levels)}
    diskcache.prune(file.parent, "*.orm", KEEP - 1)
    diskcache.write(file, diskcache.seal(MAGIC, diskcache.pack_arrays(arrays)))
