"""Animated PNG (Pillow) and folders of numbered frames: the exact formats. A folder holds
8-bit RGBA PNGs (the image, as `render` writes it), or -- `FrameFormat`, what `render` writes
for `-o x.exr` and `--bit-depth 16` -- linear-radiance OpenEXRs (half or float) or 16-bit PNGs
(the display transform kept at 16 bits), through the same writers as `render` (output.py)."""

from __future__ import annotations

import io
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from ..errors import UsageError, VkParallaxError
from ..imageio.encode import Encoding, png8
from ..imageio.exr import EXR_TYPES, exr_writer, openexr, read_exr
from ..imageio.png import encode_png, png_header
from ..imageio.write import BIT_DEPTHS
from ..output import atomic_write
from ..passes import pass_paths
from .sink import NoFrames, Sink, as_rgba

FRAME_FORMATS = ("png", "exr")


@dataclass(frozen=True)
class FrameFormat:
    """What each frame of a folder holds: `kind` png (8 or 16 `bit_depth`) or exr (linear
    radiance, `exr_type` half or float). Anything but 8-bit PNG is made from the render's
    radiance, as `render -o x.exr` / `--bit-depth 16` make it, and carries no caption."""

    kind: str = "png"
    bit_depth: int = 8
    exr_type: str = "half"

    def __post_init__(self) -> None:
        if self.kind not in FRAME_FORMATS:
            raise UsageError(f"bad value --frame-format {self.kind}: expected png or exr")
        if self.bit_depth not in BIT_DEPTHS:
            raise UsageError(f"bad value --bit-depth {self.bit_depth}: expected 8 or 16")
        if self.exr_type not in EXR_TYPES:
            raise UsageError(f"bad value --exr-type {self.exr_type}: expected half or float")
        if self.kind == "exr" and self.bit_depth != 8:
            raise UsageError(
                "--bit-depth 16 writes 16-bit PNG frames; EXR frames are half or float "
                "(--exr-type), expected no --bit-depth with --frame-format exr"
            )
        if self.kind == "exr":
            openexr()  # absent bindings: one line before any work

    @property
    def suffix(self) -> str:
        return ".exr" if self.kind == "exr" else ".png"

    @property
    def radiance(self) -> bool:
        """Whether the frames are made from the render's radiance (not its 8-bit image)."""
        return self.kind == "exr" or self.bit_depth == 16

    @property
    def description(self) -> str:
        if self.kind == "exr":
            return f"EXR frames ({self.exr_type}, linear radiance)"
        return "16-bit PNG frames" if self.bit_depth == 16 else "PNG frames"


PNG_LEVEL = 1
"""zlib level of folder frames and APNG: level 1 is about twice as fast as Pillow's default
6 for ~25% larger files (measured on a 800x600 render: 37 vs 72 ms)."""
FRAME_ENCODING = Encoding(str(PNG_LEVEL))
"""Folder frames: Pillow's zlib at PNG_LEVEL (imageio/encode.py)."""


class ApngSink(Sink[Image.Image]):
    """Animated PNG through Pillow (exact). Pillow writes an APNG only once it has every frame,
    so they are held (as RGB, or RGBA where a frame has alpha: --background none) until the
    end: for short clips. A clip with alpha is RGBA throughout, every frame replacing the
    canvas (blend op source), so a pixel shows its own frame's colour and alpha exactly."""

    kind = "apng"

    def __init__(self, path: Path, size: tuple[int, int], fps: float) -> None:
        super().__init__(path, size)
        self.fps = fps

    @property
    def description(self) -> str:
        return "APNG"

    def prepare(self, rgba: np.ndarray, index: int, t: float | None = None) -> Image.Image:
        a = self.check_frame(rgba, index)
        if a.shape[2] == 4 and a[..., 3].min() < 255:  # (alpha: --background none)
            return Image.fromarray(np.ascontiguousarray(a), "RGBA")
        return Image.fromarray(np.ascontiguousarray(a[..., :3]), "RGB")

    def run(self, items: Iterator[tuple[int, Image.Image]]) -> None:
        frames = []
        for _, im in items:
            frames.append(im)
            self.count += 1
        if not frames:
            raise NoFrames
        from PIL.PngImagePlugin import Blend, Disposal

        # Alternate blend ops: same pixels (opaque frames), but Pillow then never merges two
        # identical consecutive frames into one. With alpha, OP_OVER would lose the colour
        # under alpha 0 (and show the frame before through): every frame replaces the
        # canvas (OP_SOURCE), and the dispose ops alternate instead.
        n = len(frames)
        blend = [Blend.OP_SOURCE if k % 2 == 0 else Blend.OP_OVER for k in range(n)]
        disposal = [Disposal.OP_NONE] * n
        if any(im.mode == "RGBA" for im in frames):
            frames = [im.convert("RGBA") for im in frames]
            blend = [Blend.OP_SOURCE] * n
            disposal = [
                Disposal.OP_NONE if k % 2 == 0 else Disposal.OP_BACKGROUND for k in range(n)
            ]

        def save(tmp: Path) -> None:
            frames[0].save(
                tmp,
                format="PNG",
                save_all=True,
                append_images=frames[1:],
                duration=1000.0 / self.fps,
                loop=0,
                blend=blend,
                disposal=disposal,
                compress_level=PNG_LEVEL,
            )

        atomic_write(self.path, save)


def frame_digits(total: int) -> int:
    """Digits of a folder's frame numbers: 5, or more for clips of 100000 frames or more."""
    return max(5, len(str(max(0, total - 1))))


def frame_name(index: int, total: int, suffix: str = ".png") -> str:
    """The file name of frame `index` of a clip of `total` frames: frame_00042.png."""
    return f"frame_{index:0{frame_digits(total)}d}{suffix}"


Prepared = bytes | Callable[[Path], object]
"""A folder frame ready to store: its bytes, or a write(tmp) (EXR: OpenEXR writes files)."""
Beside = tuple[Prepared, dict[Path, Callable[[Path], object]]]
"""A folder frame with files beside it (its render passes, animate/passes.py): the frame's
own Prepared and a write(tmp) per further file, by path."""


class FolderSink(Sink[Prepared | Beside]):
    """frame_NNNNN.png per frame in a folder (made if missing; its parent must exist), or
    .exr / 16-bit .png frames (`frames`: a FrameFormat; `prepare` then takes the frame's
    (H, W, 4) float32 radiance or uint16 display image). With suffix ".npy", each frame is
    its RGBA array as numpy stores it, uncompressed: a batch clip's frames on their way to the
    parent's encoder (~1 ms a frame each way at 800x600, against ~30 ms to compress a PNG and
    ~15 ms to read it back)."""

    kind = "folder"

    def __init__(
        self,
        folder: Path,
        size: tuple[int, int],
        total: int,
        *,
        suffix: str = ".png",
        frames: FrameFormat | None = None,
    ) -> None:
        super().__init__(folder, size)
        if suffix not in (".png", ".npy"):
            raise ValueError(f"FolderSink: suffix {suffix!r}, expected .png or .npy")
        self.frames = frames or FrameFormat()
        if self.frames != FrameFormat() and suffix != ".png":
            raise ValueError("FolderSink: a FrameFormat other than 8-bit PNG with .npy")
        self.suffix = self.frames.suffix if suffix == ".png" else suffix
        if folder.exists() and not folder.is_dir():
            raise UsageError(f"bad value --output {folder}: a file, expected a folder for frames")
        parent = folder.parent if str(folder.parent) else Path(".")
        if not folder.exists() and not parent.is_dir():
            raise UsageError(f"cannot write --output {folder}: folder {parent} does not exist")
        target = folder if folder.exists() else parent
        if not os.access(target, os.W_OK | os.X_OK):
            raise UsageError(f"cannot write --output {folder}: folder {target} is not writable")
        self.total = total
        self.digits = frame_digits(total)
        self.written: list[Path] = []
        self.created = False

    @property
    def description(self) -> str:
        return self.frames.description

    def frame_path(self, index: int) -> Path:
        return self.path / frame_name(index, self.total, self.suffix)

    passes: tuple[str, ...] = ()
    """Render passes written beside each PNG frame (animate/passes.py sets them)."""

    def beside(self, index: int) -> list[Path]:
        """The files beside frame `index`: its pass PNGs (frame_00042.normal.png, ...; none
        for EXR frames, whose passes are layers), as `render` names them."""
        return list(pass_paths(self.frame_path(index), self.passes).values())

    def existing(self, total: int) -> set[int]:
        """Frames already in the folder (for --resume): PNGs of the clip's size and the
        format's bit depth, or EXRs of its size. Each was written atomically, so a file that
        is there is whole."""
        found = set()
        for k in range(total):
            p = self.frame_path(k)
            if p.is_file() and self._fits(p) and all(q.is_file() for q in self.beside(k)):
                found.add(k)
        return found

    def _fits(self, p: Path) -> bool:
        w, h = self.size
        if self.suffix == ".exr":
            try:
                return read_exr(p).shape[:2] == (h, w)
            except Exception:  # an unreadable file is a frame to render again
                return False
        if self.suffix == ".png":
            return png_header(p) == (w, h, self.frames.bit_depth)
        try:
            with Image.open(p) as im:
                return im.size == self.size
        except OSError:
            return False

    def check_radiance_frame(self, a: np.ndarray, index: int) -> np.ndarray:
        """(H, W, 4) of the format's type (float32 radiance, uint16 display) and size."""
        want = np.float32 if self.frames.kind == "exr" else np.uint16
        a = np.asarray(a)
        if a.dtype != want or a.ndim != 3 or a.shape[2] != 4:
            raise UsageError(
                f"frame {index}: expected an (H, W, 4) {np.dtype(want)} array for "
                f"{self.description}, got {a.dtype} {a.shape}"
            )
        if (a.shape[1], a.shape[0]) != self.size:
            w, h = self.size
            raise UsageError(f"frame {index} is {a.shape[1]}x{a.shape[0]}, the clip {w}x{h}")
        return a

    def prepare(self, rgba: np.ndarray, index: int, t: float | None = None) -> Prepared:
        if self.frames.radiance:
            a = self.check_radiance_frame(rgba, index)
            if self.frames.kind == "exr":
                return exr_writer(a, self.frames.exr_type)
            return encode_png(np.ascontiguousarray(a))
        a = as_rgba(self.check_frame(rgba, index))
        if self.suffix != ".npy":
            return png8(a, FRAME_ENCODING)
        buf = io.BytesIO()
        np.save(buf, np.ascontiguousarray(a), allow_pickle=False)
        return buf.getvalue()

    def run(self, items: Iterator[tuple[int, Prepared | Beside]]) -> None:
        try:
            for index, prepared in items:
                if not self.path.is_dir():
                    try:
                        self.path.mkdir()
                    except OSError as e:
                        raise VkParallaxError(f"cannot make folder {self.path}: {e}") from None
                    self.created = True
                p = self.frame_path(index)
                data, more = prepared if isinstance(prepared, tuple) else (prepared, {})
                if callable(data):
                    atomic_write(p, data)
                else:

                    def write(tmp: Path, d: bytes = data) -> None:
                        Path(tmp).write_bytes(d)

                    atomic_write(p, write)
                self.written.append(p)
                for q, write_beside in more.items():  # (its passes: after the frame)
                    atomic_write(q, write_beside)
                    self.written.append(q)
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
