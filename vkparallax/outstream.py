"""The output pipeline: rendering, readback and encoding overlap. The caller's thread renders
(several scenes through `Renderer.frames`, which keeps two frames on the device: frame k+1
renders while frame k is read back) and a pool of threads, sized to the cores, encodes and
writes what was rendered before. Pillow's zlib, WebP, JPEG and OpenEXR release the GIL and use
every thread; fpng (the default PNG) holds it, so for it the pool's gain is the overlap with
the render (whose device waits release the GIL), and batch's worker processes are what
scales it (docs/performance.md, "The output pipeline").

Two users, one pool policy (`default_workers`, `pool`):
- `animate` (animate/pipeline.py, FrameStream): frames prepared on the pool and fed to one
  container in order by a writer thread;
- a batch worker (batch/worker.py, batch/proc.py; `batch`, `preview` and `render --grid`
  jobs alike): each job's files written into their temp files on the pool (`OutputStream`,
  a `Writing` per job) while the worker renders the next job, then, on the pool too and one
  at a time, committed and reported (the `then` of `OutputStream.start`): no signal lands on
  a pool thread, and `stop()` waits for a report under way, so a job's files are in place
  and its parent told, or neither.

A stop (Ctrl-C, SIGTERM) while files are written on the pool: no more reports, a write not
started is cancelled, one running is waited for (a thread still writing would leave its temp
file behind after the clean-up), then the temp files are removed; files already committed
stay."""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures import wait as wait_futures
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .output import Outputs

MAX_WORKERS = 16
"""The most encoding threads one process starts by default (past this a 1080p frame's
encoder is no longer what a machine waits for)."""


def cores() -> int:
    """CPUs this process may run on (a cgroup/affinity mask counts, not the host's total)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def default_workers(kind: str = "files", share: int | None = None) -> int:
    """Encoding threads by what they feed. `video` (a container whose encoder runs its own
    threads, beside the renderer): half the cores, 1-8; a PNG `folder`, where compression is
    all the work: all cores but one, 1-16; a batch worker's `files`: its `share` of the cores
    (the cores over the batch's workers, LP_NUM_THREADS), else every core, 1-16."""
    n = cores()
    if kind == "video":
        return max(1, min(8, n // 2))
    if kind == "folder":
        return max(1, min(MAX_WORKERS, n - 1))
    return max(1, min(MAX_WORKERS, share if share is not None else n))


def pool(workers: int, name: str = "vkparallax-encode") -> ThreadPoolExecutor:
    """The encoding pool: `workers` threads named `name`-N."""
    return ThreadPoolExecutor(max(1, workers), thread_name_prefix=name)


@contextlib.contextmanager
def sigint_ignored() -> Iterator[None]:
    """A second Ctrl-C while a file is finished would leave a broken one: ignore it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, old)


def settle(futures: Sequence[Future]) -> None:
    """Cancel the futures not started and wait for the running ones, whatever stop signal
    arrives meanwhile (it is raised once they are done)."""
    stopped: BaseException | None = None
    for f in futures:
        f.cancel()
    pending = [f for f in futures if not f.done()]
    while pending:
        try:
            wait_futures(pending)
        except KeyboardInterrupt as e:  # (a Ctrl-C after SIGTERM): wait on, raise after
            stopped = stopped or e
        pending = [f for f in pending if not f.done()]
    if stopped is not None:
        raise stopped


class Writing:
    """One job's files being written into their temp files (an `Outputs`) on the pool, and
    then (`OutputStream.start`'s `then`) committed there too. `wait()` until they are
    written (raising what the writing raised); `abort()` cancels a writing not started,
    waits for one running, then removes every temp file. Satisfies the batch worker's
    pending-outputs protocol (commit, abort)."""

    def __init__(self, out: Outputs, writes: Sequence[tuple[Path, Callable[[Path], None]]]) -> None:
        self.out = out
        self._writes = list(writes)
        self.error: BaseException | None = None
        self._written = threading.Event()
        self.future: Future | None = None

    def _write(self) -> None:  # (on the pool)
        try:
            for path, write in self._writes:
                self.out.write(path, write)
        except BaseException as e:  # (raised where the job is finished: wait())
            self.error = e
        finally:
            self._written.set()

    def done(self) -> bool:
        return self._written.is_set()

    def wait(self) -> None:
        if self.future is not None and self.future.cancelled():
            raise RuntimeError("the writing was cancelled")
        self._written.wait()
        if self.error is not None:
            raise self.error

    def commit(self) -> None:
        self.wait()
        self.out.commit()

    def abort(self) -> None:
        try:
            if self.future is not None and not self.done():  # (not started, or writing)
                settle([self.future])
        finally:
            self.out.abort()


class OutputStream:
    """Jobs' files written on a pool of `workers` threads (default_workers("files")), while
    the caller renders the next job, each then finished on the pool too (`then`: the batch
    worker's commit and report) unless the stream was stopped. `fileno()` is readable once a
    job is done, so a loop can wait on it beside a socket (multiprocessing.connection.wait);
    `check()` raises what a `then` raised (the batch is gone, its socket closed)."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or default_workers("files")
        self._pool: ThreadPoolExecutor | None = None
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self._lock = threading.Lock()  # held by a `then` and by stop()
        self._stopped = False
        self._futures: set[Future] = set()
        self.error: BaseException | None = None

    def start(self, writing: Writing, then: Callable[[Writing], None] | None = None) -> None:
        """Write `writing`'s files on the pool, then call `then(writing)` there (one `then`
        at a time, none once stopped)."""
        if self._pool is None:
            self._pool = pool(self.workers)

        def task() -> None:
            writing._write()
            if then is None:
                return
            with self._lock:
                if self._stopped:
                    return
                try:
                    then(writing)
                except BaseException as e:  # no more `then`s: the caller stops (check())
                    self.error = self.error or e
                    self._stopped = True

        future = self._pool.submit(task)
        writing.future = future
        self._futures.add(future)
        future.add_done_callback(self._done)

    def _done(self, future: Future) -> None:
        self._futures.discard(future)
        with contextlib.suppress(OSError):  # (a full pipe is awake already)
            os.write(self._wake_w, b"x")

    def fileno(self) -> int:
        return self._wake_r

    def clear(self) -> None:
        """Empty the wake-up pipe."""
        with contextlib.suppress(OSError):
            while os.read(self._wake_r, 4096):
                pass

    def check(self) -> None:
        """Raise the first error a `then` raised."""
        if self.error is not None:
            raise self.error

    def join(self) -> None:
        """Wait until every job started is done (then `check()`)."""
        while self._futures:
            wait_futures(list(self._futures))
        self.check()

    def stop(self) -> None:
        """No more `then`: wait for one running, cancel the writings not started and wait
        for those running (their temp files are then the caller's to remove)."""
        with self._lock:
            self._stopped = True
        settle(list(self._futures))

    def close(self) -> None:
        """Stop, wait for the pool's threads to end and free it."""
        self.stop()
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        for fd in (self._wake_r, self._wake_w):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._wake_r = self._wake_w = -1
