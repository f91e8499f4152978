"""`vkparallax render`: one scene to an image file (or the four modes as a 2x2 grid)."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import UsageError
from .common import (
    add_device_arguments,
    add_render_options,
    add_scene_arguments,
    given_scene,
    material_from_args,
)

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
    add_render_options(p)
    add_device_arguments(p)
    add_scene_arguments(p)


def run(args: argparse.Namespace) -> int:
    from ..backends import image_of, render_scenes
    from ..output import Outputs, depth_writer, grid, image_format, image_writer
    from ..scene import height_scale_of, resolve

    with Outputs() as out:
        out.add(args.output, "--output")
        image_format(args.output)
        if args.depth_out is not None:
            if args.grid:
                raise UsageError("--depth-out writes one render's depth: expected no --grid")
            if args.depth_out.suffix.lower() not in (".png", ".npy"):
                raise UsageError(
                    f"bad value --depth-out {args.depth_out}: expected a .png or .npy file name"
                )
            out.add(args.depth_out, "--depth-out")
        material = material_from_args(args)
        scene = resolve(given_scene(args), material)
        scenes = [scene.replace(mode=m) for m in range(4)] if args.grid else [scene]
        results = render_scenes(
            scenes,
            material,
            backend=args.backend,
            device=args.device,
            validate=args.validate,
            hits=args.depth_out is not None,
        )
        images = [image_of(h) for h in results]
        image = grid(dict(enumerate(images))) if args.grid else images[0]
        out.write(args.output, image_writer(image, args.output))
        if args.depth_out is not None:
            hs = height_scale_of(scene, material)
            out.write(args.depth_out, depth_writer(results[0].depth, hs, args.depth_out))
    if args.depth_out is not None:
        print(f"wrote {args.depth_out}")
    print(f"wrote {args.output}")
    return 0
