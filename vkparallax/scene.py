"""The scene of spec §1-3 and the one merge of values every command uses: a value the user
gave > the material's default > the spec's default.

The Scene itself, each of its fields declared once with its rule, group, flag and the
render stages it affects, is scene_fields.py's (docs/scene.md: how to add a field); this
module is where every caller finds it, its rules (`check_field`, `RULES`), the merge
(`resolve`) and the way back to flags (`command_flags`). A Scene can only exist with valid
values: `Scene(...)` and `scene.replace(...)` raise `SceneError` (one line naming the field
and what it accepts) for anything out of range, of the wrong type or not finite, exactly
the checks the command line applies."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Protocol

from .errors import SceneError
from .scene_fields import (
    BACKGROUND_WORDS,
    DEFAULTS,
    FIELD_NAMES,
    SCHEMA,
    Scene,
    fields_affecting,
    stage_key,
)
from .scene_rules import (
    ENV_OCCLUSIONS,
    ENVIRONMENTS,
    HEIGHT_SCALE_MAX,
    MAX_SIZE,
    METHODS,
    MIN_LENGTH,
    MODES,
    SAMPLES_FROM,
    SAMPLES_MAX,
    SHADING_NORMALS,
    SHADINGS,
    SHADOWS,
    SPECULAR_MODELS,
    SUNS,
    TILING_MAX,
    TONEMAPS,
    VEC_MAX,
    Vec3,
)
from .shading_model import PBR, named
from .shapes import CLOSED, preview_camera

__all__ = [
    "BACKGROUND_WORDS", "DEFAULTS", "ENVIRONMENTS", "ENV_OCCLUSIONS", "FIELD_NAMES", "FILE_FIELDS",
    "HEIGHT_SCALE_MAX", "MAX_SIZE",
    "METHODS", "MIN_LENGTH", "MODES", "RULES", "SAMPLES_FROM", "SAMPLES_MAX", "SHADINGS",
    "SHADING_NORMALS", "SHADOWS", "SPECULAR_MODELS", "SUNS", "TILING_MAX", "TONEMAPS", "VEC_MAX",
    "MaterialDefaults", "Scene", "Vec3", "check_field", "command_flags", "field_flags",
    "fields_affecting", "file_field", "files_from", "height_scale_of", "material_defaults",
    "names_file", "resolve", "stage_key", "with_shape",
]  # fmt: skip

RULES: dict[str, Callable[[str, object], object]] = SCHEMA.rules()
"""Field -> check(name, value) returning the normalised value or raising SceneError."""


FILE_FIELDS = ("environment",)
"""Scene fields whose value may name a file (else a built-in name)."""


def names_file(name: str, value: object) -> bool:
    """True when `value` of field `name` is a file name, not a built-in (`studio`)."""
    return name == "environment" and isinstance(value, str) and value not in ENVIRONMENTS


def files_from(values: Mapping[str, object], base: Path) -> dict[str, object]:
    """`values` with every relative file name (FILE_FIELDS) read from the folder `base`, made
    absolute: a jobs or keyframe file names its files from its own folder, never from the
    working directory."""
    out = dict(values)
    for name in FILE_FIELDS:
        v = out.get(name)
        if names_file(name, v):
            p = Path(str(v))
            out[name] = str((p if p.is_absolute() else base / p).resolve())
    return out


def check_field(name: str, value: object) -> object:
    """The normalised value of one Scene field, or SceneError naming it (the rule every
    command and the API share: also used for flags that feed a Material, e.g. bake's
    --height-scale)."""
    return SCHEMA.check(name, value)


_BACKGROUNDS = ("background", *BACKGROUND_WORDS.values())


def file_field(name: str, value: object) -> dict[str, object]:
    """One field as a file gives it (a keyframe, a manifest's [defaults]), checked: its
    normalised value, or for `background = "environment"|"none"` the field that word of
    --background sets, as on the command line; SceneError naming it otherwise."""
    if name == "background" and isinstance(value, str):
        if value.strip() not in BACKGROUND_WORDS:
            raise SCHEMA.bad(name, value, "three numbers R,G,B (a list), environment or none")
        return {BACKGROUND_WORDS[value.strip()]: True}
    return {name: check_field(name, value)}


# -- the merge -----------------------------------------------------------------------------------
class MaterialDefaults(Protocol):
    """What the merge reads of a material (a textures.Material; declared here because the
    scene sits below the textures): its depth scale and its manifest's scene defaults."""

    @property
    def height_scale(self) -> float: ...

    @property
    def defaults(self) -> Mapping[str, object]: ...


def material_defaults(material: object | None) -> dict[str, object]:
    """The scene fields a material supplies when the user gives none: its manifest's
    [defaults] and, for a material that does not tile (`tiles` False: user files, a manifest
    saying `tiles = false`), silhouette on -- so that the quad's edge shows the background
    instead of the opposite edge wrapped round (spec §4)."""
    values: dict[str, object] = {}
    if material is None:
        return values
    if not getattr(material, "tiles", True):
        values["silhouette"] = True
    values.update(getattr(material, "defaults", {}) or {})
    return values


def resolve(given: Mapping[str, object], material: MaterialDefaults | None = None) -> Scene:
    """The scene a command renders: each field is the value the user gave, else the
    material's default (`material_defaults`: its manifest's [defaults], silhouette for a
    material that does not tile, and its height scale), else the spec's.

    A given value always wins, even when it equals a default; a material's default is not
    "given" (a check that refuses a given flag does not see it: only `given` holds those).
    `material` is a textures.Material or anything with `defaults` (dict) and
    `height_scale`.

    A closed shape (spec §6) is seen by its preview camera: eye, target and fov that were
    not given are the preview's (not the material's, which frame the quad), and a material's
    silhouette, meaningless there, is dropped (a given one is an error)."""
    values: dict[str, Any] = material_defaults(material)  # checked by Scene itself
    given = {k: v for k, v in given.items() if v is not None}
    env = given.get("environment", values.get("environment", "none"))  # (given, or the manifest's)
    if getattr(material, "pbr_default", False) and env != "none":
        values.setdefault("shading", PBR.name)  # a PBR material under a given environment
        if named(given.get("shading", values["shading"])) is PBR:  # (spec §7.1; given win)
            values.setdefault("tonemap", "neutral")
    shape = given.get("shape", values.get("shape", "quad"))
    if shape in CLOSED:  # (what only the quad takes: dropped unless given)
        values.pop("silhouette", None)
        values.update(preview_camera(shape))
    if any(k in given for k in _BACKGROUNDS):  # a given --background replaces the material's
        for k in _BACKGROUNDS:
            values.pop(k, None)
    values.update(given)
    _light_defaults(values)
    unknown = set(values) - FIELD_NAMES
    if unknown:
        raise SceneError(f"unknown scene field {sorted(unknown)[0]!r}")
    if values.get("height_scale") is None and material is not None:
        values["height_scale"] = material.height_scale
    return Scene(**values)


def _light_defaults(values: dict[str, Any]) -> None:
    """Spec §7.4: under a file environment the directional light is off unless the user (or
    the material's manifest) gives --light or --light-intensity. (`--sun auto` sets the
    light itself when rendering: environment/sun.py.)"""
    env = values.get("environment", DEFAULTS["environment"])
    if isinstance(env, str) and env not in ENVIRONMENTS:
        if "light" not in values and "light_intensity" not in values:
            values["light_intensity"] = 0.0


def with_shape(scene: Scene, shape: str) -> Scene:
    """`scene` on another shape, seen by that shape's camera: a closed shape's preview
    camera, the quad's spec §1 camera (for a scene whose camera nobody gave)."""
    if shape in CLOSED:
        return scene.replace(shape=shape, silhouette=False, **preview_camera(shape))
    cam = {k: DEFAULTS[k] for k in ("eye", "target", "fov")}
    return scene.replace(shape=shape, **cam)


def height_scale_of(scene: Scene, material: MaterialDefaults) -> float:
    """The depth scale a render uses: the scene's, or the material's when it has none."""
    hs = scene.height_scale
    return float(material.height_scale if hs is None else hs)


# -- back to flags --------------------------------------------------------------------------------
def _text(v: object) -> str:
    if isinstance(v, float):
        short = format(v, "g")
        return short if float(short) == v else repr(v)
    return str(v)


def field_flags(name: str, value: object) -> list[str]:
    """One Scene field as the flag(s) a user would type (`--eye 0,1.2,2.2`, `--no-specular`)."""
    words = {field: word for word, field in BACKGROUND_WORDS.items()}
    if name in words:  # `--background environment` (spec §7), `--background none`
        return [SCHEMA.flag_of(name), words[name]] if value else []
    flag = SCHEMA.flag_of(name)
    if isinstance(value, bool):
        return [flag if value else "--no-" + flag[2:]]
    if isinstance(value, tuple):
        return [flag, ",".join(_text(c) for c in value)]
    return [flag, _text(value)]


def command_flags(scene: Scene, base: Scene | None = None) -> list[str]:
    """The command-line flags that turn `base` (default: the spec's scene) into `scene`, as a
    user would type them (`vkparallax render` accepts every one of them)."""
    base = base or Scene()
    out: list[str] = []
    if (scene.width, scene.height) != (base.width, base.height):
        out += ["--size", f"{scene.width}x{scene.height}"]
    for name in DEFAULTS:
        v = getattr(scene, name)
        if name in ("width", "height") or v is None or v == getattr(base, name):
            continue
        out += field_flags(name, v)
    return out
