"""`vkparallax animate -o OUT`: a clip (a preset or keyframes) rendered to MP4/WebM/GIF/WebP/
APNG or a folder of PNGs, with every scene, material, method and device flag of `render`.
This module only parses and calls vkparallax.animate; docs/animate.md tells the whole story."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .. import signals
from ..errors import UsageError
from .common import (
    add_device_arguments,
    add_scene_arguments,
    finite_float,
    given_scene,
    integer,
    material_from_args,
    positive_int,
)

NAME = "animate"
HELP = "render a clip (presets: modes, orbit, light, height, steps, methods; or keyframes) to video"
DEFAULT_PRESET = "orbit"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from ..animate.presets import PRESETS
    from ..animate.writers import ENCODER_PRESETS

    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUT",
        help="clip.mp4 (H.264), .webm (VP9), .gif, .webp, .png/.apng (animated), or a folder "
        "(frames/ or a name without extension) of numbered PNGs",
    )
    g = p.add_argument_group("clip")
    g.add_argument(
        "--preset",
        choices=tuple(PRESETS),
        default=None,
        help="what moves: "
        + "; ".join(f"{n}: {pr.help}" for n, pr in PRESETS.items())
        + f" (default: {DEFAULT_PRESET}, unless --keyframes)",
    )
    g.add_argument(
        "--keyframes",
        type=Path,
        default=None,
        metavar="FILE",
        help="a TOML/JSON keyframe file: scene fields at times (docs/animate.md)",
    )
    g.add_argument("--fps", type=finite_float, default=30.0, metavar="F", help="frames per second")
    g.add_argument(
        "--duration",
        type=finite_float,
        default=None,
        metavar="SECONDS",
        help="clip length (default: the preset's, or up to the last keyframe)",
    )
    g.add_argument("--frames", type=positive_int, default=None, metavar="N", help="frame count")
    g.add_argument(
        "--turns",
        type=finite_float,
        default=None,
        metavar="T",
        help="orbit/light: turns over the clip (default 1); modes: the camera's (0.25); "
        "height: up-and-down cycles (1)",
    )
    g.add_argument(
        "--caption",
        default="auto",
        metavar="TEXT|auto|none",
        help="auto: the preset's or keyframes' captions; none; or TEXT on every frame, with "
        "{frame} {time} {ms} {step} and scene fields ({mode}, {method}, {height_scale:.3f})",
    )
    e = p.add_argument_group("encoding")
    e.add_argument(
        "--crf",
        type=integer,
        default=None,
        metavar="N",
        help=".mp4/.webm constant rate factor: lower is better and larger (default 18 for "
        "H.264, 24 for VP9)",
    )
    e.add_argument(
        "--quality",
        type=finite_float,
        default=None,
        metavar="Q",
        help=".webp: lossy WebP of quality 0..100 (default: lossless, exact)",
    )
    e.add_argument(
        "--encoder-preset",
        choices=ENCODER_PRESETS,
        default=None,
        metavar="NAME",
        help="x264 speed vs size: "
        + ", ".join(ENCODER_PRESETS)
        + " (default ultrafast: the fastest, ~2.5x the size of medium; VP9: "
        "cpu-used 8..0)",
    )
    e.add_argument(
        "--resume",
        action="store_true",
        help="a frames folder: keep the frames already there, render the rest",
    )
    e.add_argument("--quiet", action="store_true", help="no progress bar and no summary line")
    p.add_argument(
        "--backend",
        choices=("vulkan", "reference"),
        default="vulkan",
        help="vulkan: the compute shader; reference: the numpy renderer of SPEC.md (slow)",
    )
    add_device_arguments(p)
    add_scene_arguments(p)


def build_timeline(args: argparse.Namespace, material: object) -> object:
    """The clip the flags ask for, captions applied, every frame validated."""
    from ..animate import keyframe_timeline, load_keyframes, preset
    from ..animate.timeline import check_template
    from ..scene import resolve

    base = resolve(given_scene(args), material)
    timing = {"fps": args.fps, "frames": args.frames, "duration": args.duration}
    if args.keyframes is not None:
        if args.preset is not None:
            raise UsageError("give --preset or --keyframes, not both")
        if args.turns is not None:
            raise UsageError("--turns belongs to a preset; keyframes say where the camera goes")
        tl = keyframe_timeline(load_keyframes(args.keyframes), base, **timing)
    else:
        name = args.preset or DEFAULT_PRESET
        tl = preset(name, base, turns=args.turns, material=material, **timing)
    cap = args.caption
    if cap == "none":
        return tl.with_captions(None)
    if cap != "auto":
        return tl.with_captions(check_template(cap))
    return tl


def run(args: argparse.Namespace) -> int:
    from ..animate import Encoding, animate, plan
    from ..animate.timeline import check_fps
    from ..animate.writers import kind_of

    kind_of(args.output)  # an unknown extension fails before anything loads
    check_fps(args.fps)
    encoding = Encoding(args.crf, args.quality, args.encoder_preset)
    material = material_from_args(args)
    tl = build_timeline(args, material)
    sink, todo = plan(tl, args.output, encoding, resume=args.resume)
    result = animate(
        tl,
        material,
        args.output,
        planned=(sink, todo),
        device=args.device,
        validate=args.validate,
        backend=args.backend,
        quiet=args.quiet,
    )
    out, total = args.output, len(tl)
    kept = total - len(todo)
    if result.stopped is not None:
        what = signals.name(result.stopped)
        if result.frames == 0 and kept == 0:
            print(f"vkparallax: {what}: no frame was finished, nothing written", file=sys.stderr)
        elif sink.kind == "folder":
            print(
                f"vkparallax: {what}: {kept + result.frames} of {total} frames in {out} "
                f"({result.frames} written now; --resume continues)",
                file=sys.stderr,
            )
        else:
            print(
                f"vkparallax: {what}: wrote {result.frames} of {total} frames to {out} "
                f"({result.frames / tl.fps:.2f} s of {tl.duration:.2f} s)",
                file=sys.stderr,
            )
        return signals.exit_code(result.stopped)
    if not args.quiet:
        w, h = tl.size
        done = f"{total} frames" if not kept else f"{total} frames ({kept} kept, {len(todo)} new)"
        rate = f", {result.fps:.1f} frames/s" if result.rendered else ""
        print(
            f"wrote {out}: {done}, {tl.duration:.2f} s at {tl.fps:g} fps, {w}x{h}, "
            f"{sink.description}{rate}"
        )
    return 0
