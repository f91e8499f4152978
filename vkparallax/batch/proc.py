"""A local worker process: `python -m vkparallax.batch.proc FD DEVICE VALIDATE`.

Started by the local executor with its environment already set (LP_NUM_THREADS is read by
lavapipe when the device is created, so it must be in the environment before the Worker opens
its Vulkan context: it is, from the first instruction). It talks to the parent over the
socket FD: it sends ("ready", WorkerInfo) or ("fatal", error); then for each WorkItem it
receives it sends ("begun", job) and ("done", Result); None or a closed socket ends it.
SIGTERM stops it cleanly (a job's temp files are removed); the parent sees any other death
as the socket closing."""

from __future__ import annotations

import signal
import sys
from multiprocessing.connection import Connection


def serve(conn: Connection, device: str, validate: bool) -> int:
    """The worker loop; returns the process exit code."""
    from .. import signals
    from ..errors import VkParallaxError, one_line
    from .items import EventKind, Outcome
    from .worker import Worker

    # SIGTERM is how the parent stops a worker: make sure it is not inherited as ignored
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signals.install()
    try:
        worker = Worker(device, validate=validate)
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
    finally:
        worker.close()


def main(argv: list[str]) -> int:
    fd, device, validate = int(argv[0]), argv[1], argv[2] == "1"
    return serve(Connection(fd), device, validate)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
