"""Animated PNG (Pillow) and folders of numbered PNG frames: the exact formats."""

from __future__ import annotations

import io
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from PIL import Image

from ..errors import UsageError, VkParallaxError
from ..output import atomic_write
from .sink import NoFrames, Sink, as_rgba

PNG_LEVEL = 1
"""zlib level of folder frames and APNG: level 1 is about twice as fast as Pillow's default
6 for ~25% larger files (measured on a 800x600 render: 37 vs 72 ms)."""


class ApngSink(Sink[Image.Image]):
    """Animated PNG through Pillow (exact). Pillow writes an APNG only once it has every frame,
    so they are held (as RGB) until the end: for short clips."""

    kind = "apng"

    def __init__(self, path: Path, size: tuple[int, int], fps: float) -> None:
        super().__init__(path, size)
        self.fps = fps

    @property
    def description(self) -> str:
        return "APNG"

    def prepare(self, rgba: np.ndarray, index: int, t: float | None = None) -> Image.Image:
        return Image.fromarray(np.ascontiguousarray(self.check_frame(rgba, index)[..., :3]), "RGB")

    def run(self, items: Iterator[tuple[int, Image.Image]]) -> None:
        frames = []
        for _, im in items:
            frames.append(im)
            self.count += 1
        if not frames:
            raise NoFrames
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


def frame_digits(total: int) -> int:
    """Digits of a folder's frame numbers: 5, or more for clips of 100000 frames or more."""
    return max(5, len(str(max(0, total - 1))))


def frame_name(index: int, total: int, suffix: str = ".png") -> str:
    """The file name of frame `index` of a clip of `total` frames: frame_00042.png."""
    return f"frame_{index:0{frame_digits(total)}d}{suffix}"


class FolderSink(Sink[bytes]):
    """frame_NNNNN.png per frame in a folder (made if missing; its parent must exist). With
    suffix ".npy", each frame is its RGBA array as numpy stores it, uncompressed: a batch
    clip's frames on their way to the parent's encoder (~1 ms a frame each way at 800x600,
    against ~30 ms to compress a PNG and ~15 ms to read it back)."""

    kind = "folder"

    def __init__(
        self, folder: Path, size: tuple[int, int], total: int, *, suffix: str = ".png"
    ) -> None:
        super().__init__(folder, size)
        if suffix not in (".png", ".npy"):
            raise ValueError(f"FolderSink: suffix {suffix!r}, expected .png or .npy")
        self.suffix = suffix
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
        return "PNG frames"

    def frame_path(self, index: int) -> Path:
        return self.path / frame_name(index, self.total, self.suffix)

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

    def prepare(self, rgba: np.ndarray, index: int, t: float | None = None) -> bytes:
        a = as_rgba(self.check_frame(rgba, index))
        buf = io.BytesIO()
        if self.suffix == ".npy":
            np.save(buf, np.ascontiguousarray(a), allow_pickle=False)
        else:
            Image.fromarray(np.ascontiguousarray(a), "RGBA").save(
                buf, format="PNG", compress_level=PNG_LEVEL
            )
        return buf.getvalue()

    def run(self, items: Iterator[tuple[int, bytes]]) -> None:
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
