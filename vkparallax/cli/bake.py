"""`vkparallax bake`: normal + height maps from a height, colour or normal image.

Writes the seed's format: one RGBA image, tangent-space normal in RGB and height in A
(1 = top). From a height map the normals are derived (Sobel or Scharr, wrap-around borders);
from a colour image a height is guessed first (luminance, blurred); from a normal map the
height is integrated (a periodic Poisson solve, so it tiles). PNG output keeps 16 bits when
the height has them (a 16-bit input, a blurred luminance or an integrated height).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from .. import status
from ..errors import UsageError
from ..imageio.read import read_image
from ..imageio.write import write_image
from ..output import STDOUT, Outputs, check_stdout, file_arg, is_stdout, write_stdout
from ..scene import check_field
from ..textures import bake
from ..textures.sets import CONVENTIONS, USER_HEIGHT_SCALE
from .common import finite_float

NAME = "bake"
HELP = "bake a normal+height map (RGBA) from a height, colour or normal image"
OUTPUT = (
    "Output: the maps go to the files named (with -o -, the normal+height PNG goes to stdout "
    "and nothing else does); what was read and 'wrote FILE' lines go to stderr (-q: none)."
)

SOURCES = ("auto", *bake.SOURCES)
OUT_EXTS = (".png", ".dds", ".tga")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "input",
        type=Path,
        metavar="INPUT",
        help="height, colour or normal image (PNG, JPEG, TGA, BMP, DDS)",
    )
    p.add_argument(
        "-o",
        "--output",
        type=file_arg,
        default=None,
        metavar="OUT",
        help="RGBA normal+height file (.png, .dds or .tga; - writes the PNG to stdout); "
        "default INPUT_normal_height.png beside the input",
    )
    p.add_argument(
        "--from",
        dest="source",
        choices=SOURCES,
        default="auto",
        help="what INPUT is; auto: grey = height, RGB that decodes to unit "
        "normals = normal map, anything else = colour",
    )
    p.add_argument(
        "--kernel",
        choices=bake.KERNELS,
        default=None,
        help="derivative kernel (default sobel); with --from normal, the kernel "
        "the normals were made with (default central)",
    )
    p.add_argument(
        "--strength",
        type=finite_float,
        default=1.0,
        metavar="S",
        help="multiplies the slope of the derived normals",
    )
    p.add_argument(
        "--height-scale",
        type=finite_float,
        default=None,
        metavar="F",
        help=f"depth of height 0 in UV units that the normals are derived for "
        f"(default {USER_HEIGHT_SCALE}, the render default for user files)",
    )
    p.add_argument(
        "--no-wrap",
        dest="wrap",
        action="store_false",
        help="do not treat the map as tiling: extrapolate the borders instead (default: the "
        "map tiles)",
    )
    p.add_argument(
        "--invert",
        action="store_true",
        help="the input height is a depth map (1 = deepest); for a colour image: dark = high",
    )
    p.add_argument(
        "--blur",
        type=finite_float,
        default=1.0,
        metavar="SIGMA",
        help="Gaussian blur of the colour luminance before use as height, in texels",
    )
    p.add_argument(
        "--normal-convention",
        choices=CONVENTIONS,
        default="directx",
        help="green axis of the written normals (directx: G along +v, image down)",
    )
    p.add_argument(
        "--input-convention",
        choices=CONVENTIONS,
        default="directx",
        help="green axis of an input normal map",
    )
    p.add_argument(
        "--bits",
        choices=("auto", "8", "16"),
        default="auto",
        help="bits per channel of a PNG output (auto: 16 when the height has them)",
    )
    p.add_argument(
        "--dds-format",
        choices=("raw", "bc3"),
        default="raw",
        help="DDS output encoding: uncompressed, or BC3/DXT5 (Pillow's encoder; lossy, "
        "keeps an 8-level interpolated alpha height)",
    )
    p.add_argument(
        "--height-out",
        type=file_arg,
        default=None,
        metavar="FILE",
        help="also write the height alone as a grey image (16-bit PNG when precise)",
    )


def _check(args: argparse.Namespace) -> None:
    if not (args.strength > 0 and math.isfinite(args.strength)):
        raise UsageError(f"bad value --strength {args.strength}: expected a number > 0")
    if args.height_scale is not None:
        check_field("height_scale", args.height_scale)
    if args.blur < 0 or args.blur > 256:
        raise UsageError(f"bad value --blur {args.blur}: expected 0..256 texels")
    for flag, path, exts in (
        ("--output", None if is_stdout(args.output) else args.output, OUT_EXTS),
        ("--height-out", args.height_out, (".png", ".dds", ".tga", ".bmp")),
    ):
        if path is not None and path.suffix.lower() not in exts:
            raise UsageError(
                f"bad value {flag} {path}: expected a file ending in {', '.join(exts)}"
            )
    if (
        args.output is not None
        and (is_stdout(args.output) or args.output.suffix.lower() != ".dds")
        and args.dds_format != "raw"
    ):
        raise UsageError(f"--dds-format {args.dds_format} needs a .dds --output")


def run(args: argparse.Namespace) -> int:
    _check(args)
    out = args.output or args.input.with_name(f"{args.input.stem}_normal_height.png")
    if is_stdout(out):
        check_stdout()
        with Outputs() as files:
            files.add(args.height_out, "--height-out")
            _bake(args, STDOUT, files)
        return 0
    if out.suffix.lower() not in OUT_EXTS:
        raise UsageError(f"bad value --output {out}: expected .png, .dds or .tga")
    with Outputs() as files:
        files.add(out, "--output")
        files.add(args.height_out, "--height-out")
        _bake(args, out, files)
    return 0


def check_size(args: argparse.Namespace, out: Path, source: str | None) -> None:
    """Refuse a bake that will not fit in memory before doing it (vkparallax.budget);
    `source` None: what auto-detection leads to is not known yet, count the cheaper bake."""
    from .. import budget

    est = budget.Estimate(f"bake {args.input}" + (f" --from {source}" if source else ""))
    est.add("base", budget.BASE)
    png = is_stdout(out) or out.suffix.lower() == ".png"
    budget.bake_estimate(est, args.input, source, bits=args.bits, png=png, blur=args.blur)
    budget.check(est)


def _bake(args: argparse.Namespace, out: Path, files: Outputs) -> None:
    check_size(args, out, None if args.source == "auto" else args.source)
    img = read_image(args.input, "input image")
    source, why = (
        (args.source, "--from") if args.source != "auto" else bake.detect_source(img.mode, img)
    )
    if args.source == "auto" and source == "normal":
        check_size(args, out, source)  # the integration needs whole-image floats
    if source != "normal" and args.input_convention != "directx":
        raise UsageError("--input-convention applies to --from normal only")
    if source == "normal" and args.height_scale is not None:
        raise UsageError(
            "--height-scale does not apply to --from normal: the height scale "
            "follows from the normals and is printed"
        )
    scale = USER_HEIGHT_SCALE if args.height_scale is None else args.height_scale
    what = {"height": "height map", "color": "colour image", "normal": "normal map"}[source]
    baked = bake.bake_maps(
        img,
        source,
        height_scale=scale,
        kernel=args.kernel,
        strength=args.strength,
        wrap=args.wrap,
        invert=args.invert,
        blur=args.blur,
        input_convention=args.input_convention,
    )
    # Said once the bake worked: a bad input is one error line, nothing before it.
    status.status(f"bake: read {args.input} as a {what} ({why})")
    scale, precise, how = baked.height_scale, baked.precise, baked.how
    deep = args.bits == "16" or (args.bits == "auto" and precise)
    bits = 16 if deep and (is_stdout(out) or out.suffix.lower() == ".png") else 8
    pixels = baked.encode(args.normal_convention, bits)
    hgt, wid = baked.height_map.height, baked.height_map.width
    if is_stdout(out):
        write_stdout(lambda p: write_image(p, pixels))
        status.status(
            f"wrote the RGBA normal+height map to stdout: {wid}x{hgt}, {bits}-bit PNG; render "
            f"with --height-scale {scale:.6g}"
        )
    else:
        files.write(out, lambda p: write_image(p, pixels, dds_format=args.dds_format))
        status.status(
            f"wrote {out}: RGBA normal+height map, {wid}x{hgt}, {bits}-bit, normals "
            f"{args.normal_convention} convention in RGB ({how}), height in A (1 = top); "
            f"render with --normal {out} --height-scale {scale:.6g}"
        )
    if args.height_out is not None:
        hb = 16 if deep and args.height_out.suffix.lower() == ".png" else 8
        hpix = baked.height_texels(hb)
        files.write(args.height_out, lambda p: write_image(p, hpix))
        status.status(
            f"wrote {args.height_out}: height map, {wid}x{hgt}, {hb}-bit grey (1 = top, "
            f"depth (1-h)*{scale:.6g} UV units)"
        )
