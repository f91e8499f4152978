"""What the scheduler (vkparallax.batch.run) needs of an executor, and the events it reads.

An executor owns N worker slots. Each slot holds one worker (a local process or a Ray actor)
running vkparallax.batch.worker.Worker; a slot whose worker died can be restarted with a
fresh one. The scheduler submits one job at a time to an idle slot and polls for events."""

from __future__ import annotations

import os
import re
import signal
from dataclasses import dataclass
from pathlib import Path

from .worker import Result, WorkerInfo


@dataclass
class Event:
    """ready: a slot's worker started (info); fatal: it could not start (error); begun: it
    started a job; done: a job's Result; died: the worker is gone (error says how), with the
    job it held, if any."""

    kind: str
    slot: int
    job: int | None = None
    result: Result | None = None
    info: WorkerInfo | None = None
    error: str | None = None


class Executor:
    """The interface (see the module docstring); `name` goes into the summary."""

    name = "executor"
    slots: int = 0

    def start(self, n: int) -> None:
        raise NotImplementedError

    def idle(self) -> list[int]:
        """Slots with a started worker and no job."""
        raise NotImplementedError

    def submit(self, slot: int, item: object) -> None:
        raise NotImplementedError

    def poll(self, timeout: float) -> list[Event]:
        raise NotImplementedError

    def restart(self, slot: int) -> None:
        """Start a fresh worker in a slot whose worker died."""
        raise NotImplementedError

    def pid(self, slot: int) -> int | None:
        raise NotImplementedError

    def drain(self) -> list[Event]:
        """After an interrupt: stop every worker now and return the 'done' events of jobs
        that finished before they stopped (their files are in place: record them)."""
        return []

    def close(self, *, kill: bool = False) -> None:
        raise NotImplementedError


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


def remove_temps(path: str) -> None:
    """Remove the temp files a killed worker left beside an output: output's temp files are
    .STEM-XXXXXXXX.SUFFIX (tempfile's 8 random characters) in the output's folder, a pattern
    no other output's temp file matches. The output itself is untouched."""
    p = Path(path)
    pattern = re.compile(rf"\.{re.escape(p.stem)}-[a-z0-9_]{{8}}{re.escape(p.suffix)}")
    try:
        for t in p.parent.iterdir():
            if pattern.fullmatch(t.name) and t.is_file():
                t.unlink(missing_ok=True)
    except OSError:
        pass


def input_bytes(path: str) -> bytes:
    """An input file's bytes to ship to a worker; b"" for one that cannot be read (the
    worker's loader then reports the bad file, as `render` would)."""
    try:
        return Path(path).read_bytes()
    except OSError:
        return b""


def cores() -> int:
    """CPUs this process may run on (a cgroup/affinity mask counts, not the host's total)."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1
