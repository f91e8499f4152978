"""The join of a batch clip with one output file (video, animated WebP/GIF/PNG): a thread in
the parent that feeds the clip's frames, in order, to animate's own writers
(`animate.writers.make_sink` + `animate.pipeline.run`: the same sink, settings and frames
in flight as `vkparallax animate`), so the file is the one the command makes from the same
frames.

The chunks write their frames as numbered .npy files into the clip's temp folder (exact: the
RGBA arrays as rendered, captions drawn; uncompressed, as PNG compression would cost more CPU
than H.264 itself); the joiner waits for frame k, reads it, deletes the file and hands it
on, so it encodes chunk 0 while later chunks still render, and the temp folder holds only
frames not yet joined (the scheduler starts a video's chunks only a few ahead of its join:
schedule.JOIN_AHEAD). The output is written to a temp file and renamed when the last frame
is in (the writers' atomic_write); `cancel()` (the clip failed, or the batch was stopped)
drops it, leaving nothing."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable, Iterator

import numpy as np

from ..errors import VkParallaxError
from .clips import Clip


class Cancelled(Exception):
    """The join was called off: the writer removes its temp file."""


class Joiner:
    """Encodes `clip`'s frames from its temp folder into its output as they arrive (`add`)."""

    def __init__(self, clip: Clip) -> None:
        from ..animate.images import frame_name
        from ..animate.writers import make_sink

        self.clip = clip
        self.total = clip.total
        self.folder = clip.frames_dir()
        self._name = frame_name
        tl = clip.timeline
        self.sink = make_sink(clip.path, tl.size, tl.fps, clip.encoding, total=self.total)
        self._ready = bytearray(self.total)
        self._cond = threading.Condition()
        self._cancelled = False
        self.error: BaseException | None = None
        self.frames = 0  # frames stored in the committed file
        self.position = 0  # frames read from the temp folder so far
        self.seconds = 0.0
        self._thread = threading.Thread(
            target=self._run,
            name=f"vkparallax-join-{clip.index}",
            daemon=True,
        )
        self._thread.start()

    # -- the parent's side -----------------------------------------------------------------
    def add(self, frames: Iterable[int]) -> None:
        """These frames are in the temp folder now."""
        with self._cond:
            for k in frames:
                self._ready[k] = 1
            self._cond.notify_all()

    def cancel(self) -> None:
        with self._cond:
            self._cancelled = True
            self._cond.notify_all()

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    @property
    def ok(self) -> bool:
        """The file is complete and in place."""
        return not self.running and self.error is None and self.frames == self.total

    def wait(self, timeout: float | None = None) -> None:
        """Until the thread ends (a stop signal meanwhile waits too: a writer left running
        would leave its temp file behind; it is raised afterwards)."""
        stopped: BaseException | None = None
        deadline = None if timeout is None else time.monotonic() + timeout
        while self._thread.is_alive():
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                break
            try:
                self._thread.join(left)
            except KeyboardInterrupt as e:
                stopped = stopped or e
        if stopped is not None:
            raise stopped

    # -- the thread ------------------------------------------------------------------------
    def _frames(self) -> Iterator[tuple[int, np.ndarray, None, None]]:
        for k in range(self.total):
            with self._cond:
                while not self._ready[k] and not self._cancelled:
                    self._cond.wait()
                if self._cancelled:
                    raise Cancelled
            p = self.folder / self._name(k, self.total, ".npy")
            rgba = np.load(p, allow_pickle=False)
            p.unlink()
            self.position = k + 1
            yield k, rgba, None, None

    def _run(self) -> None:
        from ..animate.pipeline import run

        t0 = time.perf_counter()
        try:
            result = run(self._frames(), self.sink, total=self.total)
            if result.frames != self.total:
                raise VkParallaxError(
                    f"cannot write {self.sink.path}: {result.frames} of {self.total} frames"
                )
            self.frames = result.frames
        except Cancelled:
            pass
        except BaseException as e:  # reported by the scheduler as the clip's failure
            self.error = e
        finally:
            self.seconds = time.perf_counter() - t0
