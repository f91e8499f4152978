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

import numpy as np

from ..errors import UsageError
from ..textures import bake
from ..textures.io import LoadedImage, read_image, write_image
from ..textures.sets import CONVENTIONS, USER_HEIGHT_SCALE, decode_normals
from .common import atomic_write, finite_float

NAME = "bake"
HELP = "bake a normal+height map (RGBA) from a height, colour or normal image"

SOURCES = ("auto", "height", "color", "normal")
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
        type=Path,
        default=None,
        metavar="OUT",
        help="RGBA normal+height file (.png, .dds or .tga); default "
        "INPUT_normal_height.png beside the input",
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
        help="do not treat the map as tiling: extrapolate the borders instead",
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
        type=Path,
        default=None,
        metavar="FILE",
        help="also write the height alone as a grey image (16-bit PNG when precise)",
    )


def _check(args: argparse.Namespace) -> None:
    if not (args.strength > 0 and math.isfinite(args.strength)):
        raise UsageError(f"bad value --strength {args.strength}: expected a number > 0")
    if args.height_scale is not None and not 0 < args.height_scale <= 10:
        raise UsageError(f"bad value --height-scale {args.height_scale}: expected 0 < F <= 10")
    if args.blur < 0 or args.blur > 256:
        raise UsageError(f"bad value --blur {args.blur}: expected 0..256 texels")
    for flag, path, exts in (
        ("--output", args.output, OUT_EXTS),
        ("--height-out", args.height_out, (".png", ".dds", ".tga", ".bmp")),
    ):
        if path is not None and path.suffix.lower() not in exts:
            raise UsageError(
                f"bad value {flag} {path}: expected a file ending in {', '.join(exts)}"
            )
    if (
        args.output is not None
        and args.output.suffix.lower() != ".dds"
        and args.dds_format != "raw"
    ):
        raise UsageError(f"--dds-format {args.dds_format} needs a .dds --output")


def _detect(img: LoadedImage) -> tuple[str, str]:
    if img.mode in ("L", "LA"):
        return "height", "greyscale"
    rgb = img.pixels[..., :3].astype(np.float64) * 2 - 1
    length = np.linalg.norm(rgb, axis=-1)
    if np.median(np.abs(length - 1)) < 0.06 and np.mean(rgb[..., 2] > 0.2) > 0.95:
        return "normal", "its RGB decodes to unit vectors pointing up"
    if np.ptp(img.pixels[..., :3], axis=-1).max() < 1.5 / 255:
        return "height", "grey stored as RGB"
    return "color", "colour that does not decode to normals"


def run(args: argparse.Namespace) -> int:
    _check(args)
    out = args.output or args.input.with_name(f"{args.input.stem}_normal_height.png")
    if out.suffix.lower() not in OUT_EXTS:
        raise UsageError(f"bad value --output {out}: expected .png, .dds or .tga")
    for path in (out, args.height_out):
        if path is not None and not (path.parent if str(path.parent) else Path(".")).is_dir():
            raise UsageError(f"cannot write {path}: folder {path.parent} does not exist")
    img = read_image(args.input, "input image")
    source, why = (args.source, "--from") if args.source != "auto" else _detect(img)
    if source != "normal" and args.input_convention != "directx":
        raise UsageError("--input-convention applies to --from normal only")
    if source == "normal" and args.height_scale is not None:
        raise UsageError(
            "--height-scale does not apply to --from normal: the height scale "
            "follows from the normals and is printed"
        )
    scale = USER_HEIGHT_SCALE if args.height_scale is None else args.height_scale
    kernel = args.kernel or ("central" if source == "normal" else "sobel")
    what = {"height": "height map", "color": "colour image", "normal": "normal map"}[source]
    print(f"bake: reading {args.input} as a {what} ({why})")

    precise = img.bits > 8
    if source == "normal":
        n = decode_normals(img, args.input_convention)
        h, scale = bake.height_from_normals(n, kernel=kernel)
        precise = True
        how = f"normals from the input, height integrated (Poisson, {kernel} operator)"
    else:
        if source == "height":
            px = img.pixels
            h = px[..., 0] if img.mode in ("L", "LA") else bake.luminance(px[..., :3])
            h = 1.0 - h if args.invert else h
        else:
            h = bake.height_from_color(
                img.pixels[..., :3] if img.pixels.shape[2] >= 3 else img.pixels[..., 0],
                blur=args.blur,
                invert=args.invert,
            )
            precise = precise or args.blur > 0
        n = bake.normals_from_height(
            h, scale, strength=args.strength, kernel=kernel, wrap=args.wrap
        )
        how = (
            f"normals {kernel}, strength {args.strength:g}, "
            f"{'wrap-around' if args.wrap else 'extrapolated'} borders"
        )

    bits = 16 if (args.bits == "16" or (args.bits == "auto" and precise)) else 8
    if out.suffix.lower() != ".png":
        bits = 8
    enc = np.empty(h.shape + (4,), np.float64)
    enc[..., :3] = np.clip(n * 0.5 + 0.5, 0, 1)
    if args.normal_convention == "opengl":
        enc[..., 1] = 1.0 - enc[..., 1]
    enc[..., 3] = np.clip(h, 0, 1)
    pixels = _quantise(enc, bits)
    atomic_write(out, lambda p: write_image(p, pixels, dds_format=args.dds_format))
    hgt, wid = h.shape
    print(
        f"wrote {out}: RGBA normal+height map, {wid}x{hgt}, {bits}-bit, normals "
        f"{args.normal_convention} convention in RGB ({how}), height in A (1 = top); "
        f"render with --normal {out} --height-scale {scale:.6g}"
    )
    if args.height_out is not None:
        deep = args.bits == "16" or (args.bits == "auto" and precise)
        hb = 16 if deep and args.height_out.suffix.lower() == ".png" else 8
        hpix = _quantise(np.clip(h, 0, 1)[..., None], hb)
        atomic_write(args.height_out, lambda p: write_image(p, hpix))
        print(
            f"wrote {args.height_out}: height map, {wid}x{hgt}, {hb}-bit grey (1 = top, "
            f"depth (1-h)*{scale:.6g} UV units)"
        )
    return 0


def _quantise(a: np.ndarray, bits: int) -> np.ndarray:
    top = 65535 if bits == 16 else 255
    return np.clip(np.rint(a * top), 0, top).astype(np.uint16 if bits == 16 else np.uint8)
