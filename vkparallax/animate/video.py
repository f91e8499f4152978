"""MP4 (H.264), WebM (VP9), animated WebP and GIF through PyAV (FFmpeg ships in its wheel).

GIF and WebP go through FFmpeg's muxers rather than Pillow's writers because those merge
identical consecutive frames into one and have no switch for it (libwebp's animation encoder
does it even with every frame a key frame): here every frame is a frame. Pillow still picks
each GIF frame's palette."""

from __future__ import annotations

from collections.abc import Iterator
from fractions import Fraction
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np
from PIL import Image

from ..errors import VkParallaxError
from ..extras import require
from ..output import atomic_write
from .sink import Encoding, NoFrames, Sink, as_rgba

if TYPE_CHECKING:
    import av
    import av.container
    import av.video.stream

NEEDS_AV = "video output (.mp4, .webm, .gif, .webp)"
"""What needs PyAV, the 'video' extra (.apng and PNG folders do not)."""

CODECS = {"mp4": "libx264", "webm": "libvpx-vp9", "gif": "gif", "webp": "libwebp"}
ENCODER_PRESETS = (
    "ultrafast",
    "superfast",
    "veryfast",
    "faster",
    "fast",
    "medium",
    "slow",
    "slower",
    "veryslow",
)
"""--encoder-preset: x264's speed/size trade-off names; VP9 maps them to cpu-used 8..0."""
DEFAULT_CRF = {"mp4": 18, "webm": 24}
CRF_MAX = {"mp4": 51, "webm": 63}
DEFAULT_ENCODER_PRESET = "ultrafast"
"""On lavapipe the encoder competes with the renderer for the same cores: its CPU per frame
(tools/figures/animate_bench.py, encode-only) is 16% of the renderer's at 800x600 and 24% at 1080p
with ultrafast, 47% and 70% with veryfast. ultrafast files are ~2.5x larger than veryfast's
at the same crf (and no worse: a little higher PSNR); --encoder-preset medium for small
files."""


class VideoSink(Sink["av.VideoFrame"]):
    """mp4 / webm / gif / webp through PyAV (FFmpeg in its wheel)."""

    def __init__(
        self,
        kind: str,
        path: Path,
        size: tuple[int, int],
        fps: float,
        encoding: Encoding,
        *,
        timestamps: bool = False,
    ) -> None:
        super().__init__(path, size)
        self.kind, self.fps, self.encoding, self.timestamps = kind, fps, encoding, timestamps
        self.crf = encoding.crf if encoding.crf is not None else DEFAULT_CRF.get(kind)
        self.speed = encoding.encoder_preset or DEFAULT_ENCODER_PRESET
        rate = Fraction(fps).limit_denominator(100_000)
        # Time bases: a frame per 1/fps for video; GIF delays are 1/100 s and WebP's 1 ms,
        # so their frame k is at round(k * base / fps): the clip's length stays exact.
        self.rate = rate
        if timestamps:
            self.time_base = Fraction(1, 1000)
        else:
            self.time_base = {"gif": Fraction(1, 100), "webp": Fraction(1, 1000)}.get(
                kind, 1 / rate
            )
        self._last_pts = -1

    @property
    def description(self) -> str:
        if self.kind == "mp4":
            return f"H.264 crf {self.crf} {self.speed}"
        if self.kind == "webm":
            return f"VP9 crf {self.crf}"
        if self.kind == "webp":
            q = self.encoding.quality
            return "WebP lossless" if q is None else f"WebP quality {q:g}"
        return "GIF"

    def _pts(self, index: int, t: float | None) -> int:
        if t is not None:
            return round(t * 1000)
        return round(index * self.rate.denominator / self.rate.numerator / self.time_base)

    def prepare(self, rgba: np.ndarray, index: int, t: float | None = None) -> av.VideoFrame:
        av = require("av", NEEDS_AV)

        a = self.check_frame(rgba, index)
        if self.kind == "gif":
            frame = _pal8_frame(a)
        else:
            # no copy: the frame reads the array (it lives until reformat returns)
            frame = av.VideoFrame.from_numpy_buffer(np.ascontiguousarray(as_rgba(a)), "rgba")
            if self.kind == "webp":
                frame = frame.reformat(format="bgra")
            else:
                frame = frame.reformat(
                    format="yuv420p", dst_colorspace=av.video.reformatter.Colorspace.ITU709
                )
                frame.colorspace, frame.color_range = 1, 1  # BT.709 matrix, limited range
        frame.pts = self._pts(index, t)
        frame.time_base = self.time_base
        return frame

    def _stream(self, container: av.container.OutputContainer) -> av.video.stream.VideoStream:
        kind, w, h = self.kind, *self.size
        if kind == "mp4":
            opts = {"crf": str(self.crf), "preset": self.speed}
        elif kind == "webm":
            cpu = 8 - ENCODER_PRESETS.index(self.speed)
            opts = {"crf": str(self.crf), "b": "0", "row-mt": "1", "cpu-used": str(cpu)}
        elif kind == "webp":
            q = self.encoding.quality
            opts = {"lossless": "1"} if q is None else {"lossless": "0", "quality": f"{q:g}"}
        else:
            opts = {}
        s = cast(
            "av.video.stream.VideoStream",
            container.add_stream(CODECS[kind], rate=self.rate, options=opts),
        )
        s.width, s.height = w, h
        s.pix_fmt = {"gif": "pal8", "webp": "bgra"}.get(kind, "yuv420p")
        s.codec_context.time_base = self.time_base
        if kind in ("gif", "webp") or self.timestamps:
            s.time_base = self.time_base
        if kind in ("mp4", "webm"):
            cc = s.codec_context
            # sRGB pixels (spec §2.3: 8-bit, no gamma curve applied) in BT.709 YUV, limited range
            cc.colorspace, cc.color_primaries, cc.color_trc, cc.color_range = 1, 1, 13, 1
        return s

    def run(self, items: Iterator[tuple[int, av.VideoFrame]]) -> None:
        atomic_write(self.path, lambda tmp: self._encode(tmp, items))

    def _encode(self, tmp: Path, items: Iterator[tuple[int, av.VideoFrame]]) -> None:
        av = require("av", NEEDS_AV)

        options = {"movflags": "+faststart"} if self.kind == "mp4" else {"loop": "0"}
        if self.kind == "webm":
            options = {}
        try:
            container = av.open(str(tmp), "w", format=self.kind, options=options)
        except av.error.FFmpegError as e:
            raise VkParallaxError(f"cannot write {self.path}: {e}") from None
        try:
            stream = self._stream(container)
            for _, frame in items:
                pts = frame.pts
                assert pts is not None  # (_frame sets it)
                if pts <= self._last_pts:
                    frame.pts = pts = self._last_pts + 1
                self._last_pts = pts
                container.mux(stream.encode(frame))
                self.count += 1
            if self.count:
                container.mux(stream.encode(None))  # flush: x264 holds ~40 frames
        except av.error.FFmpegError as e:
            raise VkParallaxError(f"cannot write {self.path}: {e}") from None
        finally:
            container.close()
        if not self.count:
            # PyAV writes nothing before the first packet: an empty clip is no file
            raise NoFrames


def _pal8_frame(a: np.ndarray) -> av.VideoFrame:
    """The frame in 256 colours of its own (Pillow's fast octree), as FFmpeg's pal8."""
    av = require("av", NEEDS_AV)

    q = Image.fromarray(np.ascontiguousarray(a[..., :3]), "RGB").quantize(
        256, method=Image.Quantize.FASTOCTREE
    )
    pal = np.zeros((256, 4), np.uint8)
    rgb = np.asarray(q.getpalette() or [], np.uint8).reshape(-1, 3)[:256]
    pal[:, 0] = 255
    pal[: len(rgb), 1:] = rgb
    return av.VideoFrame.from_ndarray((np.asarray(q), pal), format="pal8")
