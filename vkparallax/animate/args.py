"""The flags of a clip and the Timeline they make: shared by `vkparallax animate` (cli/animate)
and by the animate jobs of a batch jobs file (vkparallax.batch), which parse a job's keys with
this same table -- so a batch clip takes exactly `animate`'s flags, with the same names,
defaults and one-line errors, and becomes the same Timeline (`build_timeline`).

Outside the CLI on purpose: only vkparallax.cli may import vkparallax.cli."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import UsageError
from ..flags import add_scene_arguments, finite_float, given_scene, integer, positive_int
from ..scene import resolve
from . import keyframe_timeline, load_keyframes, preset
from .presets import PRESETS
from .sink import Encoding
from .timeline import Timeline, check_template
from .video import ENCODER_PRESETS

if TYPE_CHECKING:
    from ..textures.material import Material

DEFAULT_PRESET = "orbit"


def add_clip_arguments(p: argparse.ArgumentParser) -> None:
    """What moves and for how long: --preset, --keyframes, --fps, --duration, --frames,
    --turns, --caption."""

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


def add_encoding_arguments(p: argparse.ArgumentParser) -> argparse._ArgumentGroup:
    """--crf, --quality, --encoder-preset (the group, for the CLI's own additions)."""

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
    return e


def add_backend_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--backend",
        choices=("vulkan", "reference"),
        default="vulkan",
        help="vulkan: the compute shader; reference: the numpy renderer of docs/spec.md (slow)",
    )


def add_job_arguments(p: argparse.ArgumentParser) -> None:
    """Every flag of a clip but its output, the device and the run's own switches (--resume,
    --quiet): what an animate job of a batch jobs file takes."""
    add_clip_arguments(p)
    add_encoding_arguments(p)
    add_backend_argument(p)
    add_scene_arguments(p)


def encoding_of(args: argparse.Namespace) -> Encoding:
    return Encoding(args.crf, args.quality, args.encoder_preset)


def build_timeline(args: argparse.Namespace, material: Material) -> Timeline:
    """The clip the flags ask for, captions applied, every frame validated."""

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
