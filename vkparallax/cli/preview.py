"""`vkparallax preview`: one thumbnail per material (sphere, cube, flat swatch, labelled),
for texture libraries and material CI: one material to a file (or stdout), several (or a
folder of materials) to one PNG each in a folder, named by `output.safe_name` of the
material's name (a manifest's `name` never leaves the folder)."""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

from .. import status, textures
from ..errors import UsageError
from ..flags import add_encoding_options, encoding_of, passes_arg
from ..output import (
    STDOUT,
    Outputs,
    check_stdout,
    is_stdout,
    made_folder,
    row,
    safe_name,
    write_stdout,
)
from ..passes import check_passes, pass_paths
from ..preview import FIXED, TILE, expand_materials, labels, pass_rows, preview_scenes  # noqa: F401 (what batch shares with the command)
from ..scene import resolve
from .common import add_device_arguments, add_scene_arguments, given_scene

NAME = "preview"
HELP = "material thumbnails: each material on a sphere, a cube and a flat swatch, labelled"
OUTPUT = (
    "Output: the thumbnails go to --output (a file for one material, a folder for several; "
    "with --passes a row per pass beside each, NAME.PASS.png); "
    "'wrote FILE' lines go to stderr once the files are in place (-q: none); with -o - the "
    "one thumbnail goes to stdout as PNG, else nothing goes there."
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
        type=str,  # (not Path: a trailing / says "a folder", and Path drops it)
        required=True,
        metavar="OUT.png|DIR|-",
        help="the thumbnail (one material; - writes its PNG to stdout), else a folder: "
        "DIR/NAME.png per material (NAME made safe: no /, no control characters)",
    )
    p.add_argument(
        "--passes",
        type=passes_arg,
        default=(),
        metavar="LIST",
        help="also write render passes (albedo, normal, depth, ao, occlusion or all; "
        "docs/spec.md §7.7): per pass a row of the three tiles' pass pictures beside each "
        "thumbnail, NAME.normal.png, ..., labelled the same (8-bit RGBA, alpha 0 off the "
        "surface, depth grey 0..height scale) (default: none)",
    )
    add_device_arguments(p)
    add_scene_arguments(p)
    add_encoding_options(p)


def _single(text: str, count: int) -> bool:
    """Whether --output names one file (else a folder); UsageError for a name that cannot
    hold `count` thumbnails."""
    from ..imageio.write import IMAGE_FORMATS, image_format

    out = Path(text)
    folder = text.endswith("/") or out.is_dir()
    if is_stdout(text):
        if count > 1:
            raise UsageError(
                f"bad value --output -: {count} materials make {count} thumbnails and - "
                "writes one; expected a folder"
            )
        return True
    if count == 1 and not folder and out.suffix != "":
        image_format(out)
        return True
    if out.exists() and not out.is_dir():
        raise UsageError(f"bad value --output {text}: several materials need a folder")
    if not folder and out.suffix.lower() in IMAGE_FORMATS:
        raise UsageError(
            f"bad value --output {text}: {count} materials make {count} thumbnails; expected "
            "a folder (DIR/NAME.png each), not an image name"
        )
    return False


def run(args: argparse.Namespace) -> int:

    from ..imageio.write import image_writer
    from ..output import (
        is_stdout,
    )
    from ..render import Renderer

    given = given_scene(args)
    for k in FIXED:
        if k in given:
            flag = "--" + k.replace("_", "-")
            raise UsageError(f"{flag} cannot apply to preview: each tile has its own")
    given.setdefault("width", TILE)
    given.setdefault("height", TILE)
    names = expand_materials(args.materials)
    single = _single(args.output, len(names))
    to_stdout = is_stdout(args.output)
    check_passes(args.passes, Path(args.output))
    if to_stdout:
        check_stdout()
    mats = [textures.load_material(n) for n in names]  # every one loads before any render
    scenes = [preview_scenes(resolve(given, m)) for m in mats]  # and every scene is valid
    shown = [getattr(m, "name", None) or Path(n).stem for n, m in zip(names, mats, strict=True)]
    folder = Path(args.output)
    paths = [folder if single else folder / f"{safe_name(s)}.png" for s in shown]
    written = []
    made = contextlib.nullcontext() if single else made_folder(folder)
    with made, Outputs() as out, Renderer(args.device, validate=args.validate) as r:
        if not to_stdout:
            seen: dict[Path, str] = {}
            for name, path in zip(names, paths, strict=True):
                if path in seen:
                    raise UsageError(
                        f"materials {seen[path]} and {name} both make {path}: give them "
                        "different names, or preview them into different folders"
                    )
                seen[path] = name
                out.add(path, "--output")  # every output checked before any render
                for pass_name, beside in pass_paths(path, args.passes).items():
                    out.add(beside, f"--passes {pass_name}")
        for label, tiles, m, path in zip(shown, scenes, mats, paths, strict=True):
            if args.passes:  # (render_hits: the same image, with the passes)
                hits = [r.render_hits(s, m, passes=True) for s in tiles]
                images = [h.image for h in hits]
            else:
                images = [r.render(s, m) for s in tiles]
            thumb = row(images, labels(label))
            write = image_writer(thumb, STDOUT if to_stdout else path, encoding_of(args))
            if to_stdout:
                write_stdout(write)
            else:
                out.write(path, write)
                written.append(path)
            if args.passes:
                layers = [h.passes for h in hits if h.passes is not None]
                rows = pass_rows(tiles, layers, args.passes, label, m)
                for pass_name, beside in pass_paths(path, args.passes).items():
                    out.write(beside, image_writer(rows[pass_name], beside, encoding_of(args)))
                    written.append(beside)
    for path in written:  # committed: only now are they there
        status.status(f"wrote {path}")
    return 0
