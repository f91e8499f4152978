"""The output pipeline: rendering, readback and encoding overlap. The caller's thread renders
(`Renderer.frames` keeps two frames on the device: frame k+1 renders while frame k is read
back) and a pool of threads, sized to the cores, encodes and writes what was rendered before.
The encoders (fpng, Pillow, zlib, OpenEXR) release the GIL, so threads run them in parallel.

Two users, one pool policy (`default_workers`, `pool`):
- `animate` (animate/pipeline.py, FrameStream): frames prepared on the pool and fed to one
  container in order by a writer thread;
- a batch worker (batch/worker.py, batch/proc.py; `batch`, `preview` and `render --grid`
  jobs alike): each job's files written into their temp files on the pool (`OutputStream`,
  a `Writing` per job) while the worker renders the next job; the worker then commits them
  and reports the job, in order, with stop signals held (nothing else in the commit moves).

A stop (Ctrl-C, SIGTERM) while files are written on the pool: a write not started is cancelled,
one running is waited for (a thread still writing would leave its temp file behind after the
clean-up), then the temp files are removed; files already committed stay."""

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
    """One job's files being written into their temp files (an `Outputs`) on the pool.
    `wait()` until they are (raising what the writing raised), then `commit()` (the renames)
    or `abort()`. `abort()` while the writing runs waits for it first, then removes every
    temp file. Satisfies the batch worker's pending-outputs protocol (commit, abort)."""

    def __init__(self, out: Outputs, future: Future | None = None) -> None:
        self.out = out
        self.future = future

    def done(self) -> bool:
        return self.future is None or self.future.done()

    def wait(self) -> None:
        if self.future is not None:
            self.future.result()

    def commit(self) -> None:
        self.wait()
        self.out.commit()

    def abort(self) -> None:
        try:
            if self.future is not None:
                settle([self.future])
        finally:
            self.out.abort()


class OutputStream:
    """Jobs' files written on a pool of `workers` threads (default_workers("files")), while
    the caller renders the next job. `submit` returns the job's `Writing`; the caller commits
    them in its order. `fileno()` is readable once a submitted job's files are written, so a
    loop can wait on it beside a socket (multiprocessing.connection.wait)."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or default_workers("files")
        self._pool: ThreadPoolExecutor | None = None
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_r, False)
        os.set_blocking(self._wake_w, False)
        self.on_submit: Callable[[Outputs], None] | None = None
        """Test hook: called with a job's Outputs as its writing is handed to the pool."""

    def submit(
        self, out: Outputs, writes: Sequence[tuple[Path, Callable[[Path], object]]]
    ) -> Writing:
        """Write each (path, write) of `out` (paths already `add`ed) on the pool."""
        if self._pool is None:
            self._pool = pool(self.workers)

        def task() -> None:
            for path, write in writes:
                out.write(path, write)

        future = self._pool.submit(task)
        future.add_done_callback(self._wake)
        if self.on_submit is not None:
            self.on_submit(out)
        return Writing(out, future)

    def _wake(self, _: Future) -> None:
        with contextlib.suppress(OSError):  # (a full pipe is awake already)
            os.write(self._wake_w, b"x")

    def fileno(self) -> int:
        return self._wake_r

    def clear(self) -> None:
        """Empty the wake-up pipe (before looking at which writings are done)."""
        with contextlib.suppress(OSError):
            while os.read(self._wake_r, 4096):
                pass

    def close(self) -> None:
        """Wait for the pool's threads to end (every Writing settled first) and free it."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None
        for fd in (self._wake_r, self._wake_w):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._wake_r = self._wake_w = -1
