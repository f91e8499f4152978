"""The scheduler every executor shares: one job at a time per worker, jobs of the material a
worker already holds first (materials are loaded and uploaded once per worker), a job lost
with its worker (killed, device lost) retried on another one, a job that fails on its own
recorded with its error while the rest go on, and --fail-fast stopping new dispatches.

Interrupts (Ctrl-C, SIGTERM) propagate out of `Scheduler.run`; what finished is already in
the records and the journal, and `inflight` says what was cut off."""

from __future__ import annotations

import json
import time
from collections import Counter, OrderedDict, deque
from collections.abc import Callable
from pathlib import Path

from ..errors import DeviceError, VkParallaxError, one_line
from ..output import Outputs
from .executor import Event, Executor, remove_temps
from .prepare import WorkItem
from .progress import Progress
from .summary import Journal, Record
from .worker import Result, WorkerInfo

POLL_S = 0.2
START_TIMEOUT_S = 300.0
"""No worker ready after this long: the batch stops (a Ray cluster with no free resources for
the actors, a device that hangs while opening)."""
EARLY_DEATHS = 2
"""A slot whose worker dies this many times before it is ready is not restarted again."""


def material_key(item: WorkItem) -> str:
    return json.dumps(item.material, sort_keys=True)


class Queue:
    """Pending jobs grouped by material, each group in file order."""

    def __init__(self, items: list[WorkItem]) -> None:
        self._groups: OrderedDict[str, deque[WorkItem]] = OrderedDict()
        for it in items:
            self._groups.setdefault(material_key(it), deque()).append(it)

    def __len__(self) -> int:
        return sum(len(g) for g in self._groups.values())

    def push_front(self, item: WorkItem) -> None:
        """A retried job goes first (of its material)."""
        key = material_key(item)
        self._groups.setdefault(key, deque()).appendleft(item)
        self._groups.move_to_end(key, last=False)

    def take(self, prefer: str | None, busy: Counter) -> WorkItem | None:
        """The next job for a worker that last rendered material `prefer`: more of it, else
        the material the fewest other workers are on (ties: file order)."""
        groups = {k: g for k, g in self._groups.items() if g}
        if not groups:
            return None
        key = prefer if prefer in groups else min(groups, key=lambda k: busy[k])
        item = groups[key].popleft()
        if not self._groups[key]:
            del self._groups[key]
        return item

    def drain(self) -> list[WorkItem]:
        out = [it for g in self._groups.values() for it in g]
        self._groups.clear()
        return out


class Scheduler:
    def __init__(
        self,
        executor: Executor,
        items: list[WorkItem],
        records: dict[int, Record],
        *,
        retries: int,
        fail_fast: bool,
        progress: Progress,
        journal: Journal,
        on_event: Callable[..., None] | None = None,
    ) -> None:
        self.executor = executor
        self.queue = Queue(items)
        self.records = records
        self.retries = retries
        self.fail_fast = fail_fast
        self.progress = progress
        self.journal = journal
        self.on_event = on_event or (lambda kind, **kw: None)
        self.inflight: dict[int, WorkItem] = {}
        self.infos: dict[int, WorkerInfo] = {}
        self.validation_errors = 0
        self.stopped: str | None = None  # why no more jobs are dispatched
        self._last_key: dict[int, str] = {}
        self._alive: set[int] = set()
        self._ever_ready = False
        self._last_error = ""
        self._restart_budget = (retries + 1) * max(1, len(items)) + executor.slots
        self._starting: set[int] = set()
        self._early_deaths: Counter = Counter()
        self._t0 = time.monotonic()

    # -- the loop --------------------------------------------------------------------------
    def run(self, slots: int) -> None:
        self.executor.start(slots)
        self._alive = set(range(slots))
        self._starting = set(range(slots))
        while self.inflight or (len(self.queue) and not self.stopped):
            if not self._alive:
                self._no_workers()
                break
            if not self._ever_ready and time.monotonic() - self._t0 > START_TIMEOUT_S:
                raise DeviceError(
                    f"no worker started in {START_TIMEOUT_S:.0f} s ({self.executor.name}: "
                    "are the resources the workers ask for free?)"
                )
            if not self.stopped:
                self._dispatch()
            for ev in self.executor.poll(POLL_S):
                self._handle(ev)

    def late(self, events: list[Event]) -> None:
        """Record jobs an interrupt cut short after they finished (Executor.drain)."""
        self.on_event = lambda kind, **kw: None
        for ev in events:
            if ev.kind == "done" and ev.slot in self.inflight:
                self._handle(ev)

    def _no_workers(self) -> None:
        if not self._ever_ready:
            raise DeviceError(f"no worker could start: {self._last_error}")
        for item in self.queue.drain():
            rec = self.records[item.job]
            rec.status, rec.error = "failed", f"no worker left ({self._last_error})"
            self.journal.add(rec)

    def _dispatch(self) -> None:
        busy = Counter(self._last_key[s] for s in self.inflight if s in self._last_key)
        for slot in self.executor.idle():
            if slot in self.inflight:
                continue
            item = self.queue.take(self._last_key.get(slot), busy)
            if item is None:
                return
            key = material_key(item)
            self._last_key[slot] = key
            busy[key] += 1
            self.inflight[slot] = item
            self.executor.submit(slot, item)
            attempt = f" (attempt {item.attempt})" if item.attempt > 1 else ""
            self.progress.worker(slot, f"pid {self.executor.pid(slot)}: {item.name}{attempt}")

    def _handle(self, ev: Event) -> None:
        slot = ev.slot
        if ev.kind == "ready":
            self._starting.discard(slot)
            self._early_deaths[slot] = 0
            self.infos[slot] = ev.info
            self._ever_ready = True
            self.progress.worker(slot, f"pid {ev.info.pid}: ready")
            self.on_event("ready", slot=slot, pid=ev.info.pid)
        elif ev.kind == "fatal":
            self._alive.discard(slot)
            self._last_error = ev.error or "unknown error"
            self.progress.note(f"worker {slot} could not start: {ev.error}")
            self.progress.worker(slot, "could not start")
        elif ev.kind == "begun":
            item = self.inflight.get(slot)
            if item is not None:
                self.on_event(
                    "begun",
                    job=item.name,
                    index=item.job,
                    slot=slot,
                    pid=self.executor.pid(slot),
                    attempt=item.attempt,
                )
        elif ev.kind == "done":
            # recorded before it leaves `inflight`: an interrupt in between loses nothing
            item = self.inflight[slot]
            res = ev.result
            self.validation_errors += res.validation_errors
            if res.status == "lost":
                self._lost(item, f"worker {slot} lost its device: {res.error}")
            else:
                self._finish(item, res, slot)
            del self.inflight[slot]
            self.progress.worker(slot, f"pid {self.executor.pid(slot)}: idle")
        elif ev.kind == "died":
            self._alive.discard(slot)
            self._last_error = ev.error or "a worker died"
            if slot in self._starting:
                self._early_deaths[slot] += 1
            item = self.inflight.pop(slot, None)
            self.progress.worker(slot, "died")
            self.on_event("died", slot=slot, job=item.name if item else None, error=ev.error)
            if item is not None:
                for p in item.outputs:
                    remove_temps(p)
                self._lost(item, ev.error or "its worker died")
            again = self._early_deaths[slot] < EARLY_DEATHS and self._restart_budget > 0
            if len(self.queue) and not self.stopped and again:
                self._restart_budget -= 1
                self.executor.restart(slot)
                self._alive.add(slot)
                self._starting.add(slot)
                self.progress.worker(slot, "restarting")

    # -- outcomes --------------------------------------------------------------------------
    def _lost(self, item: WorkItem, why: str) -> None:
        rec = self.records[item.job]
        rec.retried.append(why)
        rec.attempts = item.attempt
        if item.attempt <= self.retries:
            item.attempt += 1
            self.queue.push_front(item)
            self.progress.note(f"retrying {item.name}: {why}")
            return
        self._failed(rec, f"{why} (gave up after {item.attempt} attempts)")

    def _failed(self, rec: Record, error: str, slot: int | None = None) -> None:
        rec.status, rec.error = "failed", error
        self.journal.add(rec)
        self.progress.done(False)
        self.progress.note(f"failed: {rec.job}: {error}")
        self.on_event("done", job=rec.job, index=rec.index, status="failed", error=error, slot=slot)
        if self.fail_fast and not self.stopped:
            self.stopped = f"--fail-fast stopped the batch after job {rec.job} failed"

    def _finish(self, item: WorkItem, res: Result, slot: int) -> None:
        rec = self.records[item.job]
        rec.attempts = item.attempt
        info = self.infos.get(slot)
        host = f" on {info.host}" if info is not None and self.executor.name == "ray" else ""
        rec.worker = f"{self.executor.name} {slot} pid {self.executor.pid(slot)}{host}"
        rec.gpu_ms, rec.wall_ms, rec.job_ms = res.gpu_ms, res.wall_ms, res.job_ms
        if res.status == "ok" and res.files:
            try:
                _write_files(res.files)
            except (VkParallaxError, OSError) as e:
                res.status, res.error = "failed", one_line(e)
        if res.status != "ok":
            for p in item.outputs:
                remove_temps(p)
            self._failed(rec, res.error or "failed", slot)
            return
        rec.status, rec.error = "ok", ""
        self.journal.add(rec)
        self.progress.done(True)
        self.on_event("done", job=rec.job, index=rec.index, status="ok", error="", slot=slot)


def _write_files(files: dict[str, bytes]) -> None:
    """Shipped outputs (bytes from a worker with no shared file system), committed together."""
    with Outputs() as out:
        for p in files:
            out.add(Path(p), "output")
        for p, data in files.items():
            out.write(Path(p), lambda tmp, data=data: Path(tmp).write_bytes(data))
