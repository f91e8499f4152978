"""A local worker process: `python -m vkparallax.batch.proc FD DEVICE VALIDATE [PARENT]`.

Started by the local executor with its environment already set (LP_NUM_THREADS is read by
lavapipe when the device is created, so it must be in the environment before the Worker opens
its Vulkan context: it is, from the first instruction). It talks to the parent over the
socket FD: it sends ("ready", WorkerInfo) or ("fatal", error); then for each WorkItem it
receives it sends ("begun", job) and ("done", Result); None or a closed socket ends it.
SIGTERM stops it cleanly (a job's temp files are removed); the parent sees any other death
as the socket closing. PARENT is the batch's pid: the worker dies with it and publishes
nothing once it is gone (vkparallax.batch.lifeline)."""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable
from multiprocessing.connection import Connection

from .. import signals
from ..errors import VkParallaxError, one_line
from .items import EventKind, Outcome
from .lifeline import Orphaned, bind
from .worker import Worker


def serve(
    conn: Connection, device: str, validate: bool, alive: Callable[[], bool] | None = None
) -> int:
    """The worker loop; returns the process exit code. `alive()` says the batch is still
    there (checked before a job's outputs are published)."""

    # SIGTERM is how the parent stops a worker: make sure it is not inherited as ignored
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signals.install()
    try:
        worker = Worker(device, validate=validate, alive=alive)
    except VkParallaxError as e:
        conn.send((EventKind.FATAL, one_line(e)))
        return 1
    try:
        conn.send((EventKind.READY, worker.info()))
        while True:
            try:
                item = conn.recv()
            except (EOFError, OSError):
                return 0  # the parent is gone
            if item is None:
                return 0
            conn.send((EventKind.BEGUN, item.job))
            result = worker.run(item, deliver=lambda r: conn.send((EventKind.DONE, r)))
            if result.status == Outcome.LOST:
                return 1  # the device is gone: a fresh worker takes over
    except KeyboardInterrupt as e:
        return signals.exit_code(e)
    except (BrokenPipeError, ConnectionResetError):
        return 0
    except Orphaned:
        return 1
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
