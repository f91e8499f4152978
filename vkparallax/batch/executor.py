"""The execute stage's one interface: what the scheduler (vkparallax.batch.schedule) needs of
an executor, a typing.Protocol that the local pool and Ray both implement, and the helpers
they share.

An executor owns N worker slots. Each slot holds one worker (a local process or a Ray actor)
running vkparallax.batch.worker.Worker; a slot whose worker died can be restarted with a
fresh one. The scheduler submits one item at a time to an idle slot and polls for Events
(vkparallax.batch.items)."""

from __future__ import annotations

import signal
from pathlib import Path
from typing import Protocol

from ..outstream import cores  # noqa: F401 (re-exported: the batch reads the CPU count here)
from .items import Event, Item


class Executor(Protocol):
    """The one interface of the local pool (local.LocalExecutor) and Ray
    (cluster.RayExecutor); `name` goes into the summary, `slots` is set by `start`."""

    name: str
    slots: int

    def start(self, n: int) -> None:
        """Start n workers, one per slot (each reports ready or fatal through `poll`)."""

    def idle(self) -> list[int]:
        """Slots with a started worker and no job."""

    def submit(self, slot: int, item: Item) -> None:
        """Send one item to an idle slot's worker."""

    def poll(self, timeout: float) -> list[Event]:
        """What happened since the last poll, waiting up to `timeout` s for something."""

    def restart(self, slot: int) -> None:
        """Start a fresh worker in a slot whose worker died."""

    def pid(self, slot: int) -> int | None:
        """The process id of a slot's worker, once known."""

    def drain(self) -> list[Event]:
        """After an interrupt: stop every worker now and return the done events of jobs
        that finished before they stopped (their files are in place: record them)."""

    def close(self, *, kill: bool = False) -> None:
        """Stop every worker: politely, or with kill=True at once."""


def died_how(returncode: int | None) -> str:
    """'killed by SIGKILL', 'exited with status 1', ..."""
    if returncode is None:
        return "stopped answering"
    if returncode < 0:
        try:
            return f"killed by {signal.Signals(-returncode).name}"
        except ValueError:
            return f"killed by signal {-returncode}"
    return f"exited with status {returncode}"


def input_bytes(path: str) -> bytes:
    """An input file's bytes to ship to a worker; b"" for one that cannot be read (the
    worker's loader then reports the bad file, as `render` would)."""
    try:
        return Path(path).read_bytes()
    except OSError:
        return b""
