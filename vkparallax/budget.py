"""Memory estimates, so that a job too big for this machine is refused before it starts.

A `render --grid --size 16384x16384` used to run until the machine ran out of memory; a
16384x8192 texture took gigabytes to load. Commands now add up what a job will hold at its
peak (`Estimate`: named parts, in bytes) from the sizes alone -- image headers are read,
not decoded -- and `check` refuses it with one line when that is more than is available:

- available: /proc/meminfo MemAvailable, lowered to the cgroup's headroom (memory.max or
  memory.limit_in_bytes minus usage, reclaimable page cache not counted as used);
- ``VKPARALLAX_MEMORY_LIMIT_MB``: when set, this many MB are what is available (tests, or
  to keep a job well inside a shared machine).

The figures per pixel / texel below are measured peaks (docs/textures.md, "Large textures
and memory"), rounded up; tests/test_sizes.py checks that each estimate is at least the
measured peak RSS, and not more than a few times it. Device memory is counted as host
memory, as it is on CPU drivers (lavapipe); on a GPU with its own memory the estimate is
high by the textures, the height field and the render targets.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from .errors import UsageError
from .imageio.images import ImageInfo
from .textures.mips import level_sizes

LIMIT_ENV = "VKPARALLAX_MEMORY_LIMIT_MB"

BASE = 256 << 20
"""Python, numpy, Pillow and a Vulkan driver loaded (measured 160-180 MB with lavapipe)."""
BANDS = 160 << 20
"""Row-band work areas of texture loading and baking (float64 temporaries of a band, about
20 times its 8 MB of float32), at most; a small map is one band (`_bands`)."""

RENDER_BPP = 16
"""Bytes per pixel of one Vulkan render to a file (target, readback, result, PNG encoder;
measured 11.7)."""
GRID_BPP = 20
"""Bytes per cell pixel of a 2x2 grid (four results, the composed image and its copies;
measured 15.7)."""
HITS_BPP = 96
"""Bytes per pixel added by --depth-out (float32 aux target, readback and the hit arrays;
measured 75-78)."""
PASSES_BYTES_PER_PIXEL = 128
"""Bytes per pixel added by --passes: the device's pass buffer (32), the layers (36) and
their copies while masked and encoded (an estimate from those sizes, not measured)."""
REFERENCE_BPP = 256
"""Bytes per pixel of one numpy reference render (measured 196-215)."""
FIELD_BPT = 52
"""Bytes per height texel of the device height field (render/fields.py): 16 B of cells on
the host, in the staging buffer and on the device, plus the max-mip nodes (measured 45-48
at the peak of building it)."""
INTEGRATE_BPT = 32
"""Bytes per texel of `bake --from normal` (float32 slopes, half spectra, height; measured
30)."""


def gb(n: float) -> str:
    return f"{n / 1e9:.1f} GB"


@dataclass
class Estimate:
    """The peak bytes of one job, by part (part name -> bytes)."""

    what: str
    parts: dict[str, int] = field(default_factory=dict)

    def add(self, name: str, nbytes: float) -> Estimate:
        if nbytes > 0:
            self.parts[name] = self.parts.get(name, 0) + int(nbytes)
        return self

    @property
    def total(self) -> int:
        return sum(self.parts.values())

    def describe(self) -> str:
        """'about 2.4 GB of memory (textures 2.1 GB, images 0.2 GB)': the parts over 5 %."""
        big = sorted(self.parts.items(), key=lambda kv: -kv[1])
        shown = [f"{k} {gb(v)}" for k, v in big if v >= 0.05 * self.total and k != "base"]
        return f"about {gb(self.total)} of memory" + (f" ({', '.join(shown)})" if shown else "")

    def largest(self) -> str:
        """The name of the biggest part."""
        return max(self.parts, key=self.parts.__getitem__) if self.parts else ""


# --- what is available ----------------------------------------------------------------


def _read_int(path: Path) -> int | None:
    try:
        text = path.read_text().split()[0]
    except (OSError, IndexError):
        return None
    return int(text) if text.isdigit() else None


def _stat(path: Path, key: str) -> int:
    try:
        for line in path.read_text().splitlines():
            k, _, v = line.partition(" ")
            if k == key and v.strip().isdigit():
                return int(v)
    except OSError:
        pass
    return 0


def _own_cgroups() -> list[str]:
    """This process's cgroup paths (/proc/self/cgroup)."""
    try:
        lines = Path("/proc/self/cgroup").read_text().splitlines()
        return [ln.split(":", 2)[2] for ln in lines if ln.count(":") >= 2]
    except OSError:
        return []


def _cgroup_headroom(root: Path = Path("/sys/fs/cgroup")) -> int | None:
    """The memory the cgroup limit still allows (v2 memory.max up the tree, or v1
    memory.limit_in_bytes), or None when there is no limit."""
    best = None
    v2 = [root / p.lstrip("/") for p in _own_cgroups() if p.startswith("/")] + [root]
    for d in v2:
        while True:
            limit, used = _read_int(d / "memory.max"), _read_int(d / "memory.current")
            if limit is not None and used is not None:
                room = limit - used + _stat(d / "memory.stat", "inactive_file")
                best = room if best is None else min(best, room)
            if d == root or d.parent == d:
                break
            d = d.parent
    v1 = root / "memory"
    limit, used = _read_int(v1 / "memory.limit_in_bytes"), _read_int(v1 / "memory.usage_in_bytes")
    if limit is not None and used is not None and limit < 1 << 60:
        room = limit - used + _stat(v1 / "memory.stat", "total_inactive_file")
        best = room if best is None else min(best, room)
    return best


def available() -> tuple[int, str]:
    """(bytes this process may still use, where that figure comes from)."""
    env = os.environ.get(LIMIT_ENV, "").strip()
    if env:
        try:
            mb = float(env)
        except ValueError:
            raise UsageError(f"bad value ${LIMIT_ENV}={env!r}: expected a number of MB") from None
        if not mb > 0:
            raise UsageError(f"bad value ${LIMIT_ENV}={env!r}: expected a number of MB > 0")
        return int(mb * 1e6), f"${LIMIT_ENV}"
    avail, where = None, "MemAvailable"
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                avail = int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    room = _cgroup_headroom()
    if room is not None and (avail is None or room < avail):
        avail, where = max(0, room), "cgroup memory limit"
    if avail is None:  # not Linux: nothing to go by, so nothing is refused
        return 1 << 62, "unknown"
    return avail, where


HINTS = {
    "textures": "use smaller texture files",
    "images": "use a smaller --size",
    "depth": "use a smaller --size",
    "reference renderer": "use a smaller --size (or --backend vulkan)",
    "bake": "use a smaller image",
    "environment": "use a smaller environment file",
    "roughness/metal/AO maps": "use smaller roughness/metal/AO maps, or --shading lab",
}


def check(estimate: Estimate) -> None:
    """UsageError (one line: the job, its estimate, what is available, what to do) when the
    estimate is more than the memory available."""
    have, where = available()
    if estimate.total > have:
        hint = HINTS.get(estimate.largest(), "use a smaller size")
        raise UsageError(
            f"{estimate.what} needs {estimate.describe()}, more than the {gb(have)} "
            f"available ({where}): {hint}"
        )


# --- estimates -------------------------------------------------------------------------


def _levels_texels(w: int, h: int) -> int:
    return sum(a * b for a, b in level_sizes(w, h))


def _bands(texels: int) -> int:
    """The row-band work area for a map of `texels` (a few float64 copies of each texel)."""
    return min(BANDS, 64 * texels)


def _data(i: ImageInfo) -> int:
    """Bytes of a decoded file as read_image keeps it."""
    return i.width * i.height * i.channels * (2 if i.bits > 8 else 1)


def _pillow(i: ImageInfo) -> int:
    """Bytes of Pillow's own decoded image while it is copied out."""
    return i.width * i.height * i.pillow_bpp


def decoded_bytes(i: ImageInfo) -> int:
    """Bytes one file holds while read_image decodes it: Pillow's (or OpenEXR's, tifffile's)
    image and the copy it returns."""
    return _pillow(i) + _data(i)


def data_maps_estimate(est: Estimate, files: list[Path]) -> Estimate:
    """Add a material's roughness / metal / AO files (textures/library.pack_orm): each
    decoded once, packed into one (H, W, 3) map of 8 or 16 bits, uploaded as RGBA with mips."""
    if not files:  # (a built-in: no files, no readers)
        return est
    from .imageio.read import probe

    infos = [i for i in (probe(f) for f in files) if i is not None]
    if not infos:
        return est
    w, h = max(i.width for i in infos), max(i.height for i in infos)
    per = 2 if any(i.bits > 8 for i in infos) else 1
    packed = 3 * per * w * h  # kept by the Material
    rgba = 4 * per * _levels_texels(w, h)  # the uploaded texels, with mips
    decode = max(decoded_bytes(i) for i in infos)
    # decoding a file; the texel levels made; their upload (the device image, its
    # single-level copies on a CPU device, and the staging buffer: material_estimate's rule)
    steps = [decode, rgba + _bands(w * h), rgba + rgba * 5 // 4 + rgba]
    return est.add("roughness/metal/AO maps", packed + max(steps))


def material_estimate(
    est: Estimate,
    color: Path | None = None,
    normal: Path | None = None,
    height: Path | None = None,
    *,
    device: bool = True,
) -> Estimate:
    """Add what loading these files as a material (material_from_files) and, when `device`,
    uploading it holds at its peak. A file that cannot be read adds nothing: loading it
    reports the error."""
    c = n = h = None
    if (color, normal, height) != (None, None, None):  # (a built-in: no files, no readers)
        from .imageio.read import probe

        c, n, h = (probe(f) if f is not None else None for f in (color, normal, height))
    rgba = 4 * c.width * c.height if c else 4
    # While loading: the colour as RGBA8 (which is its own level 0) and the decoded normal
    # and height files are kept; each file's decode holds Pillow's image and the copy.
    kept = rgba + (_data(n) if n else 0) + (_data(h) if h else 0)
    steps = [0]
    if c:
        steps += [_pillow(c) + _data(c), _data(c) + rgba]
    if n:
        steps.append(rgba + _pillow(n) + _data(n))
    if h:
        steps.append(kept - _data(h) + _pillow(h) + _data(h))
    nmap = n or h
    hmap = h or (n if n and n.mode.endswith("A") else None)
    tex = {
        "color": rgba * 4 // 3 + 4,
        "normal": 4 * _levels_texels(nmap.width, nmap.height) if nmap else 4,
        "height": (2 if hmap.bits > 8 else 1) * _levels_texels(hmap.width, hmap.height)
        if hmap
        else 1,
    }
    host = kept + sum(tex.values()) - rgba  # the colour's level 0 is not a copy
    steps.append(host + _bands(max([i.width * i.height for i in (c, n, h) if i] + [1])))
    if device:  # device images, one staging buffer at a time, then the height field
        texels = hmap.width * hmap.height if hmap else 1
        # (+ a quarter: on a CPU device the renderer copies every level >= 1 into an image of
        # its own, for the LOD-band dispatches: docs/performance.md §4)
        images = sum(tex.values()) * 5 // 4
        steps.append(host + images + max(max(tex.values()), FIELD_BPT * texels))
    return est.add("textures", max(steps))


def render_estimate(
    est: Estimate, width: int, height: int, *, grid: bool, backend: str, hits: bool
) -> Estimate:
    """Add one render (or a 2x2 grid of them) of width x height pixels."""
    p = width * height
    if backend == "reference":
        est.add("reference renderer", REFERENCE_BPP * p)
        return est.add("images", (GRID_BPP * 4 if grid else RENDER_BPP) * p)
    est.add("images", GRID_BPP * 4 * p if grid else RENDER_BPP * p)
    return est.add("depth", HITS_BPP * p if hits else 0)


def bake_estimate(
    est: Estimate, path: Path, source: str | None, *, bits: str, png: bool, blur: float = 1.0
) -> Estimate:
    """Add a bake of `path`: decoding it, the maps for `source` (None: not known yet, the
    cheaper row-band bake) and the output texels (`bits` "8", "16" or "auto" as `bake`
    decides it; plus Pillow's copies for a non-PNG output)."""
    from .imageio.read import probe

    i = probe(path)
    if i is None:
        return est
    t = i.width * i.height
    grey = i.mode in ("L", "LA")
    kind = source or ("height" if grey else "color")
    precise = i.bits > 8 or kind == "normal" or (kind == "color" and blur > 0)
    deep = png and (bits == "16" or (bits == "auto" and precise))
    out = t * 5 * (2 if deep else 1) + (0 if png else 8 * t)  # RGBA + --height-out
    work = _bands(t) + (INTEGRATE_BPT * t if kind == "normal" else 0)
    return est.add("bake", max(_pillow(i) + _data(i), _data(i) + work + out))
