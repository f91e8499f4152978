"""Where frames go, chosen by the output name: a video or animated image file, or a folder of
numbered PNGs; every setting checked before the first frame (`make_sink`). The sinks: the base
in sink.py (prepare on a pool, run on the writer thread), video.py (PyAV), images.py (Pillow).

| name                | stored as                                            | exact? |
|---------------------|------------------------------------------------------|--------|
| .mp4                | H.264 (libx264) yuv420p, BT.709, +faststart (PyAV)   | no: --crf |
| .webm               | VP9 (libvpx-vp9) yuv420p (PyAV), where FFmpeg has it | no: --crf |
| .webp               | animated WebP (libwebp via PyAV), lossless; --quality Q: lossy | yes |
| .gif                | GIF (FFmpeg's muxer), a Pillow palette per frame     | no (256 colours) |
| .png / .apng        | animated PNG (Pillow)                                | yes |
| folder (or no ext.) | frame_00000.png, ... (RGBA, as `render` writes)      | yes |
| folder, FrameFormat | frame_00000.exr (radiance) or 16-bit .png, as render | yes |

Frame counts are exact: Pillow's GIF and WebP writers merge identical consecutive frames and
have no switch for it, so those go through FFmpeg's muxers (one frame per frame) with Pillow
making the GIF palette; for APNG Pillow merges only frames of equal blend op, so frames
alternate between two blend ops that give the same pixels on opaque frames.

A file is written to a temp file and renamed when it is complete (`output.atomic_write`); the
end of the frames -- all of them, or the ones done when a run was interrupted -- finishes the
container (encoder flushed), so the file plays; a failure removes it. Each folder frame is
atomic; a failed run removes the frames it wrote."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import UsageError
from ..extras import require
from ..output import check_writable
from .images import PNG_LEVEL, ApngSink, FolderSink, FrameFormat
from .sink import Encoding, NoFrames, Sink
from .video import (
    CODECS,
    CRF_MAX,
    DEFAULT_CRF,
    DEFAULT_ENCODER_PRESET,
    ENCODER_PRESETS,
    NEEDS_AV,
    VideoSink,
)

__all__ = [
    "CODECS",
    "CRF_MAX",
    "DEFAULT_CRF",
    "DEFAULT_ENCODER_PRESET",
    "ENCODER_PRESETS",
    "PNG_LEVEL",
    "ApngSink",
    "Encoding",
    "FolderSink",
    "FrameFormat",
    "NoFrames",
    "Sink",
    "VideoSink",
    "check_encoding",
    "kind_of",
    "make_sink",
]

VIDEO = {".mp4": "mp4", ".webm": "webm", ".gif": "gif", ".webp": "webp"}
PILLOW = {".png": "apng", ".apng": "apng"}
KINDS = ("mp4", "webm", "gif", "webp", "apng", "folder")

GIF_FPS_MAX = 50.0


def kind_of(path: str | Path) -> str:
    """The sink an output name asks for: by extension, or 'folder' for a name ending in a
    separator, an existing folder or a name without extension."""
    text = os.fspath(path)
    p = Path(text)
    if text.endswith(("/", os.sep)) or p.is_dir() or not p.suffix:
        return "folder"
    suffix = p.suffix.lower()
    if suffix in VIDEO:
        return VIDEO[suffix]
    if suffix in PILLOW:
        return PILLOW[suffix]
    raise UsageError(
        f"bad value --output {text}: expected .mp4, .webm, .gif, .webp, .png/.apng, or a "
        "folder (a name ending in / or without extension) for numbered PNGs"
    )


def codec_available(name: str) -> bool:
    av = require("av", NEEDS_AV)

    try:
        av.codec.Codec(name, "w")
    except Exception:  # av.codec.codec.UnknownCodecError and friends
        return False
    return True


def make_sink(
    path: str | Path,
    size: tuple[int, int],
    fps: float,
    encoding: Encoding | None = None,
    *,
    total: int | None = None,
    timestamps: bool = False,
    frames: FrameFormat | None = None,
) -> Sink:
    """The sink for `path`, every setting checked before any frame is made (UsageError).
    `total`: the planned frame count (folder names' digits); `timestamps`: frames carry their
    own time (variable frame rate, mp4 only: the view window's recording); `frames`: what a
    folder's frames hold (EXR, 16-bit PNG; a folder only)."""
    kind = kind_of(path)
    encoding = encoding or Encoding()
    check_encoding(kind, encoding, size, fps)
    check_frame_format(kind, frames)
    if kind == "folder":
        return FolderSink(Path(path), size, total or 1, frames=frames)
    real = check_writable(Path(path), "--output")
    if kind == "apng":
        return ApngSink(real, size, fps)
    return VideoSink(kind, real, size, fps, encoding, timestamps=timestamps)


def check_frame_format(kind: str, frames: FrameFormat | None) -> None:
    """UsageError for EXR or 16-bit frames asked of anything but a folder (a video or an
    animated image holds 8-bit frames)."""
    if frames is not None and frames != FrameFormat() and kind != "folder":
        what = "--frame-format exr" if frames.kind == "exr" else "--bit-depth 16"
        raise UsageError(
            f"{what} writes a folder of frames, not a {kind} file: expected an output "
            "folder (frames/ or a name without extension)"
        )


def check_encoding(kind: str, enc: Encoding, size: tuple[int, int], fps: float) -> None:
    """UsageError unless the settings fit the output kind, size and rate (what `make_sink`
    checks, without touching the file system: batch checks its clips before folders exist)."""
    w, h = size
    if enc.crf is not None:
        if kind not in CRF_MAX:
            raise UsageError(f"--crf applies to .mp4 and .webm, not {kind}")
        if isinstance(enc.crf, bool) or not isinstance(enc.crf, int):
            raise UsageError(f"bad value --crf {enc.crf!r}: expected an integer")
        if not 0 <= enc.crf <= CRF_MAX[kind]:
            raise UsageError(f"bad value --crf {enc.crf}: expected 0..{CRF_MAX[kind]} for {kind}")
    if enc.quality is not None:
        if kind != "webp":
            raise UsageError(
                f"--quality applies to .webp (lossy WebP), not {kind}"
                + (" (use --crf)" if kind in CRF_MAX else "")
            )
        if not 0 <= enc.quality <= 100:
            raise UsageError(f"bad value --quality {enc.quality:g}: expected 0..100")
    if enc.encoder_preset is not None:
        if kind not in CRF_MAX:
            raise UsageError(f"--encoder-preset applies to .mp4 and .webm, not {kind}")
        if enc.encoder_preset not in ENCODER_PRESETS:
            raise UsageError(
                f"bad value --encoder-preset {enc.encoder_preset!r}: expected one of "
                + ", ".join(ENCODER_PRESETS)
            )
    if kind == "mp4" and (w % 2 or h % 2):
        even = f"{w + w % 2}x{h + h % 2}"
        raise UsageError(
            f"bad value --size {w}x{h}: .mp4 (H.264, yuv420p, what browsers play) needs an even "
            f"width and height, e.g. {even}"
        )
    if kind == "gif" and fps > GIF_FPS_MAX:
        raise UsageError(
            f"bad value --fps {fps:g}: GIF delays are 1/100 s and browsers slow down shorter "
            f"ones; expected at most {GIF_FPS_MAX:g} for .gif"
        )
    if kind in CODECS and not codec_available(CODECS[kind]):
        raise UsageError(
            f"cannot write .{kind}: this FFmpeg (PyAV {_av_version()}) has no {CODECS[kind]} "
            "encoder; use .mp4 or a folder of PNGs"
        )


def _av_version() -> str:
    av = require("av", NEEDS_AV)

    return av.__version__
