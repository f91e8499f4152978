"""A local worker process: `python -m vkparallax.batch.proc FD DEVICE VALIDATE [PARENT]`.

Started by the local executor with its environment already set (LP_NUM_THREADS is read by
lavapipe when the device is created, so it must be in the environment before the Worker opens
its Vulkan context: it is, from the first instruction). It talks to the parent over the
socket FD: it sends ("ready", WorkerInfo) or ("fatal", error); then for each WorkItem it
receives it sends ("begun", job) and, once its files are committed, ("done", Result) -- a
failed job's at once, so not always in the order they came; None or a closed socket ends
it. It renders the next item while earlier ones' files are written and committed on its
pool of WorkerInfo.encoders threads.
SIGTERM stops it cleanly (a job's temp files are removed); the parent sees any other death
as the socket closing. PARENT is the batch's pid: the worker dies with it and publishes
nothing once it is gone (vkparallax.batch.lifeline)."""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Callable
from multiprocessing.connection import Connection, wait

from .. import signals
from ..errors import VkParallaxError, one_line
from ..outstream import Writing
from .items import ChunkItem, EventKind, Outcome, Result, WorkerInfo
from .lifeline import Orphaned, bind
from .worker import Job, Worker


def serve(
    conn: Connection, device: str, validate: bool, alive: Callable[[], bool] | None = None
) -> int:
    """The worker loop; returns the process exit code. `alive()` says the batch is still
    there (checked before a job's outputs are published).

    Jobs overlap: job N+1 renders while job N's files are written on the worker's pool (its
    OutputStream; the parent sends up to WorkerInfo.encoders + 1 jobs), where job N is then
    committed and reported, as soon as its files are written, with the same rule as here: its
    files in place and its parent told, or neither (stop() waits for a report under way). A
    stop signal removes the temp files of every job not reported yet (those reported stay)."""

    # SIGTERM is how the parent stops a worker: make sure it is not inherited as ignored
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signals.install()
    try:
        worker = Worker(device, validate=validate, alive=alive)
    except VkParallaxError as e:
        conn.send((EventKind.FATAL, one_line(e)))
        return 1
    jobs: list[Job] = []  # overlapped, not finished yet: abandoned on a stop
    lock = threading.Lock()  # one message at a time: the pool's reports and this thread's

    def send(message: tuple[EventKind, WorkerInfo | Result | int]) -> None:
        with lock:
            conn.send(message)

    def deliver(result: Result) -> None:
        send((EventKind.DONE, result))

    try:
        send((EventKind.READY, worker.info()))
        while True:
            ready = wait([conn, worker.stream.fileno()])
            worker.stream.clear()
            worker.stream.check()  # a report that failed there: the batch is gone
            jobs = [j for j in jobs if j.out is not None]
            if conn not in ready:
                continue
            try:
                item = conn.recv()
            except (EOFError, OSError):
                return 0  # the parent is gone (what is not reported is removed)
            if item is None:
                worker.stream.join()
                return 0
            send((EventKind.BEGUN, item.job))
            if isinstance(item, ChunkItem):  # a clip's frames: animate overlaps them itself
                job = worker.begin(item)
            else:
                job = worker.begin(item, overlap=deliver)
            if isinstance(job.out, Writing):
                jobs.append(job)  # written, committed and reported on the pool
            else:
                worker.finish(job, deliver)  # nothing to write (failed, shipped, a chunk)
            if job.result.status == Outcome.LOST:
                worker.stream.join()
                return 1  # the device is gone: a fresh worker takes over
    except KeyboardInterrupt as e:
        return signals.exit_code(e)
    except (BrokenPipeError, ConnectionResetError):
        return 0
    except Orphaned:
        return 1
    finally:
        try:
            worker.stream.stop()  # no report after this; writings settled
            worker.abandon(jobs)
        finally:
            worker.close()


def main(argv: list[str]) -> int:
    alive = None
    if len(argv) > 3:  # first: before anything can take time, tie this process to the batch
        alive = bind(int(argv[3]))
    fd, device, validate = int(argv[0]), argv[1], argv[2] == "1"
    return serve(Connection(fd), device, validate, alive)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
