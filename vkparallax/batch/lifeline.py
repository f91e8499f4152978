"""A local worker's tie to the batch that started it: it dies with the batch and never
publishes an output once the batch is gone.

Each worker runs in its own session (a Ctrl-C on the terminal reaches only the batch, which
then stops its workers cleanly), so a `kill -9` of the batch reaches no worker: without this
tie an orphan went on rendering its job and renamed its file into the output folder seconds
later -- over the file of a later batch that wrote the same name.

Three layers, in the worker (`bind`, its first instructions):

- Linux: `prctl(PR_SET_PDEATHSIG, SIGKILL)` (through ctypes: the standard library has no
  binding, and python-prctl is an extension module for one call). The kernel then kills the
  worker the moment its parent goes. The signal fires when the parent *thread* that forked
  the worker ends, not the process: the local executor therefore starts every worker from
  one thread that lives as long as the process (`spawn`), whichever thread runs the batch.
  The parent may die between the fork and the prctl: the parent pid is checked after it.
- Everywhere: a watchdog thread polls os.getppid() (it changes when the parent dies and the
  worker is re-parented) every WATCH_S seconds and kills the worker.
- Before publishing (Worker.run's commit): `alive()` -- still the child of that parent --
  or the job's temp files are removed and the worker exits (Orphaned), nothing written."""

from __future__ import annotations

import ctypes
import os
import signal
import sys
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

WATCH_S = 0.2
"""How often the watchdog looks at the parent pid."""
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>

T = TypeVar("T")


class Orphaned(Exception):
    """The batch that started this worker is gone: its job's outputs were not published."""


def set_death_signal(sig: int = signal.SIGKILL) -> bool:
    """Ask the kernel to send `sig` to this process when its parent thread ends (Linux;
    False elsewhere or when the call fails)."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def bind(parent: int) -> Callable[[], bool]:
    """Tie this process to `parent` (its parent's pid when it was started): killed when the
    parent dies (death signal and watchdog), at once if it already has. Returns `alive()`,
    True while the parent is still this process's parent."""

    def alive() -> bool:
        return os.getppid() == parent

    set_death_signal()
    if not alive():  # it died before the death signal was armed
        os.kill(os.getpid(), signal.SIGKILL)

    def watch() -> None:
        while alive():
            threading.Event().wait(WATCH_S)
        os.kill(os.getpid(), signal.SIGKILL)

    threading.Thread(target=watch, name="vkparallax-lifeline", daemon=True).start()
    return alive


_SPAWNER: dict[int, ThreadPoolExecutor] = {}
"""Per process (a forked child gets its own: the parent's thread is not in it), the one
thread every local worker is started from: it lives as long as the process (a pool thread
waits for work until the interpreter exits), so a worker's death signal fires when the
process ends, not when the thread that happened to run a batch does."""
_LOCK = threading.Lock()


def spawn(start: Callable[[], T]) -> T:
    """`start()` (a subprocess.Popen) run on the spawning thread; its result or exception."""
    with _LOCK:
        pool = _SPAWNER.get(os.getpid())
        if pool is None:
            _SPAWNER.clear()
            pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="vkparallax-spawn")
            _SPAWNER[os.getpid()] = pool
    return pool.submit(start).result()
