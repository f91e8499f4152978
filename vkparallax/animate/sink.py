"""What every sink is: the two halves the pipeline overlaps with rendering --
`prepare(rgba, index)` (pixel conversion; thread-safe, run on a pool) and `run(items)` (the
container: called once on the writer thread, consumes the prepared frames in order, returns
when they end) -- and the encoder settings."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Generic, TypeVar

import numpy as np

from ..errors import UsageError

T = TypeVar("T")
"""What a sink's `prepare` makes of a frame (encoded bytes, a PIL image, a video frame)."""


@dataclass(frozen=True)
class Encoding:
    """Encoder settings (None: the format's default)."""

    crf: int | None = None
    quality: float | None = None
    encoder_preset: str | None = None


class Sink(Generic[T]):
    """Base of the sinks: `path`, `kind`, `count` (frames stored), `description`."""

    kind = ""

    def __init__(self, path: Path, size: tuple[int, int]) -> None:
        self.path, self.size, self.count = path, size, 0

    @property
    def description(self) -> str:
        return self.kind

    def prepare(self, rgba: np.ndarray, index: int, t: float | None = None) -> T:
        raise NotImplementedError

    def run(self, items: Iterator[tuple[int, T]]) -> None:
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


class NoFrames(Exception):
    """No frame reached the sink: there is no file to keep."""


def as_rgba(a: np.ndarray) -> np.ndarray:
    if a.shape[2] == 4:
        return a
    out = np.empty(a.shape[:2] + (4,), np.uint8)
    out[..., :3], out[..., 3] = a, 255
    return out
