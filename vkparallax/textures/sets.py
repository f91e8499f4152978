"""Materials from files: loose colour/normal/height files, material folders and manifests.

A manifest (`material.toml` or `material.json`, or any `*.toml` / `*.json` named directly)::

    name = "old-bricks"                 # default: the folder / file stem
    description = "what it shows"
    color = "bricks_color.png"          # paths relative to the manifest
    normal = "bricks_normal.png"        # its alpha is the height unless `height` is given
    height = "bricks_height.png"        # optional; alone, the normals are derived from it
    normal_convention = "directx"       # or "opengl" (G flipped on load)
    invert_height = false               # true: the height file is a depth map (1 = deepest)
    tiles = true                        # the maps repeat seamlessly (default true); false:
                                        # rendered with --silhouette unless a flag says

    [defaults]                          # Scene fields (spec §1-3 flag names, '_' for '-')
    height_scale = 0.08
    tiling = 2
    min_samples = 8
    max_samples = 48
    specular_strength = 0.3
    shininess = 30

A folder without a manifest is searched for files by name: *color*/*colour*/*albedo*/
*diffuse*/*basecolor*, *normal*/*nrm*, *height*/*disp*/*bump* (the seed's
`*_colormap.dds` + `*_normalmap.dds` pair works as is).

Loose files and a folder without a manifest are not known to tile (a photo, a scan): their
Material says `tiles = False`, which makes --silhouette their default (scene.resolve); a
manifest says `tiles = true` (its default) or `false`.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from ..errors import InputError, UsageError
from .bake import height_of_image, normals_map, normals_of_image
from .io import FORMATS, LoadedImage, band_rows, read_image
from .maps import RowMap, image_map
from .material import Material

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10: the same parser, as the tomli package
    import tomli as tomllib

USER_HEIGHT_SCALE = 0.05
"""Default height scale of user files (spec §4)."""

CONVENTIONS = ("directx", "opengl")
MANIFEST_NAMES = ("material.toml", "material.json")
PATH_ENV = "VKPARALLAX_MATERIAL_PATH"
"""os.pathsep-separated folders whose material folders/manifests are named materials too."""

_NEUTRAL_GREY = 180


def _scene_fields() -> set[str]:
    from ..scene import FIELD_NAMES

    return set(FIELD_NAMES) - {"width", "height"}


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
) -> Material:
    """A Material from user files (spec §1, §4). Any of the three may be missing:

    no colour -> neutral grey albedo; normal without height -> its alpha is the height (no
    alpha, or all opaque: flat at h = 1); height without normal -> normals derived from it at
    `height_scale`; neither -> flat. Normals are renormalised; 'opengl' flips G on load."""
    if normal_convention not in CONVENTIONS:
        raise UsageError(
            f"bad value --normal-convention {normal_convention!r}: expected directx or opengl"
        )
    if color is None and normal is None and height is None:
        raise UsageError("no texture files given: expected --color, --normal and/or --height")
    col_img = read_image(color, "colour map") if color is not None else None
    c = _rgba_color(col_img) if col_img is not None else None
    del col_img  # the decoded colour file is not kept: `c` is its texels
    nrm_img = read_image(normal, "normal map") if normal is not None else None
    hgt_img = read_image(height, "height map") if height is not None else None

    # The maps stay row-band recipes over the decoded files (maps.RowMap): no float image
    # of a whole map is made here, and texture_levels() streams them into texels.
    h_bits = 8
    h: RowMap | None = None
    if hgt_img is not None:
        # Grey: the value itself; colour: its luminance (= R for a grey image stored as RGB).
        h = height_of_image(hgt_img).map(lambda a: a.astype(np.float32))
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

_ROLE_WORDS = {
    "color": ("basecolor", "albedo", "diffuse", "colour", "color", "_col", "_diff"),
    "normal": ("normal", "nrm", "_nor"),
    "height": ("height", "disp", "bump", "_hgt"),
}


def _guess_files(folder: Path) -> dict[str, Path]:
    files = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() in FORMATS)
    found: dict[str, Path] = {}
    for role, words in _ROLE_WORDS.items():
        for p in files:
            stem = p.stem.lower()
            if any(w in stem for w in words) and p not in found.values():
                found.setdefault(role, p)
    return found


def _read_manifest(path: Path) -> dict:
    try:
        text = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read material manifest {path}: {e.strerror or e}") from None
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            data = tomllib.loads(text.decode("utf-8"))
    except (ValueError, UnicodeDecodeError) as e:
        kind = "JSON" if path.suffix.lower() == ".json" else "TOML"
        raise InputError(f"cannot read material manifest {path}: not valid {kind} ({e})") from None
    if not isinstance(data, dict):
        raise InputError(f"cannot read material manifest {path}: expected a table of keys")
    return data


_MANIFEST_KEYS = {
    "name",
    "description",
    "color",
    "colour",
    "normal",
    "height",
    "normal_convention",
    "invert_height",
    "tiles",
    "defaults",
}


def manifest_defaults(defaults: object, where: str) -> dict:
    """A manifest's [defaults] table, each value checked by the Scene's own rule (lists
    become vectors); InputError naming the manifest and the key otherwise."""
    from ..errors import SceneError
    from ..scene import check_field

    if not isinstance(defaults, dict):
        raise InputError(f"bad {where}: [defaults] must be a table")
    allowed = _scene_fields()
    out = {}
    for k, v in defaults.items():
        if k not in allowed:
            raise InputError(
                f"bad {where}: unknown default {k!r} (expected Scene fields such "
                "as height_scale, tiling, min_samples, max_samples, "
                "specular_strength, shininess)"
            )
        try:
            out[k] = check_field(k, tuple(v) if isinstance(v, list) else v)
        except SceneError as e:
            raise InputError(f"bad {where}: [defaults] {k} = {v!r}: {_expected(e)}") from None
    if out.get("height_scale") is None:
        out.pop("height_scale", None)
    return out


def _expected(e: Exception) -> str:
    text = str(e)
    return text[text.index("expected") :] if "expected" in text else text


def _string(data: dict, key: str, where: str) -> str | None:
    v = data.get(key)
    if v is not None and not isinstance(v, str):
        raise InputError(f"bad {where}: {key} = {v!r}: expected a string")
    return v


def material_from_manifest(path: str | Path) -> Material:
    """Load the material a manifest describes (module docstring); paths are relative to it.
    Strict: an unknown key, a value of the wrong type or out of range is an InputError."""
    path = Path(path)
    data = _read_manifest(path)
    where = f"material manifest {path}"
    unknown = set(data) - _MANIFEST_KEYS
    if unknown:
        raise InputError(
            f"bad {where}: unknown key {sorted(unknown)[0]!r} (expected "
            f"{', '.join(sorted(_MANIFEST_KEYS))})"
        )
    if "color" in data and "colour" in data:
        raise InputError(f"bad {where}: both color and colour given (one colour map, please)")
    files: dict[str, Path | None] = {}
    for role in ("color", "normal", "height"):
        key = "colour" if role == "color" and "colour" in data else role
        v = _string(data, key, where)
        files[role] = (path.parent / v) if v else None
    if not any(files.values()):
        raise InputError(f"bad {where}: expected at least one of color, normal, height")
    defaults = manifest_defaults(data.get("defaults", {}), where)
    hs = defaults.get("height_scale", USER_HEIGHT_SCALE)
    conv = _string(data, "normal_convention", where) or "directx"
    if conv not in CONVENTIONS:
        raise InputError(f"bad {where}: normal_convention {conv!r} (expected directx or opengl)")
    invert = data.get("invert_height", False)
    if not isinstance(invert, bool):
        raise InputError(f"bad {where}: invert_height = {invert!r}: expected true or false")
    tiles = data.get("tiles", True)
    if not isinstance(tiles, bool):
        raise InputError(f"bad {where}: tiles = {tiles!r}: expected true or false")
    name = _string(data, "name", where)
    m = material_from_files(
        color=files["color"],
        normal=files["normal"],
        height=files["height"],
        normal_convention=conv,
        invert_height=invert,
        name=name or (path.parent.name if path.name in MANIFEST_NAMES else path.stem),
        height_scale=float(hs),
        description=_string(data, "description", where) or "",
        tiles=tiles,
    )
    m.defaults = defaults
    return m


def material_from_folder(folder: str | Path) -> Material:
    """A folder with a manifest, or with files recognisable by name."""
    folder = Path(folder)
    for name in MANIFEST_NAMES:
        if (folder / name).is_file():
            return material_from_manifest(folder / name)
    from . import library

    ins = library.inspect_folder(folder)
    if ins.is_library:  # maps named as material libraries name them (textures/library.py)
        library.check(ins)
        m = library.base_maps(ins)
        base = material_from_files(
            color=m["color"],
            normal=m["normal"],
            height=m["height"],
            normal_convention=str(m["convention"]),
            name=folder.name,
        )
        return library.with_orm(base, ins)
    found = _guess_files(folder)
    if not found:
        raise InputError(
            f"cannot use material folder {folder}: no material.toml/material.json and no "
            "image named like *color*, *normal* or *height* (PNG, JPEG, TGA, BMP, DDS)"
        )
    return material_from_files(
        color=found.get("color"),
        normal=found.get("normal"),
        height=found.get("height"),
        name=folder.name,
    )


def _search_path() -> list[Path]:
    return [Path(p) for p in os.environ.get(PATH_ENV, "").split(os.pathsep) if p]


def user_materials(extra: list[Path] | None = None) -> dict[str, Path]:
    """Named materials in the folders `extra` and $VKPARALLAX_MATERIAL_PATH (each material
    folder or manifest inside one is a material named after it): name -> folder/manifest."""
    out: dict[str, Path] = {}
    for root in [*(extra or []), *_search_path()]:
        if not root.is_dir():
            continue
        for p in sorted(root.iterdir()):
            if p.is_dir() and (any((p / n).is_file() for n in MANIFEST_NAMES) or _guess_files(p)):
                out.setdefault(p.name, p)
            elif p.is_file() and p.suffix.lower() in (".toml", ".json"):
                out.setdefault(p.stem, p)
    return out


def material_files(name_or_path: str | Path) -> dict[str, Path]:
    """The image files (role -> path) the material `load_material` would load, found without
    decoding anything; {} for a built-in, and for anything that does not resolve (loading
    it then says why). For estimating memory before a job starts."""
    from ..errors import VkParallaxError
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
            return _guess_files(p)
        if p.is_file() and p.suffix.lower() in (".toml", ".json"):
            data = _read_manifest(p)
            roles = {"color": data.get("color", data.get("colour"))}
            roles.update(normal=data.get("normal"), height=data.get("height"))
            return {k: p.parent / v for k, v in roles.items() if isinstance(v, str) and v}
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
