"""The Scene: every field declared once, here (docs/scene.md: how to add one).

Each field is `name: type = declare(default, rule, group, affects, flag)`: its type and
default (spec §1-3, §6-7), the rule that checks a value (scene_rules.py), its group (the
concern it belongs to: scene_schema.GROUPS), the render stages whose result depends on it
(scene_schema.STAGES) and its command-line flag with its --help text. `SCHEMA` derives the
rest: names, defaults, RULES, the flags (flags.SCENE_FLAGS), the group views, the
stages' inputs (`fields_affecting`). A Scene can only exist with valid values: `Scene(...)`
and `scene.replace(...)` raise SceneError (one line naming the field, its flag and what it
accepts) for anything out of range, of the wrong type or not finite."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, cast

from . import argtypes as a
from . import scene_rules as r
from .errors import SceneError
from .scene_rules import MODES, Vec3
from .scene_schema import Flag, GroupView, Schema, declare
from .shading_model import ShadingModel, model_of
from .shapes import SHAPES, shape_problem

_CAM, _MAT, _SHADE, _MARCH, _SHADOW, _PBR = (
    "scene (spec §1)",
    "material and textures",
    "modes and shading (spec §2)",
    "marching (spec §3)",
    "self-shadowing",
    "physically based shading (spec §7, docs/pbr.md)",
)
"""The --help sections of the scene flags."""


def _size(v: Any) -> dict[str, object]:
    w, h = v
    return {"width": w, "height": h}


BACKGROUND_WORDS = {"environment": "background_environment", "none": "transparent"}
"""`--background environment|none`: the Scene field each word sets (True)."""


def _background(v: object) -> dict[str, object]:
    if isinstance(v, str) and v in BACKGROUND_WORDS:
        return {BACKGROUND_WORDS[v]: True}
    return {"background": v}


@dataclass(frozen=True)
class Scene:
    """Everything that decides a frame except the textures. Defaults are those of spec §1-3.

    height_scale None means the material's (`resolve` fills it in)."""

    width: int = declare(
        800,
        r.integer(1, r.MAX_SIZE),
        "film",
        ("params", "frame", "backdrop"),
        Flag(
            "image size in pixels", _CAM, 10, a.size, "WxH",
            name="size", default_text="{width}x{height}", sets=_size,
        ),
    )  # fmt: skip
    height: int = declare(
        600, r.integer(1, r.MAX_SIZE), "film", ("params", "frame", "backdrop"), flag_name="--size"
    )
    eye: Vec3 = declare(
        (0.0, 1.2, 2.2),
        r.vec3,
        "camera",
        ("params", "segments", "lists", "backdrop"),
        Flag("camera position", _CAM, 30, a.vec3, "X,Y,Z"),
    )
    target: Vec3 = declare(
        (0.0, 0.0, 0.0),
        r.vec3,
        "camera",
        ("params", "segments", "lists", "backdrop"),
        Flag("point the camera looks at", _CAM, 40, a.vec3, "X,Y,Z"),
    )
    fov: float = declare(
        45.0,
        r.number(0.0, 180.0, "an angle strictly between 0 and 180", open_lo=True, open_hi=True),
        "camera",
        ("params", "segments", "lists", "backdrop"),
        Flag("vertical field of view in degrees", _CAM, 50, a.finite_float, "DEG"),
    )
    light: Vec3 = declare(
        (0.5, 1.0, 0.7),
        r.vec3,
        "lighting",
        ("params",),
        Flag("world direction from the surface toward the light", _CAM, 60, a.vec3, "X,Y,Z"),
    )
    background: Vec3 = declare(
        (0.0, 0.0, 0.0),
        r.colour,
        "film",
        ("params", "frame", "fill"),
        Flag(
            "colour of pixels that miss the quad (0..1, 0..255 or #RRGGBB), or `environment`: "
            "with --shading pbr, the environment seen along each ray, or `none`: transparent "
            "(alpha 0 in PNG and EXR outputs, for compositing)",
            _CAM, 70, a.background, "R,G,B", sets=_background,
        ),
    )  # fmt: skip
    mode: int = declare(
        3,
        r.mode,
        "surface",
        ("pipeline", "params"),
        Flag(
            "0 flat, 1 parallax only, 2 bump only, 3 bump + parallax",
            _SHADE, 100, a.integer, choices=(0, 1, 2, 3),
        ),
    )  # fmt: skip
    method: str = declare(
        "pom",
        r.choice(r.METHODS),
        "march",
        ("pipeline",),
        Flag(
            "marching method (docs/methods.md): pom (the spec's default), offset (one tap, "
            "offset limiting), steep (layers, no refinement), relief (layers + binary "
            "refinement), secant (layers + secant refinement), cone (cone stepping, never "
            "skips a hit), exact (max-mip traversal: the exact hit of spec §1)",
            _MARCH, 180, choices=r.METHODS,
        ),
    )  # fmt: skip
    min_samples: int = declare(
        8,
        r.integer(1, r.SAMPLES_MAX),
        "march",
        ("params",),
        Flag("samples when looking straight down", _MARCH, 190, a.integer, "N"),
    )
    max_samples: int = declare(
        32,
        r.integer(1, r.SAMPLES_MAX),
        "march",
        ("params",),
        Flag("samples at grazing angles", _MARCH, 200, a.integer, "N"),
    )
    step_size: float | None = declare(
        None,
        r.optional(r.number(1 / r.SAMPLES_MAX, 1.0, "a step between 1/4096 and 1")),
        "march",
        ("pipeline", "params"),
        Flag(
            "fixed step (n = ceil(1/S)) instead of the view-angle sample count",
            _MARCH, 210, a.finite_float, "S",
        ),
    )  # fmt: skip
    height_scale: float | None = declare(
        None,
        r.optional(
            r.number(0.0, r.HEIGHT_SCALE_MAX, f"a number between 0 and {r.HEIGHT_SCALE_MAX:g}")
        ),
        "surface",
        ("params",),
        Flag(
            "depth of height 0 below the polygon, in UV units",
            _MAT, 80, a.finite_float, "F",
            default_text="the material's, {user_height_scale} for user files",
        ),
    )  # fmt: skip
    tiling: float = declare(
        1.0,
        r.number(0.0, r.TILING_MAX, f"a number > 0 and <= {r.n(r.TILING_MAX)}", open_lo=True),
        "surface",
        ("params", "segments", "lists"),
        Flag("texture repeats across the quad", _MAT, 90, a.finite_float, "F"),
    )
    specular: bool = declare(
        True,
        r.boolean,
        "lab",
        ("pipeline", "params"),
        Flag("the specular term", _SHADE, 120, boolean=True),
    )
    specular_model: str = declare(
        "blinn",
        r.choice(r.SPECULAR_MODELS),
        "lab",
        ("pipeline", "params"),
        Flag("Blinn-Phong (N.H) or Phong (R.E)", _SHADE, 130, choices=r.SPECULAR_MODELS),
    )
    specular_strength: float = declare(
        0.5,
        r.upto(1e4),
        "lab",
        ("params",),
        Flag("specular weight ks", _SHADE, 140, a.finite_float, "KS"),
    )
    shininess: float = declare(
        60.0,
        r.upto(1e4),
        "lab",
        ("params",),
        Flag("specular exponent", _SHADE, 150, a.finite_float, "P"),
    )
    ambient: float = declare(
        0.3,
        r.upto(1e4),
        "lab",
        ("params",),
        Flag("ambient weight", _SHADE, 160, a.finite_float, "W"),
    )
    diffuse: float = declare(
        0.7,
        r.upto(1e4),
        "lab",
        ("params",),
        Flag("diffuse weight", _SHADE, 170, a.finite_float, "W"),
    )
    shading_normal: str = declare(
        "bumped",
        r.choice(r.SHADING_NORMALS),
        "surface",
        ("pipeline", "params"),
        Flag(
            "shade with the bumped normal or the surface normal (0,0,1)",
            _SHADE, 110, choices=r.SHADING_NORMALS,
        ),
    )  # fmt: skip
    shadows: str = declare(
        "off",
        r.choice(r.SHADOWS),
        "march",
        ("pipeline", "params"),
        Flag(
            "march from the hit toward the light: hard (binary) or soft (Tatarchuk's "
            "penumbra); shadows darken diffuse and specular only",
            _SHADOW, 260, choices=r.SHADOWS,
        ),
    )  # fmt: skip
    shadow_softening: float = declare(
        4.0,
        r.upto(1e4),
        "march",
        ("params",),
        Flag(
            "soft shadows: how fast an occluder darkens (larger is harder)",
            _SHADOW, 270, a.finite_float, "F",
        ),
    )  # fmt: skip
    refine_steps: int = declare(
        5,
        r.integer(0, 64),
        "march",
        ("params",),
        Flag(
            "relief: binary refinement steps; secant: at most N secant steps (early exit)",
            _MARCH, 220, a.integer, "N",
        ),
    )  # fmt: skip
    lod_threshold: float = declare(
        8.0,
        r.number(-1e4, 1e4, "a number between -10000 and 10000"),
        "march",
        ("params", "lists"),
        Flag(
            "height-map mip level past which parallax fades to bump mapping (over the last "
            "level before it, as in Tatarchuk's POM)",
            _MARCH, 240, a.finite_float, "L",
        ),
    )  # fmt: skip
    samples_from: str = declare(
        "angle",
        r.choice(r.SAMPLES_FROM),
        "march",
        ("pipeline", "params"),
        Flag(
            "sample count from the view angle (spec §3) or from the screen-space footprint "
            "(one sample per pixel the ray's path covers, within --min/--max-samples)",
            _MARCH, 230, choices=r.SAMPLES_FROM,
        ),
    )  # fmt: skip
    silhouette: bool = declare(
        False,
        r.boolean,
        "march",
        ("pipeline", "params"),
        Flag(
            "rays that leave the quad's texture before their hit show the background instead "
            "of the opposite edge wrapped round (the quad's edge shows the relief's profile)",
            _MARCH, 250, boolean=True,
            default_text="the material's: on for one that does not tile (user files, a "
            "manifest's tiles = false), else off",
        ),
    )  # fmt: skip
    shape: str = declare(
        "quad",
        r.choice(SHAPES),
        "surface",
        ("pipeline", "params", "frame"),
        Flag(
            "the surface (spec §6): the quad, or a closed shape marched with true displaced "
            "silhouettes and seen by a preview camera unless --eye/--target/--fov is given",
            _CAM, 20, choices=SHAPES,
        ),
    )  # fmt: skip
    shading: str = declare(
        "lab",
        r.choice(r.SHADINGS),
        "pbr",
        ("pipeline", "params"),
        Flag(
            "lab: the ambient/diffuse/specular model of spec §2; pbr: the glTF 2.0 "
            "metallic-roughness BRDF under --light and --environment",
            _PBR, 280, choices=r.SHADINGS,
        ),
    )  # fmt: skip
    light_intensity: float = declare(
        math.pi,
        r.upto(1e6),
        "lighting",
        ("params",),
        Flag(
            "pbr: the directional light's irradiance (pi: a white diffuse surface facing it "
            "reflects radiance 1)",
            _PBR, 290, a.finite_float, "E",
            default_text="pi; 0 under a file --environment unless --light or this is given",
        ),
    )  # fmt: skip
    roughness: float | None = declare(
        None,
        r.optional(r.number(0.0, 1.0, "a number between 0 and 1")),
        "pbr",
        ("params",),
        Flag(
            "pbr: perceptual roughness 0..1 (a factor on the material's roughness map; 0.5 "
            "without one)",
            _PBR, 320, a.finite_float, "F",
        ),
    )  # fmt: skip
    metallic: float | None = declare(
        None,
        r.optional(r.number(0.0, 1.0, "a number between 0 and 1")),
        "pbr",
        ("params",),
        Flag(
            "pbr: metalness 0..1 (a factor on the material's metal map; 0 without one)",
            _PBR, 330, a.finite_float, "F",
        ),
    )  # fmt: skip
    environment: str = declare(
        "studio",
        r.choice(r.ENVIRONMENTS, (".hdr", ".exr")),  # a file: read when rendering
        "lighting",
        ("pipeline", "params", "backdrop"),
        Flag(
            "pbr: image-based light: studio, sky, uniform (radiance 1), none, or an "
            "equirectangular .hdr / .exr file (2:1)",
            _PBR, 340, str, "FILE|NAME",
        ),
    )  # fmt: skip
    environment_rotation: float = declare(
        0.0,
        r.number(-1e6, 1e6, "an angle in degrees between -1000000 and 1000000"),
        "lighting",
        ("params", "backdrop"),
        Flag("pbr: turn the environment about +Y by DEG degrees", _PBR, 350, a.finite_float, "DEG"),
    )
    environment_intensity: float = declare(
        1.0,
        r.upto(1e6),
        "lighting",
        ("params", "backdrop"),
        Flag("pbr: scale the environment's radiance", _PBR, 360, a.finite_float, "F"),
    )
    exposure: float = declare(
        0.0,
        r.number(-64.0, 64.0, "a finite number of stops between -64 and 64"),
        "film",
        ("params", "backdrop"),
        Flag("pbr: scale radiance by 2^EV before tone mapping", _PBR, 370, a.finite_float, "EV"),
    )
    tonemap: str = declare(
        "none",
        r.choice(r.TONEMAPS),
        "film",
        ("pipeline", "params", "backdrop"),
        Flag(
            "pbr: tone curve before sRGB encoding: none (clamp), aces (Narkowicz's fit), "
            "neutral (Khronos PBR Neutral)",
            _PBR, 380, choices=r.TONEMAPS,
        ),
    )  # fmt: skip
    background_environment: bool = declare(
        False, r.boolean, "film", ("params",), flag_name="--background"
    )
    environment_occlusion: str = declare(
        "on",
        r.choice(r.ENV_OCCLUSIONS),
        "pbr",
        ("pipeline", "params"),
        Flag(
            "pbr: the relief's occlusion of the environment (from the height map, in diffuse "
            "and specular): on, or off for the image without it",
            _PBR, 390, choices=r.ENV_OCCLUSIONS,
        ),
    )  # fmt: skip
    sun: str = declare(
        "off",
        r.choice(r.SUNS),
        "lighting",
        ("params",),
        Flag(
            "pbr: auto makes the environment's brightest compact region (its sun) the "
            "shadow-casting directional light and takes it out of the environment light "
            "(docs/pbr.md); off keeps --light",
            _PBR, 300, choices=r.SUNS,
        ),
    )  # fmt: skip
    transparent: bool = declare(
        False, r.boolean, "film", ("params", "frame", "backdrop"), flag_name="--background"
    )
    light_color: Vec3 = declare(
        (1.0, 1.0, 1.0),
        r.nonnegative3,
        "lighting",
        ("params",),
        Flag(
            "pbr: the directional light's colour, a factor per channel on --light-intensity",
            _PBR, 310, a.vec3, "R,G,B",
        ),
    )  # fmt: skip

    def __post_init__(self) -> None:
        for name in SCHEMA.names:
            object.__setattr__(self, name, SCHEMA.check(name, getattr(self, name)))
        if self.min_samples > self.max_samples:
            raise SceneError(
                f"bad value min_samples {self.min_samples} > max_samples {self.max_samples} "
                "(--min-samples, --max-samples): expected min-samples <= max-samples"
            )
        if math.dist(self.eye, self.target) < r.MIN_LENGTH:
            raise SceneError(
                f"bad value eye {self.eye} equals target (--eye, --target): expected distinct "
                f"points (at least {r.MIN_LENGTH:g} apart)"
            )
        if math.hypot(*self.light) < r.MIN_LENGTH:
            raise SceneError(
                f"bad value light {self.light} (--light): expected a non-zero vector (of length "
                f"at least {r.MIN_LENGTH:g})"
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

    @property
    def shading_model(self) -> ShadingModel:
        """The object of `shading` (shading_model.py): ask it, never compare the name."""
        return model_of(self)

    def replace(self, **changes: object) -> Scene:
        """A copy with some fields changed (validated like any Scene)."""
        unknown = set(changes) - FIELD_NAMES
        if unknown:
            raise SceneError(f"unknown scene field {sorted(unknown)[0]!r}")
        # every value is checked by the field's rule in __post_init__
        return dataclasses.replace(self, **cast("dict[str, Any]", changes))

    # -- the grouped read-only views (scene_schema.GROUPS) --------------------------------
    def view(self, group: str) -> GroupView:
        """The fields of `group` as a read-only view: `scene.view("lighting").sun`."""
        return GroupView(self, group, SCHEMA.fields_of(group))

    camera = property(lambda self: self.view("camera"), doc="eye, target, fov")
    surface = property(lambda self: self.view("surface"), doc="shape, tiling, depth, mode")
    march = property(lambda self: self.view("march"), doc="the integrator's fields")
    lab = property(lambda self: self.view("lab"), doc="the lab model's weights")
    pbr = property(lambda self: self.view("pbr"), doc="the pbr model's fields")
    lighting = property(lambda self: self.view("lighting"), doc="light and environment")
    film = property(lambda self: self.view("film"), doc="size, background, exposure, tone")


SCHEMA = Schema(Scene)
"""What the declarations above derive (scene_schema.Schema)."""

FIELD_NAMES = frozenset(SCHEMA.names)
DEFAULTS = dict(SCHEMA.defaults)
"""The spec's default of every field."""


def fields_affecting(stage: str) -> tuple[str, ...]:
    """The Scene fields that render stage `stage` (scene_schema.STAGES: target, pipeline,
    material, environment, lists, background, params) depends on, in field order: a cache
    of that stage is keyed by exactly these (`stage_key`)."""
    return SCHEMA.fields_affecting(stage)


def stage_key(scene: Scene, stage: str) -> tuple[object, ...]:
    """The values of `fields_affecting(stage)` in `scene`: equal keys, equal stage result."""
    return tuple(getattr(scene, n) for n in SCHEMA.fields_affecting(stage))
