"""`vkparallax compare A.png B.png`: how different two renders are (PSNR, max and mean
absolute error, share of pixels over a threshold), with an optional magnified diff image.

A gate for CI, like ImageMagick's `compare`: with --fail-under-psnr or --max-diff the exit
code is 0 when the images are within the limits and 1 when they differ beyond them (a status
line says which limit); the errors keep the spec §4 codes (2 usage -- different sizes, a bad
flag --, 1 an unreadable file), each one error line."""

from __future__ import annotations

import argparse
from pathlib import Path

from .. import status
from ..errors import UsageError
from ..output import file_arg
from .common import finite_float, number_in

NAME = "compare"
HELP = "compare two images (all of R, G, B, alpha): PSNR, max/mean error, share of differing pixels"
OUTPUT = (
    "Output: the figures go to stdout (to stderr with --diff -, which writes the diff PNG to "
    "stdout); 'wrote FILE' to stderr. Exit code: 0, or 1 when --fail-under-psnr/--max-diff "
    "are given and the images differ beyond them (a line on stderr says which); errors: "
    "2 usage (different sizes, a bad flag), 1 an unreadable file."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("a", type=Path, metavar="A.png", help="first image")
    p.add_argument("b", type=Path, metavar="B.png", help="second image (same size)")
    p.add_argument(
        "--diff",
        type=file_arg,
        default=None,
        metavar="OUT.png",
        help="write |A - B| magnified to this PNG (atomically; - writes it to stdout)",
    )
    g = p.add_argument_group("CI gate (exit 1 when the images differ beyond a limit)")
    g.add_argument(
        "--fail-under-psnr",
        type=finite_float,
        default=None,
        metavar="DB",
        help="exit 1 when the PSNR is below DB decibels (identical images: inf)",
    )
    g.add_argument(
        "--max-diff",
        type=_threshold,
        default=None,
        metavar="N",
        help="exit 1 when any channel of any pixel differs by more than N (0..255)",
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


def run(args: argparse.Namespace) -> int:
    from ..imageio.read import read_rgba
    from ..output import check_stdout, check_writable, is_stdout, write_stdout
    from ..reference.metrics import image_metrics, write_diff_image

    to_stdout = is_stdout(args.diff)
    if to_stdout:
        check_stdout("--diff")
    elif args.diff is not None:
        check_writable(args.diff, "--diff")
    a, b = read_rgba(args.a), read_rgba(args.b)
    if a.shape != b.shape:
        raise UsageError(
            f"cannot compare {args.a} ({a.shape[1]}x{a.shape[0]}) with {args.b} "
            f"({b.shape[1]}x{b.shape[0]}): expected images of the same size"
        )
    m = image_metrics(a, b, threshold=args.threshold)
    over = round(m.share_over * m.pixels)
    say = status.status if to_stdout else status.result
    say(f"{args.a} vs {args.b} ({a.shape[1]}x{a.shape[0]}, channels R G B A)")
    say(f"PSNR       {m.psnr:.2f} dB")
    say(f"max abs    {m.max_abs} (of 255)")
    say(f"mean abs   {m.mean_abs:.4f}")
    say(f"over {m.threshold:<5} {100 * m.share_over:.3f}% of pixels ({over})")
    if to_stdout:
        write_stdout(lambda tmp: write_diff_image(a, b, tmp, args.magnify))
    elif args.diff is not None:
        write_diff_image(a, b, args.diff, args.magnify)
        status.status(f"wrote {args.diff} (differences x{args.magnify:g})")
    failed = []
    if args.fail_under_psnr is not None and m.psnr < args.fail_under_psnr:
        failed.append(f"PSNR {m.psnr:.2f} dB < --fail-under-psnr {args.fail_under_psnr:g}")
    if args.max_diff is not None and m.max_abs > args.max_diff:
        failed.append(f"max abs {m.max_abs} > --max-diff {args.max_diff}")
    if failed:
        status.status(f"compare: images differ: {'; '.join(failed)}")
        return 1
    return 0
