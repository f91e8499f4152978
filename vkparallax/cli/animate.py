"""`vkparallax animate -o OUT`: a clip (a preset or keyframes) rendered to MP4/WebM/GIF/WebP/
APNG or a folder of PNGs, with every scene, material, method and device flag of `render`.
This module only parses and calls vkparallax.animate (its flags and Timeline are
vkparallax.animate.args, shared with batch animate jobs); docs/animate.md tells the whole story."""

from __future__ import annotations

import argparse
import sys

from .. import signals, status
from ..animate import animate, plan
from ..animate.args import (
    DEFAULT_PRESET,
    add_backend_argument,
    add_clip_arguments,
    add_encoding_arguments,
    build_timeline,
    encoding_of,
)
from ..animate.images import FRAME_FORMATS, FrameFormat
from ..animate.timeline import check_fps
from ..animate.writers import kind_of
from ..errors import UsageError
from ..flags import passes_arg
from ..imageio.exr import EXR_TYPES
from ..imageio.write import BIT_DEPTHS
from .common import add_device_arguments, add_scene_arguments, material_from_args

NAME = "animate"
HELP = "render a clip (presets: modes, orbit, light, height, steps, methods; or keyframes) to video"
OUTPUT = (
    "Output: the clip or frames folder named by -o (with --passes also the pass files beside "
    "it), nothing on stdout; the progress bar and the summary line ('wrote OUT: ...') go to "
    "stderr (-q: neither)."
)
__all__ = ["DEFAULT_PRESET", "HELP", "NAME", "OUTPUT", "add_arguments", "build_timeline", "run"]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "-o",
        "--output",
        required=True,
        metavar="OUT",
        help="clip.mp4 (H.264), .webm (VP9), .gif, .webp, .png/.apng (animated), or a folder "
        "(frames/ or a name without extension) of numbered PNGs (or EXRs: --frame-format)",
    )
    add_clip_arguments(p)
    e = add_encoding_arguments(p)
    e.add_argument(
        "--resume",
        action="store_true",
        help="a frames folder: keep the frames already there, render the rest",
    )
    e.add_argument(
        "--frame-format",
        choices=FRAME_FORMATS,
        default="png",
        help="a frames folder's files: png (RGBA, 8 or --bit-depth 16) or exr (the linear "
        "radiance before --exposure and --tonemap, as render -o x.exr); not captioned",
    )
    e.add_argument(
        "--bit-depth",
        type=int,
        choices=BIT_DEPTHS,
        default=8,
        help="bits per channel of a folder's PNG frames (16: the display transform kept at "
        "16 bits, as render --bit-depth 16)",
    )
    e.add_argument(
        "--exr-type",
        choices=EXR_TYPES,
        default=None,
        help="EXR frames' channels: half (16-bit, default) or float (32-bit)",
    )
    e.add_argument(
        "--passes",
        type=passes_arg,
        default=(),
        metavar="LIST",
        help="also write render passes (albedo, normal, depth, ao, occlusion or all; "
        "docs/spec.md §7.7) of every frame, rendered one frame at a time: a PNG folder's "
        "frame_00000.normal.png, ... beside each frame (as render names them), an EXR "
        "folder's frames' layers, or for a clip file one more of its kind per pass "
        "(clip.normal.mp4, ...: the pass as an opaque 8-bit picture, depth grey 0..height "
        "scale, white off the surface) (default: none)",
    )
    add_backend_argument(p)
    add_device_arguments(p)
    add_scene_arguments(p)


def frame_format_of(args: argparse.Namespace) -> FrameFormat:
    """The folder frames' format from --frame-format, --bit-depth, --exr-type (UsageError
    for a combination that means nothing: --exr-type on PNG frames, a caption text on
    frames made from the radiance)."""
    if args.exr_type is not None and args.frame_format != "exr":
        raise UsageError("--exr-type applies to EXR frames: expected --frame-format exr")
    fmt = FrameFormat(args.frame_format, args.bit_depth, args.exr_type or "half")
    if fmt.radiance and args.caption not in ("auto", "none"):
        raise UsageError(
            f"{fmt.description} hold the render as `render` writes it, without captions: "
            "expected no --caption TEXT"
        )
    return fmt


def run(args: argparse.Namespace) -> int:
    kind_of(args.output)  # an unknown extension fails before anything loads
    check_fps(args.fps)
    encoding = encoding_of(args)
    frames = frame_format_of(args)
    material = material_from_args(args)
    tl = build_timeline(args, material)
    sink, todo = plan(
        tl, args.output, encoding, resume=args.resume, frames=frames, passes=args.passes
    )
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
    if not status.quiet():
        w, h = tl.size
        done = f"{total} frames" if not kept else f"{total} frames ({kept} kept, {len(todo)} new)"
        rate = f", {result.fps:.1f} frames/s" if result.rendered else ""
        status.status(
            f"wrote {out}: {done}, {tl.duration:.2f} s at {tl.fps:g} fps, {w}x{h}, "
            f"{sink.description}{rate}"
        )
    return 0
