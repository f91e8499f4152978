"""The scene of spec §1-3 as one frozen dataclass that validates itself, and the one merge
of values every command uses: a value the user gave > the material's default > the spec's default.

A Scene can only exist with valid values: `Scene(...)` and `scene.replace(...)` raise
`SceneError` (one line naming the field and what it accepts) for anything out of range, of
the wrong type or not finite, exactly the checks the command line applies."""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from .errors import SceneError
from .shapes import CLOSED, SHAPES, preview_camera, shape_problem

Vec3 = tuple[float, float, float]

MODES = {0: (False, False), 1: (False, True), 2: (True, False), 3: (True, True)}
"""mode -> (bump, parallax), the seed's table."""

METHODS = ("pom", "offset", "steep", "relief", "secant", "cone", "exact")
"""Marching methods the Vulkan shader implements (docs/methods.md); `pom` is the spec's default."""

SPECULAR_MODELS = ("blinn", "phong")
SHADING_NORMALS = ("bumped", "surface")
SHADOWS = ("off", "hard", "soft")
SAMPLES_FROM = ("angle", "footprint")
SHADINGS = ("lab", "pbr")
TONEMAPS = ("none", "aces", "neutral")
ENV_OCCLUSIONS = ("on", "off")
"""pbr: whether the height field occludes the environment (docs/pbr.md)."""
ENVIRONMENTS = ("studio", "sky", "uniform", "none")
"""Built-in environments of `--environment` (or a .hdr/.exr file; `none`: no environment light)."""
SUNS = ("off", "auto")
"""`--sun`: auto makes the environment's dominant light the directional light (sun.py)."""

MAX_SIZE = 16384
"""Largest image side (the Vulkan limit of most devices; a device may allow less)."""
HEIGHT_SCALE_MAX = 10.0
TILING_MAX = 1e4
SAMPLES_MAX = 4096
VEC_MAX = 1e6
"""Largest coordinate of a vector field (eye, target, light): the GPU takes float32, and a
finite float64 such as 3e38 would be infinite there (found by tests/test_fuzz_scene.py)."""
MIN_LENGTH = 1e-6
"""Shortest eye-to-target distance and light vector: shorter ones have no direction the
camera or float32 can use (eye 3e-268 from the target was a Scene the camera refused)."""


@dataclass(frozen=True)
class Scene:
    """Everything that decides a frame except the textures. Defaults are those of spec §1-3.

    height_scale None means the material's (`resolve` fills it in)."""

    width: int = 800
    height: int = 600
    eye: Vec3 = (0.0, 1.2, 2.2)
    target: Vec3 = (0.0, 0.0, 0.0)
    fov: float = 45.0
    light: Vec3 = (0.5, 1.0, 0.7)
    background: Vec3 = (0.0, 0.0, 0.0)
    mode: int = 3
    method: str = "pom"
    min_samples: int = 8
    max_samples: int = 32
    step_size: float | None = None
    height_scale: float | None = None
    tiling: float = 1.0
    specular: bool = True
    specular_model: str = "blinn"
    specular_strength: float = 0.5
    shininess: float = 60.0
    ambient: float = 0.3
    diffuse: float = 0.7
    shading_normal: str = "bumped"
    shadows: str = "off"
    shadow_softening: float = 4.0
    refine_steps: int = 5
    lod_threshold: float = 8.0
    samples_from: str = "angle"
    silhouette: bool = False
    shape: str = "quad"
    shading: str = "lab"
    light_intensity: float = math.pi
    roughness: float | None = None
    metallic: float | None = None
    environment: str = "studio"
    environment_rotation: float = 0.0
    environment_intensity: float = 1.0
    exposure: float = 0.0
    tonemap: str = "none"
    background_environment: bool = False
    environment_occlusion: str = "on"
    sun: str = "off"
    transparent: bool = False
    light_color: Vec3 = (1.0, 1.0, 1.0)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = check_field(f.name, getattr(self, f.name))
            object.__setattr__(self, f.name, v)
        if self.min_samples > self.max_samples:
            raise SceneError(
                f"bad value min_samples {self.min_samples} > max_samples {self.max_samples} "
                "(--min-samples, --max-samples): expected min-samples <= max-samples"
            )
        if math.dist(self.eye, self.target) < MIN_LENGTH:
            raise SceneError(
                f"bad value eye {self.eye} equals target (--eye, --target): expected distinct "
                f"points (at least {MIN_LENGTH:g} apart)"
            )
        if math.hypot(*self.light) < MIN_LENGTH:
            raise SceneError(
                f"bad value light {self.light} (--light): expected a non-zero vector (of length "
                f"at least {MIN_LENGTH:g})"
            )
        problem = shape_problem(
            self.shape,
            tiling=self.tiling,
            silhouette=self.silhouette,
            height_scale=self.height_scale,
        )
        if problem:
            raise SceneError(problem)

    @property
    def bump(self) -> bool:
        return MODES[self.mode][0]

    @property
    def parallax(self) -> bool:
        return MODES[self.mode][1]

    def replace(self, **changes: object) -> Scene:
        """A copy with some fields changed (validated like any Scene)."""
        unknown = set(changes) - FIELD_NAMES
        if unknown:
            raise SceneError(f"unknown scene field {sorted(unknown)[0]!r}")
        return dataclasses.replace(self, **changes)


FIELD_NAMES = frozenset(f.name for f in dataclasses.fields(Scene))
DEFAULTS: dict[str, Any] = {f.name: f.default for f in dataclasses.fields(Scene)}
"""The spec's default of every field."""


# -- validation: one rule per field -----------------------------------------------------------
def _flag(name: str) -> str:
    special = {"width": "--size", "height": "--size", "background_environment": "--background"}
    special["transparent"] = "--background"
    return special.get(name, "--" + name.replace("_", "-"))


def _bad(name: str, value: object, expected: str) -> SceneError:
    return SceneError(f"bad value {name} {value!r} ({_flag(name)}): expected {expected}")


def _real(v: object) -> bool:
    """A number: int, float, or a numpy scalar (np.float32(1.0), np.int64(3): numpy
    registers them as numbers.Real); never a bool (np.bool_ is no number to numpy either)."""
    return isinstance(v, numbers.Real) and not isinstance(v, bool)


def _plain(v: object) -> object:
    """A number as a Python int or float (a numpy scalar compared with a limit would be
    compared in its own precision: float16 overflows on 1e6); anything else as it is."""
    if not _real(v) or type(v) in (int, float):
        return v
    return int(v) if isinstance(v, numbers.Integral) else float(v)


def _finite(v: int | float) -> bool:
    """math.isfinite that says False (not OverflowError) for an int too big for a float."""
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def _int(lo: int, hi: int) -> Callable[[str, object], int]:
    def check(name: str, v: object) -> int:
        given, v = v, _plain(v)
        if not _real(v) or v != v or v % 1 != 0 or not _finite(v):
            raise _bad(name, given, f"an integer {lo}..{hi}")
        if not lo <= v <= hi:
            raise _bad(name, v, f"an integer {lo}..{hi}")
        return int(v)

    return check


def _float(
    lo: float, hi: float, expected: str, *, open_lo: bool = False, open_hi: bool = False
) -> Callable:
    def check(name: str, v: object) -> float:
        given, v = v, _plain(v)
        if not _real(v) or not _finite(v):
            raise _bad(name, given, expected)
        if v < lo or v > hi or (open_lo and v == lo) or (open_hi and v == hi):
            raise _bad(name, v, expected)
        return float(v)

    return check


def _vec3(name: str, v: object) -> Vec3:
    expected = f"three finite numbers X,Y,Z within +-{_n(VEC_MAX)}"
    if not isinstance(v, Iterable):
        raise _bad(name, v, expected)
    try:
        items = tuple(_plain(c) for c in v)
    except TypeError:
        raise _bad(name, v, expected) from None
    ok = len(items) == 3 and all(_real(c) and _finite(c) and abs(c) <= VEC_MAX for c in items)
    if not ok:
        raise _bad(name, v, expected)
    x, y, z = items
    return float(x), float(y), float(z)


def _nonnegative3(name: str, v: object) -> Vec3:
    c = _vec3(name, v)
    if min(c) < 0:
        raise _bad(name, v, "R,G,B factors >= 0")
    return c


def _colour(name: str, v: object) -> Vec3:
    c = _vec3(name, v)
    if min(c) < 0 or max(c) > 1:
        raise _bad(name, v, "R,G,B components in 0..1")
    return c


def _choice(options: tuple[str, ...], files: tuple[str, ...] = ()) -> Callable[[str, object], str]:
    """One of `options`, or (when `files` lists extensions) a file name ending in one."""

    def check(name: str, v: object) -> str:
        if not isinstance(v, str) or not (v in options or (files and v.lower().endswith(files))):
            also = f" or a {' / '.join(files)} file" if files else ""
            raise _bad(name, v, "one of " + ", ".join(options) + also)
        return v

    return check


def _bool(name: str, v: object) -> bool:
    if not isinstance(v, bool):
        raise _bad(name, v, "true or false")
    return v


def _mode(name: str, v: object) -> int:
    if not _real(v) or not isinstance(v, numbers.Integral) or v not in MODES:
        raise _bad(name, v, "0, 1, 2 or 3")
    return int(v)


def _optional(check: Callable) -> Callable:
    def inner(name: str, v: object) -> object:
        return None if v is None else check(name, v)

    return inner


def _n(v: float) -> str:
    """A limit as a user types it: 10000, 1000000, 0.5 (not 1e+06)."""
    return str(int(v)) if float(v).is_integer() else format(v, "g")


def _upto(hi: float) -> str:
    """The expectation of a rule 0..hi, naming both limits."""
    return f"a number between 0 and {_n(hi)}"


RULES: dict[str, Callable[[str, object], object]] = {
    "width": _int(1, MAX_SIZE),
    "height": _int(1, MAX_SIZE),
    "eye": _vec3,
    "target": _vec3,
    "fov": _float(0.0, 180.0, "an angle strictly between 0 and 180", open_lo=True, open_hi=True),
    "light": _vec3,
    "background": _colour,
    "mode": _mode,
    "method": _choice(METHODS),
    "min_samples": _int(1, SAMPLES_MAX),
    "max_samples": _int(1, SAMPLES_MAX),
    "step_size": _optional(_float(1 / SAMPLES_MAX, 1.0, "a step between 1/4096 and 1")),
    "height_scale": _optional(
        _float(0.0, HEIGHT_SCALE_MAX, f"a number between 0 and {HEIGHT_SCALE_MAX:g}")
    ),
    "tiling": _float(0.0, TILING_MAX, f"a number > 0 and <= {_n(TILING_MAX)}", open_lo=True),
    "specular": _bool,
    "specular_model": _choice(SPECULAR_MODELS),
    "specular_strength": _float(0.0, 1e4, _upto(1e4)),
    "shininess": _float(0.0, 1e4, _upto(1e4)),
    "ambient": _float(0.0, 1e4, _upto(1e4)),
    "diffuse": _float(0.0, 1e4, _upto(1e4)),
    "shading_normal": _choice(SHADING_NORMALS),
    "shadows": _choice(SHADOWS),
    "shadow_softening": _float(0.0, 1e4, _upto(1e4)),
    "refine_steps": _int(0, 64),
    "lod_threshold": _float(-1e4, 1e4, "a number between -10000 and 10000"),
    "samples_from": _choice(SAMPLES_FROM),
    "silhouette": _bool,
    "shape": _choice(SHAPES),
    "shading": _choice(SHADINGS),
    "light_intensity": _float(0.0, 1e6, _upto(1e6)),
    "roughness": _optional(_float(0.0, 1.0, "a number between 0 and 1")),
    "metallic": _optional(_float(0.0, 1.0, "a number between 0 and 1")),
    "environment": _choice(ENVIRONMENTS, (".hdr", ".exr")),  # a file: read when rendering
    "environment_rotation": _float(-1e6, 1e6, "an angle in degrees between -1000000 and 1000000"),
    "environment_intensity": _float(0.0, 1e6, _upto(1e6)),
    "exposure": _float(-64.0, 64.0, "a finite number of stops between -64 and 64"),
    "tonemap": _choice(TONEMAPS),
    "background_environment": _bool,
    "environment_occlusion": _choice(ENV_OCCLUSIONS),
    "sun": _choice(SUNS),
    "transparent": _bool,
    "light_color": _nonnegative3,
}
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
    rule = RULES.get(name)
    if rule is None:
        raise SceneError(f"unknown scene field {name!r}")
    return rule(name, value)


BACKGROUND_WORDS = {"environment": "background_environment", "none": "transparent"}
"""`--background environment|none`: the Scene field each word sets (True)."""
_BACKGROUNDS = ("background", *BACKGROUND_WORDS.values())


def file_field(name: str, value: object) -> dict[str, object]:
    """One field as a file gives it (a keyframe, a manifest's [defaults]), checked: its
    normalised value, or for `background = "environment"|"none"` the field that word of
    --background sets, as on the command line; SceneError naming it otherwise."""
    if name == "background" and isinstance(value, str):
        if value.strip() not in BACKGROUND_WORDS:
            raise _bad(name, value, "three numbers R,G,B (a list), environment or none")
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
        values.setdefault("shading", "pbr")  # a PBR material under a given environment
        if given.get("shading", values["shading"]) == "pbr":  # (spec §7.1; given flags win)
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
    if name == "background_environment":  # `--background environment` (spec §7)
        return ["--background", "environment"] if value else []
    if name == "transparent":  # `--background none`: alpha 0 where rays miss
        return ["--background", "none"] if value else []
    flag = _flag(name)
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
