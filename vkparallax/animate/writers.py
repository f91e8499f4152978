"""Where frames go, chosen by the output name: a video or animated image file, or a folder of
numbered PNGs. Every sink has two halves so the pipeline can overlap them with rendering:
`prepare(rgba, index)` (pixel conversion: RGB -> YUV, palette, PNG compression; thread-safe,
run on a pool) and `run(items)` (the container: called once on the writer thread, consumes
the prepared frames in order, returns when they end).

| name                | stored as                                            | exact? |
|---------------------|------------------------------------------------------|--------|
| .mp4                | H.264 (libx264) yuv420p, BT.709, +faststart (PyAV)   | no: --crf |
| .webm               | VP9 (libvpx-vp9) yuv420p (PyAV), where FFmpeg has it | no: --crf |
| .webp               | animated WebP (libwebp via PyAV), lossless; --quality Q: lossy | yes |
| .gif                | GIF (FFmpeg's muxer), a Pillow palette per frame     | no (256 colours) |
| .png / .apng        | animated PNG (Pillow)                                | yes |
| folder (or no ext.) | frame_00000.png, ... (RGBA, as `render` writes)      | yes |

Frame counts are exact: Pillow's GIF and WebP writers merge identical consecutive frames and
have no switch for it, so those go through FFmpeg's muxers (one frame per frame) with Pillow
making the GIF palette; for APNG Pillow merges only frames of equal blend op, so frames
alternate between two blend ops that give the same pixels on opaque frames.

A file is written to a temp file and renamed when it is complete (`output.atomic_write`); the
end of the frames -- all of them, or the ones done when a run was interrupted -- finishes the
container (encoder flushed), so the file plays; a failure removes it. Each folder frame is
atomic; a failed run removes the frames it wrote."""

from __future__ import annotations

import io
import os
from collections.abc import Iterator
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np
from PIL import Image

from ..errors import UsageError, VkParallaxError
from ..output import atomic_write, check_writable

VIDEO = {".mp4": "mp4", ".webm": "webm", ".gif": "gif", ".webp": "webp"}
PILLOW = {".png": "apng", ".apng": "apng"}
KINDS = ("mp4", "webm", "gif", "webp", "apng", "folder")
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
"""The encoder competes with lavapipe for the same cores: measured on the 2-core machine
(800x600 and 1920x1080, tools/animate_bench.py), x264 costs ~13% of the renderer's CPU time
per frame at ultrafast, ~35% at veryfast, ~60% at medium; ultrafast files are ~2.5x larger
at the same crf (and no worse: a little higher PSNR). --encoder-preset medium for small
files."""
GIF_FPS_MAX = 50.0
PNG_LEVEL = 1
"""zlib level of folder frames and APNG: level 1 is about twice as fast as Pillow's default
6 for ~25% larger files (measured on a 800x600 render: 37 vs 72 ms)."""


@dataclass(frozen=True)
class Encoding:
    """Encoder settings (None: the format's default)."""

    crf: int | None = None
    quality: float | None = None
    encoder_preset: str | None = None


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
    import av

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
) -> Sink:
    """The sink for `path`, every setting checked before any frame is made (UsageError).
    `total`: the planned frame count (folder names' digits); `timestamps`: frames carry their
    own time (variable frame rate, mp4 only: the view window's recording)."""
    kind = kind_of(path)
    encoding = encoding or Encoding()
    _check_encoding(kind, encoding, size, fps)
    if kind == "folder":
        return FolderSink(Path(path), size, total or 1)
    real = check_writable(Path(path), "--output")
    if kind == "apng":
        return ApngSink(real, size, fps)
    return VideoSink(kind, real, size, fps, encoding, timestamps=timestamps)


def _check_encoding(kind: str, enc: Encoding, size: tuple[int, int], fps: float) -> None:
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
    import av

    return av.__version__


class Sink:
    """Base of the sinks: `path`, `kind`, `count` (frames stored), `description`."""

    kind = ""

    def __init__(self, path: Path, size: tuple[int, int]) -> None:
        self.path, self.size, self.count = path, size, 0

    @property
    def description(self) -> str:
        return self.kind

    def prepare(self, rgba: np.ndarray, index: int, t: float | None = None) -> object:
        raise NotImplementedError

    def run(self, items: Iterator[tuple[int, object]]) -> None:
        raise NotImplementedError

    def check_frame(self, rgba: np.ndarray, index: int) -> np.ndarray:
        """(H, W, 3|4) uint8 of the sink's size, or UsageError naming the frame."""
        a = np.asarray(rgba)
        if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] not in (3, 4):
            raise UsageError(
                f"frame {index}: expected an (H, W, 3|4) uint8 array, got {a.dtype} {a.shape}"
            )
        if (a.shape[1], a.shape[0]) != self.size:
            w, h = self.size
            raise UsageError(f"frame {index} is {a.shape[1]}x{a.shape[0]}, the clip {w}x{h}")
        return a


def _rgba(a: np.ndarray) -> np.ndarray:
    if a.shape[2] == 4:
        return a
    out = np.empty(a.shape[:2] + (4,), np.uint8)
    out[..., :3], out[..., 3] = a, 255
    return out


class VideoSink(Sink):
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

    def prepare(self, rgba: np.ndarray, index: int, t: float | None = None) -> object:
        import av

        a = self.check_frame(rgba, index)
        if self.kind == "gif":
            frame = _pal8_frame(a)
        else:
            frame = _frame_of(_rgba(a))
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

    def _stream(self, container: object) -> object:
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
        s = container.add_stream(CODECS[kind], rate=self.rate, options=opts)  # type: ignore[attr-defined]
        s.width, s.height = w, h
        s.pix_fmt = {"gif": "pal8", "webp": "bgra"}.get(kind, "yuv420p")
        s.codec_context.time_base = self.time_base
        if kind in ("gif", "webp") or self.timestamps:
            s.time_base = self.time_base
        if kind in ("mp4", "webm"):
            cc = s.codec_context
            # sRGB pixels (SPEC: 8-bit, no gamma curve applied) in BT.709 YUV, limited range
            cc.colorspace, cc.color_primaries, cc.color_trc, cc.color_range = 1, 1, 13, 1
        return s

    def run(self, items: Iterator[tuple[int, object]]) -> None:
        atomic_write(self.path, lambda tmp: self._encode(tmp, items))

    def _encode(self, tmp: Path, items: Iterator[tuple[int, object]]) -> None:
        import av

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
                if frame.pts <= self._last_pts:  # type: ignore[attr-defined]
                    frame.pts = self._last_pts + 1  # type: ignore[attr-defined]
                self._last_pts = frame.pts  # type: ignore[attr-defined]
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
            raise _NoFrames


class _NoFrames(Exception):
    """No frame reached the sink: there is no file to keep."""


def _frame_of(rgba: np.ndarray) -> object:
    """An rgba VideoFrame holding a copy of `rgba`: one copy into the plane (from_ndarray is
    several times slower, measured at 1920x1080)."""
    import av

    h, w = rgba.shape[:2]
    frame = av.VideoFrame(w, h, "rgba")
    plane = frame.planes[0]
    view = np.frombuffer(plane, np.uint8).reshape(h, plane.line_size)
    view[:, : w * 4] = rgba.reshape(h, w * 4)
    return frame


def _pal8_frame(a: np.ndarray) -> object:
    """The frame in 256 colours of its own (Pillow's fast octree), as FFmpeg's pal8."""
    import av

    q = Image.fromarray(np.ascontiguousarray(a[..., :3]), "RGB").quantize(
        256, method=Image.Quantize.FASTOCTREE
    )
    pal = np.zeros((256, 4), np.uint8)
    rgb = np.asarray(q.getpalette() or [], np.uint8).reshape(-1, 3)[:256]
    pal[:, 0] = 255
    pal[: len(rgb), 1:] = rgb
    return av.VideoFrame.from_ndarray((np.asarray(q), pal), format="pal8")


class ApngSink(Sink):
    """Animated PNG through Pillow (exact). Pillow writes an APNG only once it has every frame,
    so they are held (as RGB) until the end: for short clips."""

    kind = "apng"

    def __init__(self, path: Path, size: tuple[int, int], fps: float) -> None:
        super().__init__(path, size)
        self.fps = fps

    @property
    def description(self) -> str:
        return "APNG"

    def prepare(self, rgba: np.ndarray, index: int, t: float | None = None) -> object:
        return Image.fromarray(np.ascontiguousarray(self.check_frame(rgba, index)[..., :3]), "RGB")

    def run(self, items: Iterator[tuple[int, object]]) -> None:
        frames = []
        for _, im in items:
            frames.append(im)
            self.count += 1
        if not frames:
            raise _NoFrames
        from PIL.PngImagePlugin import Blend

        # Alternate blend ops: same pixels (opaque frames), but Pillow then never merges
        # two identical consecutive frames into one.
        blend = [Blend.OP_SOURCE if k % 2 == 0 else Blend.OP_OVER for k in range(len(frames))]

        def save(tmp: Path) -> None:
            frames[0].save(
                tmp,
                format="PNG",
                save_all=True,
                append_images=frames[1:],
                duration=1000.0 / self.fps,
                loop=0,
                blend=blend,
                compress_level=PNG_LEVEL,
            )

        atomic_write(self.path, save)


class FolderSink(Sink):
    """frame_NNNNN.png per frame in a folder (made if missing; its parent must exist)."""

    kind = "folder"

    def __init__(self, folder: Path, size: tuple[int, int], total: int) -> None:
        super().__init__(folder, size)
        if folder.exists() and not folder.is_dir():
            raise UsageError(f"bad value --output {folder}: a file, expected a folder for frames")
        parent = folder.parent if str(folder.parent) else Path(".")
        if not folder.exists() and not parent.is_dir():
            raise UsageError(f"cannot write --output {folder}: folder {parent} does not exist")
        target = folder if folder.exists() else parent
        if not os.access(target, os.W_OK | os.X_OK):
            raise UsageError(f"cannot write --output {folder}: folder {target} is not writable")
        self.digits = max(5, len(str(max(0, total - 1))))
        self.written: list[Path] = []
        self.created = False

    @property
    def description(self) -> str:
        return "PNG frames"

    def frame_path(self, index: int) -> Path:
        return self.path / f"frame_{index:0{self.digits}d}.png"

    def existing(self, total: int) -> set[int]:
        """Frames already in the folder (for --resume): files that open as PNGs of the
        clip's size. Each was written atomically, so a file that is there is whole."""
        found = set()
        for k in range(total):
            p = self.frame_path(k)
            if not p.is_file():
                continue
            try:
                with Image.open(p) as im:
                    if im.format == "PNG" and im.size == self.size:
                        found.add(k)
            except OSError:
                continue
        return found

    def prepare(self, rgba: np.ndarray, index: int, t: float | None = None) -> object:
        a = _rgba(self.check_frame(rgba, index))
        buf = io.BytesIO()
        Image.fromarray(np.ascontiguousarray(a), "RGBA").save(
            buf, format="PNG", compress_level=PNG_LEVEL
        )
        return buf.getvalue()

    def run(self, items: Iterator[tuple[int, object]]) -> None:
        try:
            for index, data in items:
                if not self.path.is_dir():
                    try:
                        self.path.mkdir()
                    except OSError as e:
                        raise VkParallaxError(f"cannot make folder {self.path}: {e}") from None
                    self.created = True
                p = self.frame_path(index)
                atomic_write(p, lambda tmp, d=data: Path(tmp).write_bytes(d))
                self.written.append(p)
                self.count += 1
        except BaseException:
            for p in self.written:  # a failed run leaves nothing of its own
                p.unlink(missing_ok=True)
            self.count = 0
            if self.created:
                try:
                    self.path.rmdir()
                except OSError:
                    pass
            raise
