"""Material folders as material libraries and exporters name their maps (spec §7), read
without a manifest:

| map | ambientCG | Poly Haven | glTF exporters |
|---|---|---|---|
| base colour (sRGB) | `*_Color` | `*_diff_*` | `*baseColor*` |
| normal, OpenGL (+Y up) | `*_NormalGL` | `*_nor_gl_*` | `*normal*` (glTF's convention) |
| normal, DirectX (+Y down) | `*_NormalDX` | `*_nor_dx_*` | |
| height / displacement | `*_Displacement` | `*_disp_*` | |
| roughness | `*_Roughness` | `*_rough_*` | |
| metallic | `*_Metalness` | `*_metal_*` | |
| ambient occlusion | `*_AmbientOcclusion` | `*_ao_*` | `*occlusion*` |
| packed R AO, G rough, B metal | | `*_arm_*` (also `*_orm_*`) | |
| packed G rough, B metal | | | `*metallicRoughness*` |

A name is split into words at `_`, `-`, `.` and spaces, matched case-insensitively. A folder
is read this way when one of its files names a map only materials of this kind have
(roughness, metal, AO, a packed map, or an explicitly GL/DX normal); otherwise the older
folder rule of textures/sets.py applies unchanged. Colour maps are sRGB, every other map
linear. 16-bit PNG data maps and OpenEXR data maps (roughness, metal, AO, packed) keep their
precision (uploaded as 16-bit UNORM). With both a GL and a DX normal map the GL one is used.

Errors (one line, exit 2): no colour map; two files claiming one map (a roughness map and a
packed map both claim roughness; a 1K and a 2K colour map both claim colour)."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import UsageError
from .io import FORMATS, read_image
from .material import ORM_MAPS, Material

MAP_ROLES = ("color", "normal_gl", "normal_dx", "height", "roughness", "metallic", "occlusion")
PACKED = {"arm": ("occlusion", "roughness", "metallic"), "metallic_roughness": (
    "roughness",
    "metallic",
)}  # fmt: skip
_WORDS = {
    "color": {"color", "diff", "basecolor", "albedo", "diffuse"},
    "height": {"displacement", "disp", "height"},
    "roughness": {"roughness", "rough"},
    "metallic": {"metalness", "metal", "metallic"},
    "occlusion": {"ambientocclusion", "ao", "occlusion"},
    "arm": {"arm", "orm"},
    "metallic_roughness": {"metallicroughness"},
    "normal_gl": {"normalgl"},
    "normal_dx": {"normaldx"},
}
LIBRARY_ROLES = {"roughness", "metallic", "occlusion", "arm", "metallic_roughness"}
LIBRARY_ROLES |= {"normal_gl", "normal_dx"}
"""Roles only a PBR material library names: a folder with one is read by this module."""
EXTENSIONS = (*FORMATS, ".exr")


@dataclass
class Inspection:
    """What each file of a folder was taken as, and what is missing."""

    folder: Path
    roles: dict[str, Path] = field(default_factory=dict)  # role -> file
    files: dict[Path, str | None] = field(default_factory=dict)  # file -> role (None: unused)
    conflicts: list[tuple[str, Path, Path]] = field(default_factory=list)

    @property
    def is_library(self) -> bool:
        return bool(LIBRARY_ROLES & set(self.roles))

    def claims(self) -> dict[str, list[str]]:
        """Each map of spec §7 -> the roles that give it (a packed map gives several)."""
        out: dict[str, list[str]] = {}
        for role in self.roles:
            for m in PACKED.get(role, (role,)):
                out.setdefault(m, []).append(role)
        return out

    def missing(self) -> list[str]:
        have = set(self.claims())
        if {"normal_gl", "normal_dx"} & have:
            have.add("normal")
        return [m for m in ("color", "normal", "height", *ORM_MAPS) if m not in have]


def _role(path: Path, gltf: bool) -> str | None:
    words = [w for w in re.split(r"[_\-. ]+", path.stem.lower()) if w]
    found = None
    for i, w in enumerate(words):
        role = None
        nxt = words[i + 1] if i + 1 < len(words) else ""
        if w in ("nor", "normal") and nxt in ("gl", "dx"):
            role = f"normal_{nxt}"
        elif w == "normal" or w == "nor":
            role = "normal_gl" if gltf else "normal"
        else:
            role = next((r for r, ws in _WORDS.items() if w in ws), None)
        if role is not None:
            found = role  # the last map word wins: "brick_diff_1k" -> diff
    return found


def inspect_folder(folder: str | Path) -> Inspection:
    """Classify every image file of `folder` by its name (module docstring)."""
    folder = Path(folder)
    files = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in EXTENSIONS)
    stems = " ".join(p.stem.lower() for p in files)
    gltf = "basecolor" in stems or "metallicroughness" in stems
    out = Inspection(folder)
    for p in files:
        role = _role(p, gltf)
        out.files[p] = role
        if role is None:
            continue
        if role in out.roles:
            out.conflicts.append((role, out.roles[role], p))
        else:
            out.roles[role] = p
    for m, roles in out.claims().items():
        if len(roles) > 1:
            a, b = (out.roles[r] for r in roles[:2])
            out.conflicts.append((m, a, b))
    if "normal_gl" in out.roles and "normal_dx" in out.roles:
        out.files[out.roles.pop("normal_dx")] = "normal_dx unused"
    return out


def check(ins: Inspection) -> None:
    """UsageError for a library folder that cannot be a material."""
    if ins.conflicts:
        role, a, b = ins.conflicts[0]
        raise UsageError(
            f"bad material folder {ins.folder}: {a.name} and {b.name} both claim the {role} "
            "map (remove one)"
        )
    if "color" not in ins.roles:
        raise UsageError(
            f"bad material folder {ins.folder}: no base colour map (expected a file named "
            "*_Color, *_diff_* or *baseColor*)"
        )
    for role, p in ins.roles.items():
        if p.suffix.lower() == ".exr" and role in ("color", "normal_gl", "normal_dx", "height"):
            raise UsageError(
                f"bad material folder {ins.folder}: {p.name}: OpenEXR {role} maps are not "
                "read (only roughness, metal, AO and packed maps may be .exr)"
            )


def _data_map(path: Path) -> np.ndarray:
    """(H, W, C) float64 in [0, 1] of a linear data map (8/16-bit image or OpenEXR)."""
    if path.suffix.lower() == ".exr":
        from ..output import read_exr

        return np.clip(read_exr(path).astype(np.float64), 0.0, 1.0)
    img = read_image(path, "data map")
    return img.data.astype(np.float64) / img.top


def _channel(a: np.ndarray, c: int) -> np.ndarray:
    return a[..., min(c, a.shape[2] - 1)] if a.ndim == 3 else a


def _bits(path: Path) -> int:
    if path.suffix.lower() == ".exr":
        return 16
    return read_image(path, "data map").bits


def base_maps(ins: Inspection) -> dict[str, Path | str | None]:
    """The colour, normal and height files of a (checked) library folder and the normal map's
    convention: the arguments of textures.sets.material_from_files."""
    r = ins.roles
    normal = r.get("normal_gl") or r.get("normal_dx") or r.get("normal")
    conv = "directx" if normal is not None and normal == r.get("normal_dx") else "opengl"
    if normal is not None and normal == r.get("normal"):
        conv = "directx"  # an unqualified name outside glTF folders: the older rule's default
    return {"color": r["color"], "normal": normal, "height": r.get("height"), "convention": conv}


def with_orm(base: Material, ins: Inspection) -> Material:
    """`base` (the folder's colour, normal and height: `base_maps`) with the folder's
    roughness, metal and AO maps packed into its ORM map."""
    r, folder = ins.roles, ins.folder
    maps: dict[str, np.ndarray] = {}
    sources = [k for k in ("arm", "metallic_roughness", *ORM_MAPS) if k in r]
    bits = 8
    for role in sources:
        a = _data_map(r[role])
        bits = max(bits, _bits(r[role]))
        if role == "arm":
            maps.update(occlusion=_channel(a, 0), roughness=_channel(a, 1))
            maps["metallic"] = _channel(a, 2)
        elif role == "metallic_roughness":
            maps.update(roughness=_channel(a, 1), metallic=_channel(a, 2))
        else:
            maps[role] = _channel(a, 0)
    if not maps:
        return base
    shapes = {m.shape for m in maps.values()}
    if len(shapes) > 1:
        raise UsageError(
            f"bad material folder {ins.folder}: its roughness/metal/AO maps differ in size "
            f"({', '.join(f'{s[1]}x{s[0]}' for s in sorted(shapes))}): expected one size"
        )
    orm = np.ones(next(iter(shapes)) + (3,), np.float64)
    for i, m in enumerate(ORM_MAPS):
        if m in maps:
            orm[..., i] = maps[m]
    dtype = np.uint16 if bits > 8 else np.uint8
    top = np.iinfo(dtype).max
    packed = np.clip(np.rint(orm * top), 0, top).astype(dtype)
    return Material(
        base.name, base.color, base._normal, base._height, height_scale=base.height_scale,
        height_bits=base.height_bits, description=f"material folder {folder} (by file names)",
        defaults=base.defaults, orm=packed, orm_maps=tuple(m for m in ORM_MAPS if m in maps),
    )  # fmt: skip


LABELS = {
    "color": "base colour (sRGB)",
    "normal_gl": "normal, OpenGL convention (+Y up)",
    "normal_dx": "normal, DirectX convention (+Y down)",
    "normal": "normal (DirectX convention, the default)",
    "height": "height / displacement",
    "roughness": "roughness",
    "metallic": "metallic",
    "occlusion": "ambient occlusion",
    "arm": "packed: R occlusion, G roughness, B metallic",
    "metallic_roughness": "packed (glTF): G roughness, B metallic",
}


def describe(ins: Inspection) -> list[str]:
    """The lines of `vkparallax materials --inspect`."""
    lines = [f"{ins.folder}:"]
    width = max((len(p.name) for p in ins.files), default=0)
    for p, role in ins.files.items():
        if role is None:
            what = "(not a map name: ignored)"
        elif role in LABELS:
            what = LABELS[role]
        else:
            what = LABELS["normal_dx"] + ", unused: its OpenGL twin is used"
        lines.append(f"  {p.name:<{width}}  {what}")
    for role, a, b in ins.conflicts:
        lines.append(f"  conflict: {a.name} and {b.name} both claim the {role} map")
    miss = ins.missing()
    lines.append("  missing: " + (", ".join(miss) if miss else "nothing"))
    consts = {"roughness": "--roughness (default 0.5)", "metallic": "--metallic (default 0)"}
    for m in miss:
        if m in consts:
            lines.append(f"    {m}: the constant {consts[m]}")
    if "color" in miss:
        lines.append("  not a material: a base colour map is required")
    return lines
