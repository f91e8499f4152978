"""The scene flags of spec §1-4 as one table, and the argparse pieces that read them: shared by
every subcommand that draws a scene (render, view, bench, animate, batch, serve) and by batch
job files, whose jobs are `render` flags parsed with this same table -- so names, defaults
and checks cannot drift between them. A low module (no import of vkparallax.cli): the CLI's
cli/common re-exports it.

The flags themselves (name, parser, help, default) are declared with their Scene fields in
scene_fields.py; SCENE_FLAGS is derived from them. Every scene flag defaults to None ("not
given"); `given_scene(args)` collects the values the
user gave and `vkparallax.scene.resolve` merges them over the material's defaults and the spec's,
so a given value wins even when it equals a default. Range checks are the Scene's own."""

from __future__ import annotations

import argparse
import difflib
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, cast

from . import textures
from .argtypes import (  # noqa: F401 (re-exported: the CLI and batch import them from here)
    background,
    color3,
    finite_float,
    integer,
    number_in,
    positive_int,
    size,
    vec3,
)
from .errors import UsageError
from .imageio.encode import Encoding
from .output import file_arg
from .scene import DEFAULTS, check_field
from .scene_fields import SCHEMA
from .scene_schema import Flag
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
        hits = [c for c in close if c]
        return f"{message} (did you mean {', '.join(hits)}?)" if hits else message
    m = _CHOICE.match(message)
    if m:
        name, value = m.groups()
        for a in p._actions:
            if argparse._get_action_name(a) == name and a.choices is not None:
                guess = _closest(value, [str(c) for c in a.choices])
                if guess:
                    return f"{message}; did you mean '{guess}'?"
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


def _csv(v: tuple) -> str:
    return ",".join(f"{c:g}" for c in v)


@dataclass(frozen=True)
class SceneFlag:
    """One scene flag: the Scene field it sets (size sets width and height), its parser and
    its help; `choices` for names, `boolean` for --x/--no-x switches. Made from the field's
    declaration (scene_fields.py), never written here."""

    field: str
    group: str
    help: str
    type: Callable[[str], object] | None = None
    metavar: str | None = None
    choices: tuple | None = None
    boolean: bool = False
    scene_field: str = ""
    shown_default: str | None = None
    sets: Callable[[object], dict[str, object]] | None = None

    @property
    def flag(self) -> str:
        return "--" + self.field.replace("_", "-")

    def default_text(self) -> str:
        """The default --help shows: the declared text (with the defaults and the user-file
        height scale filled in), else the field's default as a user types it."""
        if self.shown_default is not None:
            return self.shown_default.format(**DEFAULTS, user_height_scale=USER_HEIGHT_SCALE)
        d = DEFAULTS[self.scene_field or self.field]
        if d is None:
            return "none"
        if isinstance(d, bool):
            return "on" if d else "off"
        return _csv(d) if isinstance(d, tuple) else f"{d:g}" if isinstance(d, float) else str(d)

    def fields(self, value: object) -> dict[str, object]:
        """The Scene fields a given value of this flag sets (`--size 4x3`: width, height)."""
        return self.sets(value) if self.sets else {self.field: value}


def _scene_flag(name: str, f: Flag) -> SceneFlag:
    return SceneFlag(
        f.name or name, f.section, f.help, f.type, f.metavar, f.choices, f.boolean,
        scene_field=name, shown_default=f.default_text, sets=f.sets,
    )  # fmt: skip


SCENE_FLAGS: tuple[SceneFlag, ...] = tuple(_scene_flag(n, f) for n, f in SCHEMA.flags())
"""Every scene flag, in --help order (one per Scene field; --size sets width and height,
--background also background_environment and transparent): scene_fields.py declares them."""
_MAT = next(f.group for f in SCENE_FLAGS if f.field == "tiling")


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
                type=f.type or str,  # str: what argparse does with no type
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
        "alpha 0 off the surface, depth as --depth-out's PNG); docs/spec.md §7.7 (default: none)",
    )


def passes_arg(text: str) -> tuple[str, ...]:
    """argparse type of --passes (vkparallax.passes.parse_passes; one-line error)."""
    from .passes import parse_passes

    try:
        return parse_passes(text)
    except UsageError as e:
        msg = str(e).removeprefix(f"bad value --passes {text}: ")
        raise argparse.ArgumentTypeError(f"{text!r}: {msg}") from None


def add_pass_option(p: argparse.ArgumentParser, shown_by: str) -> None:
    """--pass NAME of the interactive commands (view, serve): what they show at the start,
    the shaded image or one render pass (one at a time, so one name, not --passes' list)."""
    p.add_argument(
        "--pass",
        dest="shown",
        type=shown_arg,
        default="image",
        metavar="NAME",
        help="show a render pass instead of the shaded image: image, albedo, normal, depth, ao "
        "or occlusion (the PNG `render --passes NAME` writes beside its image; docs/spec.md "
        f"§7.7); {shown_by} (default: image)",
    )


def shown_arg(text: str) -> str:
    """argparse type of --pass (vkparallax.passes.parse_shown; one-line error)."""
    from .passes import parse_shown

    try:
        return parse_shown(text)
    except UsageError as e:
        msg = str(e).removeprefix(f"bad value --pass {str(text)[:40]}: ")
        raise argparse.ArgumentTypeError(f"{text!r}: {msg}") from None


def given_scene(args: argparse.Namespace) -> dict[str, object]:
    """The Scene fields the user gave on the command line (flags left out are absent)."""
    out: dict[str, object] = {}
    for f in SCENE_FLAGS:
        v = getattr(args, f.field, None)
        if v is not None:
            out.update(f.fields(v))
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
            normal_convention=cast(str, normal_convention),  # None: refused there, by name
            invert_height=invert_height,
            height_scale=cast(float, check_field("height_scale", hs)),
        )
    name = material or textures.builtin_names()[0]
    return textures.load_material(name)
