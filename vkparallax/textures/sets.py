"""Materials from files: loose colour/normal/height files, material folders and manifests.

A manifest (`material.toml` or `material.json`, or any `*.toml` / `*.json` named directly)
names its maps and defaults: textures/manifest.py. A folder without one is read by the
names of its files (textures/library.py, the table of textures/naming.py; the seed's
`*_colormap.dds` + `*_normalmap.dds` pair works as is).

Loose files and a folder without a manifest are not known to tile (a photo, a scan): their
Material says `tiles = False`, which makes --silhouette their default (scene.resolve); a
manifest says `tiles = true` (its default) or `false`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .. import status
from ..errors import InputError, UsageError, VkParallaxError
from ..imageio.bands import band_rows
from ..imageio.images import LoadedImage
from . import manifest as mf
from .bake import height_of_image, normals_map, normals_of_image
from .floatmaps import as_encoded_normals, srgb16
from .manifest import CONVENTIONS, MANIFEST_NAMES, manifest_defaults, map_files, read_manifest
from .maps import RowMap, image_map
from .material import ORM_MAPS, Material

USER_HEIGHT_SCALE = 0.05
"""Default height scale of user files (spec §4)."""

__all__ = ["CONVENTIONS", "MANIFEST_NAMES", "manifest_defaults"]  # (re-exported)
DATA_MAPS = ("roughness", "gloss", "metallic", "occlusion", "arm", "metallic_roughness", "orm")
"""The map names of material_files that go into the ORM map (decoded for pbr only)."""
PATH_ENV = "VKPARALLAX_MATERIAL_PATH"
"""os.pathsep-separated folders whose material folders/manifests are named materials too."""

_NEUTRAL_GREY = 180


def material_from_files(
    color: str | Path | None = None,
    normal: str | Path | None = None,
    height: str | Path | None = None,
    normal_convention: str = "directx",
    invert_height: bool = False,
    *,
    name: str | None = None,
    height_scale: float = USER_HEIGHT_SCALE,
    description: str = "",
    tiles: bool = False,
    spaces: dict[str, str] | None = None,
) -> Material:
    """A Material from user files (spec §1, §4). Any of the three may be missing:

    no colour -> neutral grey albedo; normal without height -> its alpha is the height (no
    alpha, or all opaque: flat at h = 1); height without normal -> normals derived from it at
    `height_scale`; neither -> flat. Normals are renormalised; 'opengl' flips G on load.
    `spaces` (a manifest's [spaces]): a "linear" colour map is sRGB-encoded on load, an
    "srgb" height map decoded. A float (OpenEXR, TIFF) colour map is linear; a float normal
    map may hold signed vectors (textures/floatmaps.py)."""
    if normal_convention not in CONVENTIONS:
        raise UsageError(
            f"bad value --normal-convention {normal_convention!r}: expected directx or opengl"
        )
    if color is None and normal is None and height is None:
        raise UsageError("no texture files given: expected --color, --normal and/or --height")
    sp = {"color": "srgb", "height": "linear", **(spaces or {})}
    from ..imageio.read import read_image  # (Pillow and the readers: a file material's)

    col_img = read_image(color, "colour map") if color is not None else None
    if col_img is not None and sp["color"] == "linear" and col_img.data.dtype != np.float32:
        col_img = LoadedImage(col_img.path, col_img.pixels, col_img.mode, 16)  # (as float)
    c = _rgba_color(srgb16(col_img)) if col_img is not None else None
    del col_img  # the decoded colour file is not kept: `c` is its texels
    nrm_img = read_image(normal, "normal map") if normal is not None else None
    if nrm_img is not None:
        nrm_img = as_encoded_normals(nrm_img)
    hgt_img = read_image(height, "height map") if height is not None else None

    # The maps stay row-band recipes over the decoded files (maps.RowMap): no float image
    # of a whole map is made here, and texture_levels() streams them into texels.
    h_bits = 8
    h: RowMap | None = None
    if hgt_img is not None:
        # Grey: the value itself; colour: its luminance (= R for a grey image stored as RGB).
        h = height_of_image(hgt_img).map(lambda a: a.astype(np.float32))
        if sp["height"] == "srgb":
            from .library import srgb_to_linear

            h = h.map(lambda a: srgb_to_linear(np.clip(a, 0.0, 1.0)).astype(np.float32))
        h_bits = hgt_img.bits
    elif nrm_img is not None and nrm_img.has_alpha:
        h = image_map(nrm_img, slice(-1, None))
        h_bits = nrm_img.bits
    if h is not None and invert_height:
        h = h.map(lambda a: 1.0 - a)

    if nrm_img is not None:
        n: RowMap | np.ndarray = normals_of_image(nrm_img, normal_convention)
    elif h is not None:
        n = normals_map(h, height_scale, kernel="sobel", wrap=True)
    else:
        n = np.array([[[0.0, 0.0, 1.0]]], np.float32)
    if h is None:
        hmap: RowMap | np.ndarray = np.ones((1, 1), np.float32)
    else:
        hmap = h.map(lambda a: np.clip(a, 0.0, 1.0).astype(np.float32))

    if c is None:
        c = np.full((1, 1, 4), _NEUTRAL_GREY, np.uint8)
        c[..., 3] = 255
    first = next(p for p in (color, normal, height) if p is not None)
    return Material(
        name=name or Path(first).stem,
        color=c,
        normal=n,
        height=hmap,
        height_scale=float(height_scale),
        height_bits=16 if h_bits > 8 else 8,
        description=description
        or "user files: "
        + ", ".join(
            f"{k} {p}"
            for k, p in (("colour", color), ("normal", normal), ("height", height))
            if p is not None
        ),
        tiles=tiles,
    )


def _rgba_color(img: LoadedImage) -> np.ndarray:
    """(H, W, 4) RGBA of a decoded colour map, a band at a time: grey is replicated, a
    missing alpha is opaque; uint8 for 8-bit files, uint16 for 16-bit ones (kept at 16 bits:
    Material.texture_levels uploads them as RGBA16); other types rounded to 8 bits as
    float32 x*255."""
    hgt, wid, ch = img.data.shape
    wide = img.data.dtype == np.uint16
    out = np.empty((hgt, wid, 4), np.uint16 if wide else np.uint8)
    grey = img.mode in ("L", "LA")
    src = [0, 0, 0] if grey else [0, 1, 2]
    if img.has_alpha:
        src.append(ch - 1)
    step = band_rows(wid, 4)
    for r0 in range(0, hgt, step):
        r1 = min(hgt, r0 + step)
        if img.data.dtype in (np.uint8, np.uint16):
            a = img.data[r0:r1]
        else:
            a = np.clip(np.rint(img.float_rows(r0, r1) * 255), 0, 255).astype(np.uint8)
        out[r0:r1, :, : len(src)] = a[..., src]
        if len(src) == 3:
            out[r0:r1, :, 3] = 65535 if wide else 255
    return out


# --- folders and manifests -------------------------------------------------------------


def material_from_manifest(path: str | Path) -> Material:
    """Load the material a manifest describes (textures/manifest.py); paths are relative to
    its folder, each checked before anything is decoded."""
    from .library import Channel, pack_orm

    path = Path(path)
    data = read_manifest(path)
    where = f"material manifest {path}"
    files = mf.map_files(path, data, where)
    defaults = manifest_defaults(data.get("defaults", {}), where, path.parent)
    spaces = mf.spaces(data, where)
    packed = mf.orm_channels(data, where)
    conv = mf.string(data, "normal_convention", where) or "directx"
    if conv not in CONVENTIONS:
        raise InputError(f"bad {where}: normal_convention {conv!r} (expected directx or opengl)")
    invert = mf.flag(data, "invert_height", where, False)
    tiles = mf.flag(data, "tiles", where, True)
    name = mf.string(data, "name", where)
    description = mf.string(data, "description", where) or ""
    unused = [m for m in mf.UNUSED_MAPS if m in files]
    if unused:
        description += (" " if description else "") + (
            f"({' and '.join(unused)} map{'s' if len(unused) > 1 else ''} not used: the "
            "renderer has no such term)"
        )
    m = material_from_files(
        color=files.get("color"),
        normal=files.get("normal"),
        height=files.get("height"),
        normal_convention=conv,
        invert_height=invert,
        name=name or (path.parent.name if path.name in MANIFEST_NAMES else path.stem),
        height_scale=float(defaults.get("height_scale", USER_HEIGHT_SCALE)),
        description=description,
        tiles=tiles,
        spaces=spaces,
    )
    channels: dict[str, Channel] = {}
    if "orm" in files:
        for i, mp in enumerate(packed):
            if mp is not None:
                channels[mp] = Channel(files["orm"], i, srgb=spaces["orm"] == "srgb")
    for mp, role in (
        ("occlusion", "occlusion"),
        ("roughness", "roughness"),
        ("metallic", "metallic"),
    ):
        if role in files:  # a separate map before the packed one's channel
            channels[mp] = Channel(files[role], 0, srgb=spaces[role] == "srgb")
    if "gloss" in files:
        channels["roughness"] = Channel(files["gloss"], 0, True, spaces["gloss"] == "srgb")
    if channels:
        m = Material(
            m.name, m.color, m._normal, m._height, height_scale=m.height_scale,
            height_bits=m.height_bits, description=m.description, tiles=m.tiles,
            orm=lambda: pack_orm(channels, where),
            orm_maps=tuple(k for k in ORM_MAPS if k in channels),
        )  # fmt: skip
        m.pbr_default = True
    m.defaults = defaults
    return m


def material_from_folder(folder: str | Path) -> Material:
    """A folder with a manifest, or with files named as the naming table says."""
    folder = Path(folder)
    for name in MANIFEST_NAMES:
        if (folder / name).is_file():
            return material_from_manifest(folder / name)
    from . import library

    ins = library.inspect_folder(folder)
    library.check(ins)
    for note in ins.notes:
        status.status(note)
    m = library.base_maps(ins)
    base = material_from_files(
        color=m["color"],
        normal=m["normal"],
        height=m["height"],
        normal_convention=str(m["convention"]),
        name=folder.name,
    )
    out = library.with_orm(base, ins)
    out.pbr_default = bool(out.orm_maps)
    return out


def _search_path() -> list[Path]:
    return [Path(p) for p in os.environ.get(PATH_ENV, "").split(os.pathsep) if p]


def is_material_folder(p: Path) -> bool:
    """Whether folder `p` has a manifest or files named as the naming table's maps."""
    from .library import inspect_folder

    if any((p / n).is_file() for n in MANIFEST_NAMES):
        return True
    try:
        return inspect_folder(p).is_material
    except InputError:
        return False


def user_materials(
    extra: list[Path] | None = None, skipped: list[Path] | None = None
) -> dict[str, Path]:
    """Named materials in the folders `extra` and $VKPARALLAX_MATERIAL_PATH (each material
    folder or manifest inside one is a material named after it): name -> folder/manifest.
    The folders that are not materials are appended to `skipped`, when given."""
    out: dict[str, Path] = {}
    for root in [*(extra or []), *_search_path()]:
        if not root.is_dir():
            continue
        for p in sorted(root.iterdir()):
            if p.is_dir():
                if is_material_folder(p):
                    out.setdefault(p.name, p)
                elif skipped is not None:
                    skipped.append(p)
            elif p.is_file() and p.suffix.lower() in (".toml", ".json"):
                out.setdefault(p.stem, p)
    return out


def material_files(name_or_path: str | Path) -> dict[str, Path]:
    """The image files (map -> path) the material `load_material` would load, found without
    decoding anything; {} for a built-in, and for anything that does not resolve (loading
    it then says why). For estimating memory before a job starts."""
    from .procedural import BUILTIN

    key = str(name_or_path)
    try:
        p = Path(key)
        if key in BUILTIN:
            return {}
        if p.is_dir():
            for name in MANIFEST_NAMES:
                if (p / name).is_file():
                    return material_files(p / name)
            from .library import base_maps, inspect_folder

            ins = inspect_folder(p)
            found = {k: v for k, v in base_maps(ins).items() if isinstance(v, Path)}
            return found | {r: f for r, f in ins.roles.items() if r not in found and r != "normal"}
        if p.is_file() and p.suffix.lower() in (".toml", ".json"):
            data = read_manifest(p)
            return map_files(p, data, f"material manifest {p}")
        user = user_materials()
        return material_files(user[key]) if key in user else {}
    except (VkParallaxError, OSError):
        return {}


def load_material(name_or_path: str | Path) -> Material:
    """A built-in by name, a named material on $VKPARALLAX_MATERIAL_PATH, or a path to a
    material folder or manifest. UsageError naming the choices if it is none of these."""
    from .procedural import BUILTIN

    key = str(name_or_path)
    if key in BUILTIN:
        return BUILTIN[key]()
    p = Path(key)
    if p.is_dir():
        return material_from_folder(p)
    if p.is_file():
        if p.suffix.lower() in (".toml", ".json"):
            return material_from_manifest(p)
        raise UsageError(
            f"bad value --material {key}: a single image is not a material "
            "(use --color/--normal/--height, or a folder or .toml manifest)"
        )
    user = user_materials()
    if key in user:
        return load_material(user[key])
    import difflib

    names = [*BUILTIN, *user]
    close = difflib.get_close_matches(key, names, n=1, cutoff=0.6)
    hint = f" (did you mean {close[0]!r}?)" if close else ""
    raise UsageError(
        f"unknown material {key!r}{hint}: expected one of {', '.join(names)}, or a path to a "
        "material folder or .toml/.json manifest"
    )
