"""Recording what a window shows (`vkparallax view`, key V) to an MP4: each frame keeps the
time it was presented (variable frame rate, 1 ms steps), so the clip plays at the speed it was
seen however the frame rate wandered. Encoding runs on the pipeline's writer thread, so the
window only pays for the readback. H.264 in yuv420p needs an even size: a window of odd width
or height is recorded without its last column or row."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from .pipeline import FrameStream, finish
from .writers import make_sink

NOMINAL_FPS = 60.0
"""The stream's nominal rate (the real one is in the timestamps)."""


class Recorder:
    """Frames of one size to `path` (.mp4) with their presentation times."""

    def __init__(self, path: Path, size: tuple[int, int]) -> None:
        w, h = size[0] - size[0] % 2, size[1] - size[1] % 2
        if w < 2 or h < 2:
            raise ValueError(f"Recorder: a {size[0]}x{size[1]} window is too small to record")
        self.path, self.window_size, self.size = Path(path), tuple(size), (w, h)
        self.sink = make_sink(path, (w, h), NOMINAL_FPS, timestamps=True)
        self._stream = FrameStream(self.sink, workers=1)
        self._t0: float | None = None
        self.frames = 0
        self.seconds = 0.0
        self.closed = False

    def add(self, rgba: np.ndarray, t: float | None = None) -> None:
        """One presented frame (its window size) at time t (perf_counter seconds; default now)."""
        t = time.perf_counter() if t is None else t
        if self._t0 is None:
            self._t0 = t
        w, h = self.size
        self.seconds = t - self._t0
        self._stream.put(self.frames, np.ascontiguousarray(rgba[:h, :w]), None, self.seconds)
        self.frames += 1

    def close(self) -> int:
        """Finish the file (encoder flushed); the frames stored."""
        if self.closed:
            return self.sink.count
        self.closed = True
        if self.frames == 0:
            self._stream.abort()
            return 0
        stored, _ = finish(self._stream)
        return stored

    def abort(self) -> None:
        """Drop the recording (an error elsewhere)."""
        if not self.closed:
            self.closed = True
            self._stream.abort()
