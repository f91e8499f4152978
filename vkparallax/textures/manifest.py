"""Material manifests: `material.toml` / `material.json`, or any `*.toml` / `*.json` named.

::

    name = "old-bricks"                 # default: the folder / file stem
    description = "what it shows"
    color = "bricks_color.png"          # every path is relative to the manifest's folder
    normal = "bricks_normal.png"        # its alpha is the height unless `height` is given
    height = "bricks_height.png"        # optional; alone, the normals are derived from it
    roughness = "bricks_rough.png"      # --shading pbr maps (spec §7.3), each optional
    metallic = "bricks_metal.png"
    ao = "bricks_ao.png"                # (also: occlusion)
    gloss = "bricks_gloss.png"          # roughness = 1 - gloss (instead of roughness)
    orm = "bricks_orm.png"              # packed (also: arm); its channels R, G, B hold
    orm_channels = "orm"                #   o(cclusion) r(oughness) m(etallic) x(unused)
    opacity = "bricks_alpha.png"        # accepted and listed, not used: the renderer has
    emissive = "bricks_emit.png"        #   no transparency or emission term
    normal_convention = "directx"       # or "opengl" (G flipped on load)
    invert_height = false               # true: the height file is a depth map (1 = deepest)
    tiles = true                        # the maps repeat seamlessly (default true)

    [spaces]                            # per map: "srgb" or "linear" (default: color srgb,
    color = "srgb"                      #   every other map linear; a normal map is linear)
    roughness = "linear"

    [defaults]                          # Scene fields (spec §1-3 flag names, '_' for '-')
    height_scale = 0.08
    environment = "sky.hdr"             # a file: relative to the manifest's folder

Strict: an unknown key, a value of the wrong type or out of range, a file that is not there
(every path is checked before anything is decoded) is an InputError naming the manifest
and the key. A path is never resolved from the current directory.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..errors import InputError, SceneError
from ..scene import FIELD_NAMES, file_field

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser, as the tomli package
    import tomli as tomllib

MANIFEST_NAMES = ("material.toml", "material.json")
CONVENTIONS = ("directx", "opengl")
SPACES = ("srgb", "linear")

MAP_KEYS = {
    "color": "color",
    "colour": "color",
    "normal": "normal",
    "height": "height",
    "roughness": "roughness",
    "gloss": "gloss",
    "metallic": "metallic",
    "ao": "occlusion",
    "occlusion": "occlusion",
    "orm": "orm",
    "arm": "orm",
    "opacity": "opacity",
    "emissive": "emissive",
}
"""Manifest key -> the map it names."""
UNUSED_MAPS = ("opacity", "emissive")
"""Maps a manifest may name that the renderer has no term for (listed, not loaded)."""
_OTHER_KEYS = {"name", "description", "normal_convention", "invert_height", "tiles"}
_OTHER_KEYS |= {"defaults", "spaces", "orm_channels"}
KEYS = set(MAP_KEYS) | _OTHER_KEYS
CHANNEL_LETTERS = {"o": "occlusion", "r": "roughness", "m": "metallic", "x": None}


def read_manifest(path: Path) -> dict:
    try:
        text = path.read_bytes()
    except OSError as e:
        raise InputError(f"cannot read material manifest {path}: {e.strerror or e}") from None
    try:
        if path.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            data = tomllib.loads(text.decode("utf-8"))
    except (ValueError, UnicodeDecodeError, RecursionError) as e:
        kind = "JSON" if path.suffix.lower() == ".json" else "TOML"
        raise InputError(f"cannot read material manifest {path}: not valid {kind} ({e})") from None
    if not isinstance(data, dict):
        raise InputError(f"cannot read material manifest {path}: expected a table of keys")
    return data


def string(data: dict, key: str, where: str) -> str | None:
    v = data.get(key)
    if v is not None and not isinstance(v, str):
        raise InputError(f"bad {where}: {key} = {v!r}: expected a string")
    return v


def flag(data: dict, key: str, where: str, default: bool) -> bool:
    v = data.get(key, default)
    if not isinstance(v, bool):
        raise InputError(f"bad {where}: {key} = {v!r}: expected true or false")
    return v


def map_files(path: Path, data: dict, where: str) -> dict[str, Path]:
    """Map -> file of a manifest's map keys, each relative to its folder, each checked to
    be a file now (nothing is decoded)."""
    unknown = set(data) - KEYS
    if unknown:
        raise InputError(
            f"bad {where}: unknown key {sorted(unknown)[0]!r} (expected {', '.join(sorted(KEYS))})"
        )
    files: dict[str, Path] = {}
    given: dict[str, str] = {}
    for key, role in MAP_KEYS.items():
        v = string(data, key, where)
        if not v:
            continue
        if role in given:
            raise InputError(
                f"bad {where}: both {given[role]} and {key} given (they name one map: one, please)"
            )
        given[role] = key
        p = path.parent / v  # (an absolute v stays absolute)
        if not p.is_file():
            what = (
                "a folder" if p.is_dir() else "not a regular file" if p.exists() else "no such file"
            )
            raise InputError(f"bad {where}: {key} = {v!r}: {what} ({p})")
        files[role] = p
    if "gloss" in files and "roughness" in files:
        raise InputError(f"bad {where}: both roughness and gloss given (one roughness map)")
    if not ({"color", "normal", "height"} & set(files)):
        raise InputError(f"bad {where}: expected at least one of color, normal, height")
    return files


def spaces(data: dict, where: str) -> dict[str, str]:
    """Map -> "srgb" / "linear" from the [spaces] table, the defaults filled in."""
    t = data.get("spaces", {})
    if not isinstance(t, dict):
        raise InputError(f"bad {where}: [spaces] must be a table")
    out = {role: "linear" for role in set(MAP_KEYS.values())}
    out["color"] = "srgb"
    for k, v in t.items():
        role = MAP_KEYS.get(k)
        if role is None:
            raise InputError(
                f"bad {where}: [spaces] {k}: not a map (expected {', '.join(sorted(MAP_KEYS))})"
            )
        if v not in SPACES:
            raise InputError(f"bad {where}: [spaces] {k} = {v!r}: expected srgb or linear")
        if role == "normal" and v != "linear":
            raise InputError(f"bad {where}: [spaces] normal = {v!r}: a normal map is linear data")
        out[role] = v
    return out


def orm_channels(data: dict, where: str) -> tuple[str | None, str | None, str | None]:
    """What R, G, B of the packed map hold (orm_channels; default "orm")."""
    v = string(data, "orm_channels", where) or "orm"
    letters = v.lower()
    if len(letters) != 3 or any(c not in CHANNEL_LETTERS for c in letters):
        raise InputError(
            f"bad {where}: orm_channels = {v!r}: expected three letters of o (occlusion), "
            "r (roughness), m (metallic), x (unused), e.g. orm or xrm"
        )
    maps = [CHANNEL_LETTERS[c] for c in letters]
    named = [m for m in maps if m]
    if len(set(named)) != len(named):
        raise InputError(f"bad {where}: orm_channels = {v!r}: a map named twice")
    return maps[0], maps[1], maps[2]


def manifest_defaults(defaults: object, where: str, folder: Path | None = None) -> dict:
    """A manifest's [defaults] table, each value checked by the Scene's own rule (lists
    become vectors); a file value (the environment) resolved from the manifest's `folder`
    and checked to exist; InputError naming the manifest and the key otherwise."""

    if not isinstance(defaults, dict):
        raise InputError(f"bad {where}: [defaults] must be a table")
    allowed = set(FIELD_NAMES) - {"width", "height"}
    out = {}
    for k, v in defaults.items():
        if k not in allowed:
            raise InputError(
                f"bad {where}: unknown default {k!r} (expected Scene fields such "
                "as height_scale, tiling, min_samples, max_samples, "
                "specular_strength, shininess)"
            )
        if k == "environment" and isinstance(v, str) and v.lower().endswith((".hdr", ".exr")):
            p = Path(v) if folder is None else folder / v  # never the current directory
            if not p.is_file():
                raise InputError(f"bad {where}: [defaults] environment = {v!r}: no such file ({p})")
            v = str(p)
        try:
            out.update(file_field(k, tuple(v) if isinstance(v, list) else v))
        except SceneError as e:
            raise InputError(f"bad {where}: [defaults] {k} = {v!r}: {_expected(e)}") from None
    if out.get("height_scale") is None:
        out.pop("height_scale", None)
    return out


def _expected(e: Exception) -> str:
    text = str(e)
    return text[text.index("expected") :] if "expected" in text else text
