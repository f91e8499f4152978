"""`vkparallax preview`: one thumbnail per material (sphere, cube, flat swatch, labelled),
for texture libraries and material CI: one material to a file, several (or a folder of
materials) to one PNG each in a folder."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import UsageError
from ..flags import add_encoding_options, encoding_of
from ..preview import FIXED, expand_materials  # noqa: F401 (what batch shares with the command)
from .common import add_device_arguments, add_scene_arguments, given_scene

NAME = "preview"
HELP = "material thumbnails: each material on a sphere, a cube and a flat swatch, labelled"
OUTPUT = (
    "Output: the thumbnails go to --output (a file for one material, a folder for several); "
    "'wrote FILE' lines go to stderr (-q: none); nothing goes to stdout."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "materials",
        nargs="+",
        metavar="MATERIAL|DIR",
        help="built-in names, material folders or manifests, or folders of materials",
    )
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        required=True,
        metavar="OUT.png|DIR",
        help="the thumbnail (one material), else a folder: DIR/NAME.png per material",
    )
    add_device_arguments(p)
    add_scene_arguments(p)
    add_encoding_options(p)


def run(args: argparse.Namespace) -> int:
    from .. import textures
    from ..output import Outputs, image_format, image_writer, row
    from ..preview import TILE, labels, preview_scenes
    from ..render import Renderer
    from ..scene import resolve

    given = given_scene(args)
    for k in FIXED:
        if k in given:
            flag = "--" + k.replace("_", "-")
            raise UsageError(f"{flag} cannot apply to preview: each tile has its own")
    given.setdefault("width", TILE)
    given.setdefault("height", TILE)
    names = expand_materials(args.materials)
    single = len(names) == 1 and args.output.suffix != ""
    if single:
        image_format(args.output)
    elif args.output.exists() and not args.output.is_dir():
        raise UsageError(f"bad value --output {args.output}: several materials need a folder")
    mats = [textures.load_material(n) for n in names]  # every one loads before any render
    scenes = [preview_scenes(resolve(given, m)) for m in mats]  # and every scene is valid
    if not single:
        args.output.mkdir(parents=True, exist_ok=True)
    with Outputs() as out, Renderer(args.device, validate=args.validate) as r:
        for name, m, tiles in zip(names, mats, scenes, strict=True):
            label = getattr(m, "name", None) or Path(name).stem
            path = args.output if single else args.output / f"{label}.png"
            out.add(path, "--output")
            images = [r.render(s, m) for s in tiles]
            thumb = row(images, labels(label))
            out.write(path, image_writer(thumb, path, encoding_of(args)))
            print(f"wrote {path}")
    return 0
