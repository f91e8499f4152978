"""`vkparallax render`: one scene to an image file (or the four modes as a 2x2 grid)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import UsageError
from .common import add_device_arguments, add_scene_arguments, material_from_args, scene_from_args

NAME = "render"
HELP = "render a scene to a PNG (Vulkan compute, or the numpy reference)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "-o",
        "--output",
        type=Path,
        required=True,
        metavar="OUT.png",
        help="output image (written atomically)",
    )
    p.add_argument(
        "--grid",
        action="store_true",
        help="the four modes 0-3 in one labelled 2x2 image (each cell --size)",
    )
    p.add_argument(
        "--backend",
        choices=("vulkan", "reference"),
        default="vulkan",
        help="vulkan: the compute shader; reference: the numpy renderer of SPEC.md",
    )
    add_device_arguments(p)
    add_scene_arguments(p)


def render_images(args: argparse.Namespace, scenes: list) -> list:
    """Render each scene with the chosen backend; returns (H, W, 4) uint8 arrays."""
    material = args._material
    if args.backend == "reference":
        from .. import reference

        return [
            reference.render(s, material, method=args.method, progress=None).image for s in scenes
        ]
    from ..renderer import Renderer

    with Renderer(args.device, validate=args.validate) as r:
        return [r.render(s, material) for s in scenes]


def run(args: argparse.Namespace) -> int:
    from ..imageio import grid, save_image
    from ..scene import METHODS

    if args.backend == "vulkan" and args.method not in METHODS:
        raise UsageError(f"--method {args.method} is only available with --backend reference")
    args._material = material = material_from_args(args)
    scene = scene_from_args(args, material.defaults)
    if args.grid:
        images = render_images(args, [scene.replace(mode=m) for m in range(4)])
        save_image(grid(dict(enumerate(images))), args.output)
    else:
        save_image(render_images(args, [scene])[0], args.output)
    print(f"wrote {args.output}")
    return 0
