"""The scene flags of spec §1-4 as one table, and the argparse pieces that read them: shared by
every subcommand that draws a scene (render, view, bench, animate, batch, serve) and by batch
job files, whose jobs are `render` flags parsed with this same table -- so names, defaults
and checks cannot drift between them. A low module (no import of vkparallax.cli): the CLI's
cli/common re-exports it.

Every scene flag defaults to None ("not given"); `given_scene(args)` collects the values the
user gave and `vkparallax.scene.resolve` merges them over the material's defaults and the spec's,
so a given value wins even when it equals a default. Range checks are the Scene's own."""

from __future__ import annotations

import argparse
import difflib
import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import UsageError
from .output import file_arg
from .scene import (
    DEFAULTS,
    ENV_OCCLUSIONS,
    METHODS,
    SAMPLES_FROM,
    SHADING_NORMALS,
    SHADINGS,
    SHADOWS,
    SPECULAR_MODELS,
    SUNS,
    TONEMAPS,
    check_field,
)
from .shapes import SHAPES
from .textures.material import Material
from .textures.sets import CONVENTIONS, USER_HEIGHT_SCALE

if TYPE_CHECKING:
    from .imageio.encode import Encoding

NEGATIVE = re.compile(r"^-(\d|\.\d)[\d.,eE+-]*$")
"""A value that starts with a minus sign: -1, -.5, -1e-3, -1,1,0 (argparse's own pattern
misses the last two and reads them as options)."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse that raises UsageError (one line, exit 2) instead of printing usage and
    exiting, takes negative numbers and vectors after a space (`--light -1,1,0`), never
    matches a flag by a prefix of its name (a new flag must not change what an old command
    line means: `--shading` is not `--shading-normal`; subparsers made through
    `add_subparsers(parser_class=ArgumentParser)` get the same rule, as they are built by
    this class), and says "did you mean" for a mistyped flag or choice. The CLI's parsers
    and the parser of a batch job's flags are all this class."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]
        self._negative_number_matcher = NEGATIVE

    def error(self, message: str) -> None:  # type: ignore[override]
        raise UsageError(f"{self.prog}: {with_suggestion(self, message)}")

    def unrecognized(self, extras: list[str]) -> None:
        """The error for arguments no flag of this parser takes (with suggestions)."""
        self.error("unrecognized arguments: " + " ".join(extras))


def option_strings(p: argparse.ArgumentParser) -> list[str]:
    """Every flag `p` takes (--x and --no-x alike)."""
    return [s for a in p._actions for s in a.option_strings]


def _closest(word: str, candidates: list[str]) -> str | None:
    found = difflib.get_close_matches(word, candidates, n=1, cutoff=0.6)
    return found[0] if found else None


_CHOICE = re.compile(r"^argument (\S+): invalid choice: '(.*)' \(choose from ")


def with_suggestion(p: argparse.ArgumentParser, message: str) -> str:
    """argparse's `message` with "(did you mean X?)" appended where a mistyped flag
    (unrecognized arguments) or choice value (invalid choice) is close to a real one."""
    if message.startswith("unrecognized arguments: "):
        flags = option_strings(p)
        words = message[len("unrecognized arguments: ") :].split()
        close = [_closest(w.split("=", 1)[0], flags) for w in words if w.startswith("-")]
        close = [c for c in close if c]
        return f"{message} (did you mean {', '.join(close)}?)" if close else message
    m = _CHOICE.match(message)
    if m:
        name, value = m.groups()
        for a in p._actions:
            if argparse._get_action_name(a) == name and a.choices is not None:
                close = _closest(value, [str(c) for c in a.choices])
                if close:
                    return f"{message}; did you mean '{close}'?"
    return message


def add_verbosity_arguments(p: argparse.ArgumentParser) -> None:
    """-q/--quiet and -v/--verbose, the one definition every subcommand takes (status lines
    on stderr: -q drops them, -v adds detail; vkparallax.status prints them)."""
    p.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="no status lines or progress bars on stderr (results and errors still appear)",
    )
    p.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=0,
        help="more detail on stderr: the device chosen, timings (repeatable)",
    )


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def vec3(text: str) -> tuple[float, float, float]:
    """argparse type: X,Y,Z (three finite numbers)."""
    parts = text.split(",")
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y,Z (three comma-separated numbers)")
    x, y, z = (finite_float(p) for p in parts)
    return x, y, z


def color3(text: str) -> tuple[float, float, float]:
    """argparse type: R,G,B in 0..1, or 0..255 when any component is above 1, or #RRGGBB."""
    t = text.strip()
    if t.startswith("#") and len(t) == 7:
        try:
            r, g, b = (int(t[i : i + 2], 16) / 255 for i in (1, 3, 5))
            return r, g, b
        except ValueError:
            pass
        raise argparse.ArgumentTypeError(f"{text!r} is not #RRGGBB")
    v = vec3(t)
    scale = 255.0 if max(v) > 1 else 1.0
    if min(v) < 0 or max(v) > 255:
        raise argparse.ArgumentTypeError(f"{text!r}: components must be in 0..1 or 0..255")
    return v[0] / scale, v[1] / scale, v[2] / scale


def background(text: str) -> tuple[float, float, float] | str:
    """argparse type of --background: `environment` (spec §7), `none` (alpha 0 where rays
    miss), or a colour (color3)."""
    t = text.strip()
    return t if t in ("environment", "none") else color3(text)


def size(text: str) -> tuple[int, int]:
    """argparse type: WxH, both positive integers."""
    try:
        w, h = (int(p) for p in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WxH (e.g. 800x600)") from None
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: width and height must be positive")
    return w, h


def integer(text: str) -> int:
    """argparse type: an integer (its range is the Scene's to check)."""
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    v = integer(text)
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return v


def number_in(
    lo: float, hi: float, *, integer: bool = False, what: str = ""
) -> Callable[[str], float | int]:
    """An argparse type: a number (an integer with `integer`) in lo..hi; `what` names the
    unit or meaning in the message ("milliseconds", "0: any free port")."""
    kind = "an integer" if integer else "a number"

    def parse(text: str) -> float | int:
        try:
            v = int(text) if integer else float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not {kind}") from None
        if not (lo <= v <= hi):  # also refuses NaN
            extra = f" ({what})" if what else ""
            raise argparse.ArgumentTypeError(f"{text!r}: expected {lo:g}..{hi:g}{extra}")
        return v

    return parse


def _csv(v: tuple) -> str:
    return ",".join(f"{c:g}" for c in v)


@dataclass(frozen=True)
class SceneFlag:
    """One scene flag: the Scene field it sets (size sets width and height), its parser and
    its help; `choices` for names, `boolean` for --x/--no-x switches."""

    field: str
    group: str
    help: str
    type: Callable[[str], object] | None = None
    metavar: str | None = None
    choices: tuple | None = None
    boolean: bool = False

    @property
    def flag(self) -> str:
        return "--" + self.field.replace("_", "-")

    def default_text(self) -> str:
        if self.field == "size":
            return f"{DEFAULTS['width']}x{DEFAULTS['height']}"
        d = DEFAULTS[self.field]
        if self.field == "height_scale":
            return f"the material's, {USER_HEIGHT_SCALE} for user files"
        if self.field == "silhouette":
            return "the material's: on for one that does not tile (user files, a manifest's "
            "tiles = false), else off"
        if d is None:
            return "none"
        if self.field == "light_intensity":
            return "pi; 0 under a file --environment unless --light or this is given"
        if isinstance(d, bool):
            return "on" if d else "off"
        return _csv(d) if isinstance(d, tuple) else f"{d:g}" if isinstance(d, float) else str(d)


_CAM, _MAT, _SHADE, _MARCH, _SHADOW, _PBR = (
    "scene (spec §1)",
    "material and textures",
    "modes and shading (spec §2)",
    "marching (spec §3)",
    "self-shadowing",
    "physically based shading (spec §7, docs/pbr.md)",
)

SCENE_FLAGS: tuple[SceneFlag, ...] = (
    SceneFlag("size", _CAM, "image size in pixels", size, "WxH"),
    SceneFlag(
        "shape",
        _CAM,
        "the surface (spec §6): the quad, or a closed shape marched with true displaced "
        "silhouettes and seen by a preview camera unless --eye/--target/--fov is given",
        choices=SHAPES,
    ),
    SceneFlag("eye", _CAM, "camera position", vec3, "X,Y,Z"),
    SceneFlag("target", _CAM, "point the camera looks at", vec3, "X,Y,Z"),
    SceneFlag("fov", _CAM, "vertical field of view in degrees", finite_float, "DEG"),
    SceneFlag("light", _CAM, "world direction from the surface toward the light", vec3, "X,Y,Z"),
    SceneFlag(
        "background",
        _CAM,
        "colour of pixels that miss the quad (0..1, 0..255 or #RRGGBB), or `environment`: "
        "with --shading pbr, the environment seen along each ray, or `none`: transparent "
        "(alpha 0 in PNG and EXR outputs, for compositing)",
        background,
        "R,G,B",
    ),
    SceneFlag(
        "height_scale",
        _MAT,
        "depth of height 0 below the polygon, in UV units",
        finite_float,
        "F",
    ),
    SceneFlag("tiling", _MAT, "texture repeats across the quad", finite_float, "F"),
    SceneFlag(
        "mode",
        _SHADE,
        "0 flat, 1 parallax only, 2 bump only, 3 bump + parallax",
        integer,
        choices=(0, 1, 2, 3),
    ),
    SceneFlag(
        "shading_normal",
        _SHADE,
        "shade with the bumped normal or the surface normal (0,0,1)",
        choices=SHADING_NORMALS,
    ),
    SceneFlag("specular", _SHADE, "the specular term", boolean=True),
    SceneFlag(
        "specular_model", _SHADE, "Blinn-Phong (N.H) or Phong (R.E)", choices=SPECULAR_MODELS
    ),
    SceneFlag("specular_strength", _SHADE, "specular weight ks", finite_float, "KS"),
    SceneFlag("shininess", _SHADE, "specular exponent", finite_float, "P"),
    SceneFlag("ambient", _SHADE, "ambient weight", finite_float, "W"),
    SceneFlag("diffuse", _SHADE, "diffuse weight", finite_float, "W"),
    SceneFlag(
        "method",
        _MARCH,
        "marching method (docs/methods.md): pom (the spec's default), offset (one tap, offset "
        "limiting), steep (layers, no refinement), relief (layers + binary refinement), "
        "secant (layers + secant refinement), cone (cone stepping, never skips a hit), "
        "exact (max-mip traversal: the exact hit of spec §1)",
        choices=METHODS,
    ),
    SceneFlag("min_samples", _MARCH, "samples when looking straight down", integer, "N"),
    SceneFlag("max_samples", _MARCH, "samples at grazing angles", integer, "N"),
    SceneFlag(
        "step_size",
        _MARCH,
        "fixed step (n = ceil(1/S)) instead of the view-angle sample count",
        finite_float,
        "S",
    ),
    SceneFlag(
        "refine_steps",
        _MARCH,
        "relief: binary refinement steps; secant: at most N secant steps (early exit)",
        integer,
        "N",
    ),
    SceneFlag(
        "samples_from",
        _MARCH,
        "sample count from the view angle (spec §3) or from the screen-space footprint (one "
        "sample per pixel the ray's path covers, within --min/--max-samples)",
        choices=SAMPLES_FROM,
    ),
    SceneFlag(
        "lod_threshold",
        _MARCH,
        "height-map mip level past which parallax fades to bump mapping (over the last level "
        "before it, as in Tatarchuk's POM)",
        finite_float,
        "L",
    ),
    SceneFlag(
        "silhouette",
        _MARCH,
        "rays that leave the quad's texture before their hit show the background instead of "
        "the opposite edge wrapped round (the quad's edge shows the relief's profile)",
        boolean=True,
    ),
    SceneFlag(
        "shadows",
        _SHADOW,
        "march from the hit toward the light: hard (binary) or soft (Tatarchuk's penumbra); "
        "shadows darken diffuse and specular only",
        choices=SHADOWS,
    ),
    SceneFlag(
        "shadow_softening",
        _SHADOW,
        "soft shadows: how fast an occluder darkens (larger is harder)",
        finite_float,
        "F",
    ),
    SceneFlag(
        "shading",
        _PBR,
        "lab: the ambient/diffuse/specular model of spec §2; pbr: the glTF 2.0 "
        "metallic-roughness BRDF under --light and --environment",
        choices=SHADINGS,
    ),
    SceneFlag(
        "light_intensity",
        _PBR,
        "pbr: the directional light's irradiance (pi: a white diffuse surface facing it "
        "reflects radiance 1)",
        finite_float,
        "E",
    ),
    SceneFlag(
        "sun",
        _PBR,
        "pbr: auto makes the environment's brightest compact region (its sun) the "
        "shadow-casting directional light and takes it out of the environment light "
        "(docs/pbr.md); off keeps --light",
        choices=SUNS,
    ),
    SceneFlag(
        "light_color",
        _PBR,
        "pbr: the directional light's colour, a factor per channel on --light-intensity",
        vec3,
        "R,G,B",
    ),
    SceneFlag(
        "roughness",
        _PBR,
        "pbr: perceptual roughness 0..1 (a factor on the material's roughness map; 0.5 "
        "without one)",
        finite_float,
        "F",
    ),
    SceneFlag(
        "metallic",
        _PBR,
        "pbr: metalness 0..1 (a factor on the material's metal map; 0 without one)",
        finite_float,
        "F",
    ),
    SceneFlag(
        "environment",
        _PBR,
        "pbr: image-based light: studio, sky, uniform (radiance 1), none, or an "
        "equirectangular .hdr / .exr file (2:1)",
        str,
        "FILE|NAME",
    ),
    SceneFlag(
        "environment_rotation",
        _PBR,
        "pbr: turn the environment about +Y by DEG degrees",
        finite_float,
        "DEG",
    ),
    SceneFlag(
        "environment_intensity", _PBR, "pbr: scale the environment's radiance", finite_float, "F"
    ),
    SceneFlag(
        "exposure", _PBR, "pbr: scale radiance by 2^EV before tone mapping", finite_float, "EV"
    ),
    SceneFlag(
        "tonemap",
        _PBR,
        "pbr: tone curve before sRGB encoding: none (clamp), aces (Narkowicz's fit), "
        "neutral (Khronos PBR Neutral)",
        choices=TONEMAPS,
    ),
    SceneFlag(
        "environment_occlusion",
        _PBR,
        "pbr: the relief's occlusion of the environment (from the height map, in diffuse "
        "and specular): on, or off for the image without it",
        choices=ENV_OCCLUSIONS,
    ),
)
"""Every scene flag, in --help order (one per Scene field; --size sets width and height)."""


def add_scene_arguments(p: argparse.ArgumentParser) -> None:
    """The scene flags of spec §1-3 (defaults None: not given) plus material selection."""
    groups: dict[str, argparse._ArgumentGroup] = {}

    def group(name: str) -> argparse._ArgumentGroup:
        if name not in groups:
            groups[name] = p.add_argument_group(name)
        return groups[name]

    for f in SCENE_FLAGS:
        g = group(f.group)
        text = f"{f.help} (default: {f.default_text()})"
        if f.boolean:
            g.add_argument(
                f.flag, dest=f.field, action=argparse.BooleanOptionalAction, default=None, help=text
            )
        else:
            g.add_argument(
                f.flag,
                dest=f.field,
                type=f.type,
                choices=f.choices,
                metavar=f.metavar,
                default=None,
                help=text,
            )
        if f.field == "tiling":
            _add_material_arguments(group(_MAT))


def _add_material_arguments(g: argparse._ArgumentGroup) -> None:
    g.add_argument(
        "--material",
        default=None,
        metavar="NAME|PATH",
        help="built-in material name or a material folder/manifest (default: the first built-in)",
    )
    g.add_argument("--color", type=Path, default=None, metavar="FILE", help="colour map file")
    g.add_argument(
        "--normal",
        type=Path,
        default=None,
        metavar="FILE",
        help="normal map file (its alpha is the height unless --height is given)",
    )
    g.add_argument(
        "--height",
        type=Path,
        default=None,
        metavar="FILE",
        help="height map file (alone: the normal map is derived from it)",
    )
    g.add_argument(
        "--normal-convention",
        choices=CONVENTIONS,
        default="directx",
        help="normal map green axis: directx (G along +v) or opengl (flipped)",
    )
    g.add_argument(
        "--invert-height", action="store_true", help="the height input is a depth map (1 = deepest)"
    )


def add_encoding_options(p: argparse.ArgumentParser) -> None:
    """--png-level and --quality (imageio/encode.py), read by `encoding_of(args)`."""
    from .imageio.encode import png_level, quality

    p.add_argument(
        "--png-level",
        type=png_level,
        default="fast",
        metavar="fast|0-9",
        help="PNG compression: fast (fpng, the default) or a zlib level 0-9 (smaller, slower)",
    )
    p.add_argument(
        "--quality",
        type=quality,
        default=None,
        metavar="1-100",
        help=".jpg/.webp/.avif quality (default: the format's own, JPEG 75, WebP 80, AVIF 75)",
    )


def encoding_of(args: argparse.Namespace) -> Encoding:
    """The Encoding of --png-level / --quality (defaults where the parser has neither)."""
    from .imageio.encode import Encoding

    return Encoding(getattr(args, "png_level", "fast"), getattr(args, "quality", None))


def add_render_options(p: argparse.ArgumentParser) -> None:
    """`render`'s own flags besides the scene, the output and the device: --grid, --backend,
    --bit-depth, --exr-type, --depth-out, --passes (a batch job takes them too)."""
    p.add_argument(
        "--grid",
        action="store_true",
        help="the four modes 0-3 in one labelled 2x2 image (each cell --size)",
    )
    p.add_argument(
        "--backend",
        choices=("vulkan", "reference"),
        default="vulkan",
        help="vulkan: the compute shader; reference: the numpy renderer of docs/spec.md",
    )
    p.add_argument(
        "--bit-depth",
        type=int,
        choices=(8, 16),
        default=8,
        help="bits per channel of a PNG output (16: the display transform kept at 16 bits)",
    )
    p.add_argument(
        "--exr-type",
        choices=("half", "float"),
        default="half",
        help="an .exr output's channels: half (16-bit) or float (32-bit) linear radiance",
    )
    add_encoding_options(p)
    p.add_argument(
        "--depth-out",
        type=file_arg,
        default=None,
        metavar="FILE",
        help="also write the hit's depth per pixel: FILE.npy (float32, UV units, NaN off the "
        "quad) or FILE.png (16-bit grey, depth / height_scale * 65534, 65535 off the quad)",
    )
    p.add_argument(
        "--passes",
        type=passes_arg,
        default=(),
        metavar="LIST",
        help="also write render passes, a comma list of albedo, normal, depth, ao, occlusion "
        "or all: with an .exr output as its layers (albedo.R/G/B, normal.X/Y/Z, depth.Z, ao.Y, "
        "occlusion.Y; NaN off the surface), else as PNGs beside it (OUT.albedo.png, ...; "
        "alpha 0 off the surface, depth as --depth-out's PNG); docs/spec.md §7.7",
    )


def passes_arg(text: str) -> tuple[str, ...]:
    """argparse type of --passes (vkparallax.passes.parse_passes; one-line error)."""
    from .passes import parse_passes

    try:
        return parse_passes(text)
    except UsageError as e:
        msg = str(e).removeprefix(f"bad value --passes {text}: ")
        raise argparse.ArgumentTypeError(f"{text!r}: {msg}") from None


def given_scene(args: argparse.Namespace) -> dict[str, object]:
    """The Scene fields the user gave on the command line (flags left out are absent)."""
    out: dict[str, object] = {}
    for f in SCENE_FLAGS:
        v = getattr(args, f.field, None)
        if v is None:
            continue
        if f.field == "size":
            out["width"], out["height"] = v
        elif f.field == "background" and v == "environment":
            out["background_environment"] = True
        elif f.field == "background" and v == "none":
            out["transparent"] = True
        else:
            out[f.field] = v
    return out


def material_from_args(args: argparse.Namespace) -> Material:
    """The Material named by --material or by --color/--normal/--height."""
    return material_of(
        material=args.material,
        color=args.color,
        normal=args.normal,
        height=args.height,
        normal_convention=args.normal_convention,
        invert_height=args.invert_height,
        height_scale=args.height_scale,
    )


def material_of(
    *,
    material: str | None = None,
    color: str | Path | None = None,
    normal: str | Path | None = None,
    height: str | Path | None = None,
    normal_convention: str | None = None,
    invert_height: bool = False,
    height_scale: float | None = None,
) -> Material:
    """The Material of --material or of --color/--normal/--height, from values (what
    material_from_args reads from parsed flags; batch workers call it with a job's)."""
    from . import textures

    files = [color, normal, height]
    if any(f is not None for f in files):
        if material is not None:
            raise UsageError("give either --material or --color/--normal/--height, not both")
        # The height scale also shapes a normal map derived from --height alone.
        hs = height_scale if height_scale is not None else USER_HEIGHT_SCALE
        return textures.material_from_files(
            color=None if color is None else Path(color),
            normal=None if normal is None else Path(normal),
            height=None if height is None else Path(height),
            normal_convention=normal_convention,
            invert_height=invert_height,
            height_scale=check_field("height_scale", hs),
        )
    name = material or textures.builtin_names()[0]
    return textures.load_material(name)
