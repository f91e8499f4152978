"""Material folders as material libraries and exporters ship them, read without a manifest.

Each image file is taken as the map its name says (the table of textures/naming.py,
documented in docs/textures.md: ambientCG, Poly Haven, glTF, Substance, Megascans and the
game-engine suffixes). Where two files claim one map the naming table's precedence picks
one and a line on stderr says which (identical files are one file, no line); a tie it cannot
break is an error. A gloss map is roughness = 1 - gloss; specular, cavity, opacity and
emissive maps are recognised and listed as not used (docs/textures.md says why).

A folder is a material when it has a colour, normal or height map; a folder with PBR maps
(roughness, metal, AO, gloss, a packed map or an explicitly GL/DX normal) needs its colour
map too. Colour maps are sRGB, every other map linear. Roughness, metal and AO maps are
checked against the memory budget from their headers and decoded only when a render asks
for the ORM map (`Material.orm_texture`: --shading pbr), each to its stored type, packed a
band at a time (never a float64 copy of a whole map).
"""

from __future__ import annotations

import filecmp
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import InputError, UsageError
from ..imageio.bands import band_rows
from ..imageio.images import ImageInfo
from ..imageio.read import FORMATS, probe, read_image
from .material import ORM_MAPS, Material
from .naming import GIVES, PACKED, UNUSED, match

EXTENSIONS = tuple(FORMATS)
LIBRARY_ROLES = {"roughness", "gloss", "metallic", "occlusion", "arm", "metallic_roughness"}
LIBRARY_ROLES |= {"normal_gl", "normal_dx"}
"""Roles only a PBR material names: a folder with one needs a base colour map."""

SOURCES = {
    "occlusion": ("occlusion", "arm"),
    "roughness": ("roughness", "gloss", "arm", "metallic_roughness"),
    "metallic": ("metallic", "arm", "metallic_roughness"),
}
"""Each ORM channel -> the roles that can give it, the first present wins (a separate map
before a packed one; roughness before gloss)."""


@dataclass
class Inspection:
    """What each file of a folder was taken as, what was skipped and why, what is missing."""

    folder: Path
    roles: dict[str, Path] = field(default_factory=dict)  # role -> the file used
    files: dict[Path, str | None] = field(default_factory=dict)  # image -> its name's role
    skipped: dict[Path, str] = field(default_factory=dict)  # any file not used -> why
    conflicts: list[tuple[str, Path, Path]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)  # precedence picks (said on stderr)
    gltf: bool = False  # glTF / Substance names: an unqualified normal map is OpenGL

    @property
    def is_library(self) -> bool:
        return bool(LIBRARY_ROLES & set(self.roles))

    @property
    def is_material(self) -> bool:
        have = set(self.claims())
        return bool({"color", "normal", "height"} & have) and (
            "color" in have or not self.is_library
        )

    def claims(self) -> dict[str, list[str]]:
        """Each map of spec §7.3 -> the roles that give it (a packed map gives several)."""
        out: dict[str, list[str]] = {}
        for role in self.roles:
            for m in GIVES.get(role, (role,)):
                out.setdefault(m, []).append(role)
        return out

    def missing(self) -> list[str]:
        have = set(self.claims())
        return [m for m in ("color", "normal", "height", *ORM_MAPS) if m not in have]

    def orm_sources(self) -> dict[str, str]:
        """ORM channel -> the role giving it (SOURCES' order)."""
        out = {}
        for m, roles in SOURCES.items():
            role = next((r for r in roles if r in self.roles), None)
            if role is not None:
                out[m] = role
        return out


def _bits(p: Path, info: ImageInfo | None) -> int:
    if p.suffix.lower() in (".exr",):
        return 32
    if info is None:
        return 0
    return info.bits


def _same_bytes(a: Path, b: Path) -> bool:
    try:
        return filecmp.cmp(a, b, shallow=False)
    except OSError:
        return False


def inspect_folder(folder: str | Path) -> Inspection:
    """Classify every file of `folder` by its name (module docstring); nothing decoded."""
    folder = Path(folder)
    try:
        entries = sorted(folder.iterdir())
    except OSError as e:
        raise InputError(f"cannot read material folder {folder}: {e.strerror or e}") from None
    out = Inspection(folder)
    claimed: dict[str, list[tuple[int, int, Path]]] = {}
    for p in entries:
        if p.is_dir():
            continue
        if not p.is_file():  # a FIFO, socket or device (or a link to one): never opened
            out.skipped[p] = "not a regular file (a FIFO, socket or device)"
            continue
        if p.suffix.lower() not in EXTENSIONS:
            out.skipped[p] = f"not an image this reads ({', '.join(EXTENSIONS)})"
            continue
        m = match(p.stem)
        out.files[p] = m.role if m else None
        if m is None:
            out.skipped[p] = "not a map name (docs/textures.md, the naming table)"
            continue
        if m.role in UNUSED:
            out.skipped[p] = UNUSED[m.role]
            continue
        if m.word in ("basecolor", "basecolour", "metallicroughness"):
            out.gltf = True
        info = probe(p)
        claimed.setdefault(m.role, []).append((m.rank, -_bits(p, info), p))
    if out.gltf and "normal" in claimed:  # glTF's (and Substance's) convention is OpenGL
        for c in claimed.pop("normal"):
            claimed.setdefault("normal_gl", []).append(c)
            out.files[c[2]] = "normal_gl"
    for role, cands in claimed.items():
        cands.sort(key=lambda c: (c[0], c[1], c[2].name))
        best = cands[0]
        out.roles[role] = best[2]
        for c in cands[1:]:
            if _same_bytes(best[2], c[2]):
                out.skipped[c[2]] = f"the same file as {best[2].name}"
                continue
            if c[:2] == best[:2]:
                out.conflicts.append((role, best[2], c[2]))
                continue
            why = "a higher-precedence name" if c[0] != best[0] else "more bits"
            out.notes.append(
                f"material folder {folder}: {role} map {best[2].name}, not {c[2].name} ({why}; "
                "docs/textures.md)"
            )
            out.skipped[c[2]] = f"{role}: {best[2].name} is used ({why})"
    if "normal_gl" in out.roles or "normal_dx" in out.roles:  # an explicit convention wins
        for r in ("normal", "normal_dx") if "normal_gl" in out.roles else ("normal",):
            if r in out.roles:
                p = out.roles.pop(r)
                normal = out.roles.get("normal_gl") or out.roles["normal_dx"]
                out.skipped[p] = f"normal: {normal.name} is used (its convention is named)"
    used = out.orm_sources()
    for mp, role in used.items():
        for r in SOURCES[mp]:
            if r != role and r in out.roles and mp in GIVES.get(r, (r,)):
                why = "a roughness map before a gloss map" if r == "gloss" else (
                    "a separate map before a packed one" if r in PACKED else
                    "an ARM/ORM map before glTF's metallicRoughness"
                )  # fmt: skip
                out.notes.append(
                    f"material folder {folder}: {mp} from {out.roles[role].name}, not "
                    f"{out.roles[r].name} ({why}; docs/textures.md)"
                )
    for r in [r for r in SOURCES["roughness"] if r in out.roles]:  # gloss and packed maps
        if r not in used.values():
            p = out.roles.pop(r)
            out.skipped[p] = "not used: " + ", ".join(
                f"{m} from {out.roles[used[m]].name}" for m in GIVES[r] if m in used
            )
    return out


def check(ins: Inspection) -> None:
    """UsageError for a folder that cannot be a material."""
    if ins.conflicts:
        role, a, b = ins.conflicts[0]
        raise UsageError(
            f"bad material folder {ins.folder}: {a.name} and {b.name} both claim the {role} "
            "map (remove one, or name the maps in a material.toml)"
        )
    if ins.is_library and "color" not in ins.roles:
        raise UsageError(
            f"bad material folder {ins.folder}: no base colour map (expected a file named "
            "*_Color, *_BaseColor, *_Albedo, *_diff_* or *_d; docs/textures.md)"
        )
    if not ins.is_material:
        raise InputError(
            f"cannot use material folder {ins.folder}: no material.toml/material.json and no "
            "image named as a colour, normal or height map (docs/textures.md, the naming table)"
        )


def base_maps(ins: Inspection) -> dict[str, Path | str | None]:
    """The colour, normal and height files of a (checked) folder and the normal map's
    convention: the arguments of textures.sets.material_from_files."""
    r = ins.roles
    normal = r.get("normal_gl") or r.get("normal_dx") or r.get("normal")
    if normal is not None and normal == r.get("normal"):
        conv = "directx"  # not named, outside glTF/Substance folders: the older rule's
    else:
        conv = "directx" if normal is not None and normal == r.get("normal_dx") else "opengl"
    return {
        "color": r.get("color"),
        "normal": normal,
        "height": r.get("height"),
        "convention": conv,
    }


@dataclass(frozen=True)
class Channel:
    """One ORM channel's source: a file, the channel of it, and 1 - x for a gloss map."""

    path: Path
    channel: int
    invert: bool = False
    srgb: bool = False  # sRGB-encoded data (a manifest's [spaces]): decoded to linear


def orm_channels(ins: Inspection) -> dict[str, Channel]:
    """ORM map name -> where its values come from."""
    out = {}
    for m, role in ins.orm_sources().items():
        p = ins.roles[role]
        if role in PACKED:
            out[m] = Channel(p, PACKED[role].index(m))
        else:
            out[m] = Channel(p, 0, invert=role == "gloss")
    return out


def pack_orm(channels: dict[str, Channel], where: str) -> np.ndarray:
    """(H, W, 3) uint8 or uint16 ORM texels (a missing map is 1) from the channels' files:
    each header is checked against the memory budget first (the colour map's rule), each
    file decoded once to its stored type and packed a band at a time."""
    from .. import budget

    files = sorted({c.path for c in channels.values()})
    infos = {}
    for p in files:
        info = probe(p)
        if info is None:
            read_image(p, f"{_label(channels, p)} map")  # says why it cannot be read
            raise InputError(f"cannot read {_label(channels, p)} map {p}")
        infos[p] = info
    sizes = {(i.width, i.height) for i in infos.values()}
    if len(sizes) > 1:
        raise UsageError(
            f"bad {where}: its roughness/metal/AO maps differ in size "
            f"({', '.join(f'{w}x{h}' for w, h in sorted(sizes))}): expected one size"
        )
    w, h = next(iter(sizes))
    wide = any(i.bits > 8 for i in infos.values())
    dtype = np.uint16 if wide else np.uint8
    est = budget.Estimate(f"loading the roughness/metal/AO maps of {where}")
    est.add("base", budget.BASE)
    decoded = [budget.decoded_bytes(i) for i in infos.values()]
    est.add("roughness/metal/AO maps", w * h * 3 * np.dtype(dtype).itemsize + max(decoded))
    budget.check(est)
    top = float(np.iinfo(dtype).max)
    out = np.full((h, w, 3), np.iinfo(dtype).max, dtype)
    for p in files:
        img = read_image(p, f"{_label(channels, p)} map")
        step = band_rows(w, img.data.shape[2])
        for m, c in channels.items():
            if c.path != p:
                continue
            i, ch = ORM_MAPS.index(m), min(c.channel, img.data.shape[2] - 1)
            for r0 in range(0, h, step):
                x = img.float_rows(r0, r0 + step)[..., ch].astype(np.float64)  # (a band)
                x = np.clip(x, 0.0, 1.0)
                if c.srgb:
                    x = srgb_to_linear(x)
                out[r0 : r0 + step, :, i] = np.rint((1.0 - x if c.invert else x) * top)
        del img
    return out


def srgb_to_linear(x: np.ndarray) -> np.ndarray:
    """The sRGB decoding of values in [0, 1] (IEC 61966-2-1)."""
    return np.where(x <= 0.04045, x / 12.92, ((np.maximum(x, 0.04045) + 0.055) / 1.055) ** 2.4)


def _label(channels: dict[str, Channel], p: Path) -> str:
    return "/".join(m for m, c in channels.items() if c.path == p)


def with_orm(base: Material, ins: Inspection) -> Material:
    """`base` (the folder's colour, normal and height: `base_maps`) with the folder's
    roughness, metal and AO maps as its ORM map, decoded when first used."""
    channels = orm_channels(ins)
    if not channels:
        return base
    where = f"material folder {ins.folder}"
    return Material(
        base.name, base.color, base._normal, base._height, height_scale=base.height_scale,
        height_bits=base.height_bits, description=f"{where} (by file names)",
        defaults=base.defaults, orm=lambda: pack_orm(channels, where),
        orm_maps=tuple(m for m in ORM_MAPS if m in channels), tiles=base.tiles,
    )  # fmt: skip


LABELS = {
    "color": "base colour (sRGB)",
    "normal_gl": "normal, OpenGL convention (+Y up)",
    "normal_dx": "normal, DirectX convention (+Y down)",
    "normal": "normal (convention not named: DirectX; OpenGL in glTF/Substance folders)",
    "height": "height / displacement",
    "roughness": "roughness",
    "gloss": "glossiness (roughness = 1 - gloss)",
    "metallic": "metallic",
    "occlusion": "ambient occlusion",
    "arm": "packed: R occlusion, G roughness, B metallic",
    "metallic_roughness": "packed (glTF): G roughness, B metallic",
}


def describe(ins: Inspection) -> list[str]:
    """The lines of `vkparallax materials --inspect` for one folder."""
    lines = [f"{ins.folder}:"]
    shown = [*ins.files, *(p for p in ins.skipped if p not in ins.files)]
    width = max((len(p.name) for p in shown), default=0)
    for p in shown:
        role = ins.files.get(p)
        if p in ins.skipped:
            what = f"(ignored: {ins.skipped[p]})"
        else:
            what = LABELS.get(str(role), str(role))
        lines.append(f"  {p.name:<{width}}  {what}")
    for role, a, b in ins.conflicts:
        lines.append(f"  conflict: {a.name} and {b.name} both claim the {role} map")
    miss = ins.missing()
    lines.append("  missing: " + (", ".join(miss) if miss else "nothing"))
    consts = {"roughness": "--roughness (default 0.5)", "metallic": "--metallic (default 0)"}
    for m in miss:
        if m in consts:
            lines.append(f"    {m}: the constant {consts[m]}")
    if "color" in miss and ins.is_library:
        lines.append("  not a material: a base colour map is required")
    elif not ins.is_material:
        lines.append("  not a material: no colour, normal or height map")
    return lines


def as_json(ins: Inspection) -> dict:
    """One folder's inspection as `materials --inspect --json` prints it."""
    return {
        "folder": str(ins.folder),
        "material": ins.is_material and not ins.conflicts,
        "maps": {r: str(p) for r, p in ins.roles.items()},
        "skipped": {str(p): why for p, why in ins.skipped.items()},
        "conflicts": [[r, str(a), str(b)] for r, a, b in ins.conflicts],
        "notes": ins.notes,
        "missing": ins.missing(),
    }
