"""Frames in flight: the main thread renders (Renderer.frames keeps two frames on the device:
frame k+1 renders while frame k is read back), a pool prepares frames for the container
(caption, RGB -> YUV or palette or PNG compression; these calls release the GIL), and one
writer thread feeds the container in order. Queues are bounded, so memory stays a few frames
however slow the encoder.

Stopping: Ctrl-C, SIGTERM or SIGHUP (a KeyboardInterrupt in the main thread, signals.py) stops
rendering; every frame already rendered is still written, the container is finished (encoder
flushed) and the file renamed into place -- a valid, playable clip of the frames done -- and
the run reports how many. Any other failure removes the output. While the file is being
finished a second Ctrl-C is ignored (one stop is enough, as for SIGTERM in signals.py).

The pool's size and the stop helpers are vkparallax.outstream's, which batch's workers share."""

from __future__ import annotations

import contextlib
import queue
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sized
from concurrent.futures import Future
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import outstream
from ..outstream import sigint_ignored
from . import captions
from .sink import NoFrames, Sink
from .timeline import check_fps
from .writers import Encoding, make_sink

if TYPE_CHECKING:
    from tqdm import tqdm

_END, _ABORT = object(), object()


class _Aborted(Exception):
    """The main thread gave up (a failure): the writer drops the output."""


def default_workers(sink: Sink | None = None) -> int:
    """Preparing threads (outstream.default_workers): a video's, or a PNG folder's."""
    return outstream.default_workers(
        "folder" if sink is not None and sink.kind == "folder" else "video"
    )


class FrameStream:
    """Frames handed to a sink on a writer thread, prepared on a pool in between.

    put() them in order; close() when they end (or were interrupted: the frames put so far
    are written and the container finished); abort() on failure (the output is removed)."""

    def __init__(self, sink: Sink, *, workers: int | None = None) -> None:
        self.sink = sink
        n = workers or default_workers(sink)
        self._pool = outstream.pool(n, "vkparallax-prepare")
        self._queue: queue.Queue = queue.Queue(maxsize=n + 2)
        self.error: BaseException | None = None
        self.no_frames = False
        self._end_sent = False  # _END (or _ABORT) is in the queue
        self._thread = threading.Thread(target=self._write, name="vkparallax-writer", daemon=True)
        self._thread.start()

    def _items(self) -> Iterator[tuple[int, object]]:
        while True:
            item = self._queue.get()
            if item is _END:
                return
            if item is _ABORT:
                raise _Aborted
            index, fut = item
            yield index, fut.result()

    def _write(self) -> None:
        try:
            self.sink.run(self._items())
        except NoFrames:
            self.no_frames = True
        except _Aborted:
            pass
        except BaseException as e:  # reported by the main thread
            self.error = e
            self._drain()

    def _drain(self) -> None:
        """After a writer failure: empty the queue so a blocked put() wakes up."""
        with contextlib.suppress(queue.Empty):
            while True:
                self._queue.get_nowait()

    def _raise_error(self) -> None:
        if self.error is not None:
            raise self.error

    def _put(self, item: object) -> None:
        while True:
            self._raise_error()
            if not self._thread.is_alive():
                return
            try:
                self._queue.put(item, timeout=0.1)
                return
            except queue.Full:
                continue

    def put(
        self, index: int, rgba: np.ndarray, caption: str | None = None, t: float | None = None
    ) -> None:
        """Queue frame `index` (caption drawn into it on the pool: the array is the stream's
        from now on; `t`: its time, for sinks that take timestamps). Blocks while the queue is
        full; raises the writer's error."""
        fut: Future = self._pool.submit(self._prepare, rgba, index, caption, t)
        self._put((index, fut))

    def _prepare(
        self, rgba: np.ndarray, index: int, caption: str | None, t: float | None
    ) -> object:
        if caption:  # into the frame itself: put() hands the frame over to the stream
            rgba = captions.draw(rgba, caption, inplace=True)
        return self.sink.prepare(rgba, index, t)

    def close(self) -> int:
        """No more frames: wait until the sink has written them and finished the file.
        Returns the frames stored; raises the writer's error. Safe to call again (after an
        interrupt hit the wait)."""
        if not self._end_sent:
            self._put(_END)
            self._end_sent = True
        self._thread.join()
        self._pool.shutdown(wait=True)
        self._raise_error()
        return self.sink.count

    def abort(self) -> None:
        """Failure: the writer drops the output; waits for it (a stop signal meanwhile waits
        too: a writer left running would leave its temp file behind)."""
        stopped: BaseException | None = None
        with sigint_ignored():
            for fut in self._pending_futures():
                fut.cancel()
            if not self._end_sent:
                self._end_sent = True
                with contextlib.suppress(Exception):
                    self._put(_ABORT)
            while self._thread.is_alive():
                try:
                    self._thread.join()
                except KeyboardInterrupt as e:  # SIGTERM/SIGHUP: removed first, then raised
                    stopped = stopped or e
            self._pool.shutdown(wait=True, cancel_futures=True)
        if stopped is not None:
            raise stopped

    def _pending_futures(self) -> list[Future]:
        out = []
        with self._queue.mutex:
            for item in self._queue.queue:
                if isinstance(item, tuple):
                    out.append(item[1])
        return out


def finish(stream: FrameStream) -> tuple[int, BaseException | None]:
    """Close the stream whatever signal arrives meanwhile: (frames stored, the stop signal
    that arrived while finishing, if any)."""
    stopped: BaseException | None = None
    with sigint_ignored():
        while True:
            try:
                return stream.close(), stopped
            except KeyboardInterrupt as e:  # SIGTERM/SIGHUP during the flush: finish anyway
                stopped = stopped or e


@dataclass
class Result:
    """What a run stored: `frames` of `total`, `stopped` the signal that ended it early (a
    KeyboardInterrupt) or None, `seconds` of wall time, `rendered` frames rendered this run."""

    frames: int
    total: int
    stopped: BaseException | None
    seconds: float
    rendered: int
    no_file: bool = False
    gpu_ms: float | None = None
    """Sum of the rendered frames' GPU times (timestamp queries; None where unmeasured)."""
    frame_ms: float | None = None
    """Sum of the rendered frames' host frame times (animate.animate fills both)."""

    @property
    def fps(self) -> float:
        return self.rendered / self.seconds if self.seconds > 0 else 0.0


def run(
    frames: Iterable[tuple[int, np.ndarray, str | None, float | None]],
    sink: Sink,
    *,
    total: int,
    progress: Callable[[int], None] | None = None,
    workers: int | None = None,
) -> Result:
    """Feed (index, rgba, caption, t) frames into `sink`. A KeyboardInterrupt (any stop
    signal) while they come finishes the file with the frames done and is returned in
    Result.stopped; any other exception removes the output and propagates."""
    t0 = time.perf_counter()
    stream = FrameStream(sink, workers=workers)
    rendered = 0
    stopped: BaseException | None = None
    it = iter(frames)
    try:
        try:
            for index, rgba, caption, t in it:
                stream.put(index, rgba, caption, t)
                rendered += 1
                if progress is not None:
                    progress(1)
        except KeyboardInterrupt as e:
            stopped = e
        finally:
            close = getattr(it, "close", None)
            if close is not None:
                with sigint_ignored():
                    close()  # a renderer generator waits for its frames in flight
        stored, late = finish(stream)
    except BaseException:
        stream.abort()
        raise
    return Result(
        stored, total, stopped or late, time.perf_counter() - t0, rendered, stream.no_frames
    )


def write(
    path: str | Path,
    frames: Iterable[np.ndarray],
    fps: float = 30.0,
    *,
    crf: int | None = None,
    quality: float | None = None,
    encoder_preset: str | None = None,
    workers: int | None = None,
) -> int:
    """Write (H, W, 3|4) uint8 frames to `path` (.mp4, .webm, .gif, .webp, .png/.apng, or a
    folder of PNGs) at `fps`; returns the frames written. Interrupted (Ctrl-C), the file is
    finished with the frames done and the KeyboardInterrupt re-raised, with `frames_written`
    and `path` set on it; a failure leaves nothing."""

    check_fps(fps)
    it = iter(frames)
    try:
        first = next(it)
    except StopIteration:
        raise ValueError("animate.write: no frames") from None
    a = np.asarray(first)
    if a.ndim != 3:
        raise ValueError(f"animate.write: frame 0 has shape {a.shape}, expected (H, W, 3|4)")
    size = (a.shape[1], a.shape[0])
    total = len(frames) if isinstance(frames, Sized) else None
    sink = make_sink(path, size, fps, Encoding(crf, quality, encoder_preset), total=total)

    def numbered() -> Iterator[tuple[int, np.ndarray, None, None]]:
        yield 0, a, None, None
        for k, f in enumerate(it, start=1):
            yield k, f, None, None

    result = run(numbered(), sink, total=total or 0, workers=workers)
    if result.stopped is not None:
        result.stopped.frames_written = result.frames  # type: ignore[attr-defined]
        result.stopped.path = path  # type: ignore[attr-defined]
        raise result.stopped
    return result.frames


def progress_bar(total: int, *, quiet: bool = False, desc: str = "") -> tqdm | None:
    """A tqdm bar (frames, frames/s, ETA) on stderr when it is a terminal and not `quiet`."""
    if quiet or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, unit="frame", desc=desc, file=sys.stderr, dynamic_ncols=True)
