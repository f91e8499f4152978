"""`vkparallax render`: one scene to an image file (or the four modes as a 2x2 grid)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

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
    p.add_argument(
        "--depth-out",
        type=Path,
        default=None,
        metavar="FILE",
        help="also write the hit's depth per pixel: FILE.npy (float32, UV units, NaN off the "
        "quad) or FILE.png (16-bit grey, depth / height_scale * 65534, 65535 off the quad)",
    )
    add_device_arguments(p)
    add_scene_arguments(p)


def render_hits(args: argparse.Namespace, scenes: list) -> list:
    """Render each scene with the chosen backend; returns Hits (image, uv, depth, mask)."""
    material = args._material
    if args.backend == "reference":
        from .. import reference

        return [reference.render(s, material, method=args.method, progress=None) for s in scenes]
    from ..renderer import Renderer

    with Renderer(args.device, validate=args.validate) as r:
        return [r.render_hits(s, material) for s in scenes]


def render_images(args: argparse.Namespace, scenes: list) -> list:
    """Render each scene with the chosen backend; returns (H, W, 4) uint8 arrays."""
    if args.backend == "vulkan":
        from ..renderer import Renderer

        with Renderer(args.device, validate=args.validate) as r:
            return [r.render(s, args._material) for s in scenes]
    return [h.image for h in render_hits(args, scenes)]


DEPTH_PNG_MAX = 65534
"""16-bit depth PNG: depth / height_scale * DEPTH_PNG_MAX; 65535 marks pixels off the quad."""


def save_depth(depth: np.ndarray, height_scale: float, path: Path) -> None:
    """Write per-pixel depth (H, W) float, UV units, NaN off the quad: .npy as is (float32),
    .png as 16-bit grey normalised by height_scale (atomically)."""
    from PIL import Image

    from .common import atomic_write

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == ".npy":
        atomic_write(path, lambda tmp: np.save(tmp, depth.astype(np.float32)))
        return
    if suffix != ".png":
        raise UsageError(f"bad value --depth-out {path}: expected a .png or .npy file name")
    scale = DEPTH_PNG_MAX / height_scale if height_scale > 0 else 0.0
    with np.errstate(invalid="ignore"):
        q = np.clip(np.rint(np.nan_to_num(depth, nan=0.0) * scale), 0, DEPTH_PNG_MAX)
    q = np.where(np.isfinite(depth), q, 65535).astype(np.uint16)
    atomic_write(path, lambda tmp: Image.fromarray(q).save(tmp, format="PNG"))


def run(args: argparse.Namespace) -> int:
    from ..imageio import grid, save_image

    if args.depth_out is not None:
        if args.grid:
            raise UsageError("--depth-out writes one render's depth: expected no --grid")
        if args.depth_out.suffix.lower() not in (".png", ".npy"):
            raise UsageError(
                f"bad value --depth-out {args.depth_out}: expected a .png or .npy file name"
            )
    args._material = material = material_from_args(args)
    scene = scene_from_args(args, material.defaults)
    if args.grid:
        images = render_images(args, [scene.replace(mode=m) for m in range(4)])
        save_image(grid(dict(enumerate(images))), args.output)
    elif args.depth_out is not None:
        hits = render_hits(args, [scene])[0]
        save_image(hits.image, args.output)
        hs = material.height_scale if scene.height_scale is None else scene.height_scale
        save_depth(hits.depth, float(hs), args.depth_out)
        print(f"wrote {args.depth_out}")
    else:
        save_image(render_images(args, [scene])[0], args.output)
    print(f"wrote {args.output}")
    return 0
