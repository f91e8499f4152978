"""`vkparallax compare A.png B.png`: how different two renders are (PSNR, max and mean
absolute error, share of pixels over a threshold), with an optional magnified diff image."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ..errors import InputError, UsageError
from .common import finite_float, number_in

NAME = "compare"
HELP = "compare two images (all of R, G, B, alpha): PSNR, max/mean error, share of differing pixels"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("a", type=Path, metavar="A.png", help="first image")
    p.add_argument("b", type=Path, metavar="B.png", help="second image (same size)")
    p.add_argument(
        "--diff",
        type=Path,
        default=None,
        metavar="OUT.png",
        help="write |A - B| magnified to this PNG (atomically)",
    )
    p.add_argument(
        "--threshold",
        type=_threshold,
        default=8,
        metavar="N",
        help="a pixel differs when its largest channel error (0..255) exceeds N",
    )
    p.add_argument(
        "--magnify",
        type=positive_float,
        default=8.0,
        metavar="K",
        help="scale of the differences in the --diff image",
    )


_threshold = number_in(0, 255, integer=True)


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    v = finite_float(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return v


def read_rgba(path: Path) -> np.ndarray:
    """(H, W, 4) uint8 of an image file; InputError naming the file otherwise."""
    from PIL import Image, UnidentifiedImageError

    if not path.is_file():
        raise InputError(f"cannot read {path}: no such file")
    try:
        with Image.open(path) as im:
            return np.asarray(im.convert("RGBA"))
    except (UnidentifiedImageError, OSError, ValueError) as e:
        raise InputError(f"cannot read {path}: not an image Pillow can decode ({e})") from None


def run(args: argparse.Namespace) -> int:
    from ..output import check_writable
    from ..reference.metrics import image_metrics, write_diff_image

    if args.diff is not None:
        check_writable(args.diff, "--diff")
    a, b = read_rgba(args.a), read_rgba(args.b)
    if a.shape != b.shape:
        raise UsageError(
            f"cannot compare {args.a} ({a.shape[1]}x{a.shape[0]}) with {args.b} "
            f"({b.shape[1]}x{b.shape[0]}): expected images of the same size"
        )
    m = image_metrics(a, b, threshold=args.threshold)
    over = round(m.share_over * m.pixels)
    print(f"{args.a} vs {args.b} ({a.shape[1]}x{a.shape[0]}, channels R G B A)")
    print(f"PSNR       {m.psnr:.2f} dB")
    print(f"max abs    {m.max_abs} (of 255)")
    print(f"mean abs   {m.mean_abs:.4f}")
    print(f"over {m.threshold:<5} {100 * m.share_over:.3f}% of pixels ({over})")
    if args.diff is not None:
        write_diff_image(a, b, args.diff, args.magnify)
        print(f"wrote {args.diff} (differences x{args.magnify:g})")
    return 0
