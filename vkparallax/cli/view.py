"""`vkparallax view`: the interactive window (vkparallax.present.app) with every scene flag
of `render`. This module only parses the flags and calls the window application."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import UsageError
from ..flags import add_pass_option
from ..output import check_writable, file_arg
from .common import (
    add_device_arguments,
    add_scene_arguments,
    given_scene,
    material_choices,
    positive_int,
)

NAME = "view"
HELP = "interactive window: modes, step size, height, materials, camera and light"
OUTPUT = (
    "Output: the window; 'wrote FILE', 'saved FILE' and notes go to stderr (-q: none); the "
    "key list (H) goes to stdout."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--vsync",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="present in FIFO mode (--no-vsync: mailbox, else immediate)",
    )
    p.add_argument(
        "--max-frames",
        type=positive_int,
        default=None,
        metavar="N",
        help="exit after N presented frames (default: run until Esc; 1 with --screenshot)",
    )
    p.add_argument(
        "--screenshot",
        type=file_arg,
        default=None,
        metavar="PATH",
        help="save the last presented frame to PATH and exit",
    )
    p.add_argument(
        "--screenshot-dir",
        type=Path,
        default=Path("."),
        metavar="DIR",
        help="folder for the screenshots P saves (vkparallax-view-NNN.png)",
    )
    p.add_argument(
        "--screenshot-source",
        choices=("auto", "swapchain", "storage"),
        default="auto",
        help="read screenshots back from the swapchain image (auto: where the surface allows "
        "it) or from the storage image(s) blitted into it",
    )
    p.add_argument(
        "--grid",
        action="store_true",
        help="start in the 2x2 mode grid (each cell half the window; G toggles)",
    )
    add_pass_option(p, "A cycles image, albedo, normal, depth, ao, occlusion in the window")
    add_device_arguments(p)
    add_scene_arguments(p)
    p.epilog = "--size is the initial window size."


def run(args: argparse.Namespace) -> int:
    from ..imageio.write import image_format
    from ..present.app import Materials, ViewOptions, run_view

    if args.screenshot is not None:
        image_format(args.screenshot, "--screenshot")
        check_writable(args.screenshot, "--screenshot")
    if not args.screenshot_dir.is_dir():
        raise UsageError(
            f"bad value --screenshot-dir {args.screenshot_dir}: expected an existing folder"
        )
    if args.grid and args.shown != "image":
        raise UsageError(
            f"bad value --pass {args.shown} with --grid: a pass is one render's; expected no "
            "--grid (G shows the grid of the image)"
        )
    names, start, first = material_choices(args)
    opts = ViewOptions(
        size=tuple(args.size) if args.size is not None else (800, 600),
        device=args.device,
        validate=args.validate,
        vsync=args.vsync,
        max_frames=args.max_frames if args.max_frames is not None or args.screenshot is None else 1,
        screenshot=args.screenshot,
        screenshot_dir=args.screenshot_dir,
        screenshot_source=args.screenshot_source,
        grid=args.grid,
        shown=args.shown,
    )
    return run_view(opts, Materials(names, start, first, given_scene(args)))
