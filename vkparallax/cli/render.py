"""`vkparallax render`: one scene to an image file (or the four modes as a 2x2 grid)."""

from __future__ import annotations

import argparse
import contextlib
import time
from typing import TYPE_CHECKING

from .. import status
from ..errors import UsageError
from ..flags import encoding_of
from ..hits import Hits
from ..output import (
    Outputs,
    check_stdout,
    file_arg,
    frame_writer,
    grid,
    is_stdout,
    write_stdout,
)
from ..scene import DEFAULTS, MAX_SIZE, height_scale_of, resolve
from ..textures.sets import DATA_MAPS, material_files
from .common import (
    add_device_arguments,
    add_render_options,
    add_scene_arguments,
    given_scene,
    material_from_args,
)

if TYPE_CHECKING:
    from collections.abc import Callable
    from pathlib import Path

    from ..scene import Scene
    from ..textures.material import Material

NAME = "render"
HELP = "render a scene to a PNG or EXR (Vulkan compute, or the numpy reference)"
OUTPUT = (
    "Output: the image goes to --output (with -o -, to stdout as PNG and nothing else goes "
    "there); 'wrote FILE' lines go to stderr (-q: none; -v: also the device and the time)."
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "-o",
        "--output",
        type=file_arg,
        required=True,
        metavar="OUT.png|-",
        help="output image, written atomically; its extension picks the format "
        "(.png, .jpg, .webp, ..., .exr: linear radiance before --exposure and --tonemap); - "
        "writes the PNG to stdout",
    )
    add_render_options(p)
    add_device_arguments(p)
    add_scene_arguments(p)


def run(args: argparse.Namespace) -> int:
    from ..backends import image_of, render_scenes
    from ..imageio.write import check_output, depth_writer, image_writer, needs_radiance
    from ..passes import check_passes, exr_channels, pass_paths, png_writer

    to_stdout = is_stdout(args.output)
    with Outputs() as out:
        if to_stdout:
            check_stdout()
        else:
            out.add(args.output, "--output")
        check_output(args.output, args.bit_depth)
        radiance = needs_radiance(args.output, args.bit_depth)
        if radiance and args.grid:
            raise UsageError(
                f"--grid writes an 8-bit labelled image: expected no --grid with {args.output}"
                + (" (.exr)" if args.bit_depth == 8 else " and --bit-depth 16")
            )
        if args.depth_out is not None:
            if args.grid:
                raise UsageError("--depth-out writes one render's depth: expected no --grid")
            if args.depth_out.suffix.lower() not in (".png", ".npy"):
                raise UsageError(
                    f"bad value --depth-out {args.depth_out}: expected a .png or .npy file name"
                )
            out.add(args.depth_out, "--depth-out")
        check_passes(args.passes, args.output, grid=args.grid)
        beside = pass_paths(args.output, args.passes)  # (an .exr: its layers instead)
        for name, path in beside.items():
            out.add(path, f"--passes {name}")
        check_size(args)
        material = material_from_args(args)
        scene = resolve(given_scene(args), material)
        status.detail(describe(scene, material))
        scenes = [scene.replace(mode=m) for m in range(4)] if args.grid else [scene]
        t0 = time.perf_counter()
        with contextlib.ExitStack() as stack:
            renderer, where = None, "the numpy reference"
            if args.backend == "vulkan":
                from ..render import Renderer, RenderOptions

                # A command's handful of frames: the split dispatches' own pipelines (each
                # ~0.2 s to create on lavapipe) cost more than the few ms a frame they save.
                # Not for the linear radiance (.exr, 16-bit PNG): the level-0 views and the
                # mip chain at LOD 0 round alike in 8 bits, not always in float, and a float
                # image must be the bytes batch and animate write (they keep the splits).
                one_off = RenderOptions(split_magnified=False, split_bands=False)
                split = RenderOptions() if radiance else one_off
                renderer = stack.enter_context(
                    Renderer(args.device, validate=args.validate, options=split)
                )
                where = f"device {renderer.device_name} (--device {args.device})"
                status.detail(f"{where}, opened in {time.perf_counter() - t0:.3f} s")
            t1 = time.perf_counter()
            results = render_scenes(
                scenes,
                material,
                backend=args.backend,
                hits=args.depth_out is not None,
                renderer=renderer,
                radiance=radiance,
                passes=bool(args.passes),
            )
        status.detail(
            f"rendered {len(scenes)} image(s) of {scene.width}x{scene.height} on {where} in "
            f"{time.perf_counter() - t1:.3f} s"
        )
        first = results[0]
        write: Callable[[Path], None]
        if args.grid:
            cells = grid(dict(enumerate(image_of(h) for h in results)))
            write = image_writer(cells, args.output, encoding_of(args))
        else:  # by extension: .exr the linear radiance, 16-bit PNG, else 8 bits (spec §7)
            bits, exr = args.bit_depth, args.exr_type
            layers = None
            if args.passes:
                assert isinstance(first, Hits)  # render_scenes(passes=True) gives Hits
                layers = exr_channels(first.passes, args.passes)
            write = frame_writer(
                first,
                scene,
                args.output,
                bit_depth=bits,
                exr_type=exr,
                encoding=encoding_of(args),
                layers=layers,
            )
        if not to_stdout:
            out.write(args.output, write)
        if args.depth_out is not None:
            assert isinstance(first, Hits)  # render_scenes(hits=True) gives Hits
            hs = height_scale_of(scene, material)
            out.write(args.depth_out, depth_writer(first.depth, hs, args.depth_out))
        if beside:  # (after the image: a failure on the way leaves nothing, Outputs)
            assert isinstance(first, Hits) and first.passes is not None  # (passes=True)
            hs, pbr = height_scale_of(scene, material), scene.shading_model.physical
            for name, path in beside.items():
                write_pass = png_writer(
                    name,
                    first.passes,
                    pbr=pbr,
                    height_scale=hs,
                    bit_depth=args.bit_depth,
                    encoding=encoding_of(args),
                )
                out.write(path, write_pass)
    if to_stdout:
        write_stdout(write)
    if args.depth_out is not None:
        status.status(f"wrote {args.depth_out}")
    for path in beside.values():
        status.status(f"wrote {path}")
    if not to_stdout:
        status.status(f"wrote {args.output}")
    return 0


def describe(scene: Scene, material: Material) -> str:
    """The -v line naming what is drawn: the material, whether it tiles, the silhouette."""
    tiles = getattr(material, "tiles", True)
    return (
        f"material {getattr(material, 'name', '?')!r} ({'tiles' if tiles else 'does not tile'}), "
        f"silhouette {'on' if getattr(scene, 'silhouette', False) else 'off'}"
    )


def check_size(args: argparse.Namespace) -> None:
    """Refuse, before loading or rendering anything, a render that cannot fit: a --grid
    image over MAX_SIZE pixels a side, or more memory than is available (vkparallax.budget;
    docs/textures.md, "Large textures and memory")."""
    from .. import budget

    w, h = args.size or (DEFAULTS["width"], DEFAULTS["height"])
    assert isinstance(w, int) and isinstance(h, int)  # (argtypes.size, the Scene's rule)
    files = {"color": args.color, "normal": args.normal, "height": args.height}
    named = " ".join(f"--{k} {v}" for k, v in files.items() if v is not None)
    if not named and args.material is not None:
        files, named = material_files(args.material), f"--material {args.material}"
    grid = " --grid" if args.grid else ""
    est = budget.Estimate(f"render --size {w}x{h}{grid} {named}".strip())
    est.add("base", budget.BASE)
    budget.material_estimate(
        est,
        files.get("color"),
        files.get("normal"),
        files.get("height"),
        device=args.backend == "vulkan",
    )
    if args.shading != "lab":  # (read only when a render samples them: pbr, or its default)
        budget.data_maps_estimate(est, [f for k, f in files.items() if k in DATA_MAPS])
    hits = args.depth_out is not None or bool(args.passes)
    budget.render_estimate(est, w, h, grid=args.grid, backend=args.backend, hits=hits)
    if args.passes:  # the pass buffer, its readback and the layers (passes.py)
        est.add("--passes", w * h * budget.PASSES_BYTES_PER_PIXEL)
    if args.grid and 2 * max(w, h) > MAX_SIZE:
        have, where = budget.available()
        raise UsageError(
            f"bad value --size {w}x{h} with --grid: the grid image would be {2 * w}x{2 * h} "
            f"pixels, more than {MAX_SIZE} a side (--size up to {MAX_SIZE // 2}x"
            f"{MAX_SIZE // 2} with --grid), and need {est.describe()} "
            f"({budget.gb(have)} available, {where})"
        )
    budget.check(est)
