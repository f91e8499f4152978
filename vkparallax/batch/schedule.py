"""The scheduler every executor shares: jobs sent to a worker as it can take them (one at a
time, or as many as a local worker's encoders plus the one it renders: it reports them in
order), jobs of the material a worker already holds first (materials are loaded and
uploaded once per worker), a job lost
with its worker (killed, device lost) retried on another one, a job that fails on its own
recorded with its error while the rest go on, and --fail-fast stopping new dispatches.

Interrupts (Ctrl-C, SIGTERM) propagate out of `Scheduler.run`; what finished is already in
the records and the journal, and `inflight` says what was cut off."""

from __future__ import annotations

import time
from collections import Counter, OrderedDict, deque
from collections.abc import Callable
from pathlib import Path
from typing import TypeGuard

from .. import status
from ..errors import DeviceError, VkParallaxError, one_line
from ..output import Outputs
from .clips import Clip, runs
from .executor import Executor
from .items import (
    ChunkItem,
    Event,
    EventKind,
    Item,
    MaterialSpec,
    Outcome,
    Result,
    Status,
    WorkerInfo,
)
from .join import Joiner
from .progress import Progress
from .summary import Journal, Record

POLL_S = 0.2
START_TIMEOUT_S = 300.0
"""No worker ready after this long: the batch stops (a Ray cluster with no free resources for
the actors, a device that hangs while opening)."""
EARLY_DEATHS = 2
"""A slot whose worker dies this many times before it is ready is not restarted again."""
JOIN_AHEAD = 2
"""A video clip's chunks start at most this many chunks per worker ahead of the frame its
join has reached (its temp folder holds about that many chunks' frames at most)."""


def material_key(item: Item) -> MaterialSpec:
    return item.material


class Queue:
    """Pending jobs grouped by material, each group in file order."""

    def __init__(self, items: list[Item]) -> None:
        self._groups: OrderedDict[MaterialSpec, deque[Item]] = OrderedDict()
        for it in items:
            self._groups.setdefault(material_key(it), deque()).append(it)

    def __len__(self) -> int:
        return sum(len(g) for g in self._groups.values())

    def push_front(self, item: Item) -> None:
        """A retried job goes first (of its material)."""
        key = material_key(item)
        self._groups.setdefault(key, deque()).appendleft(item)
        self._groups.move_to_end(key, last=False)

    def take(
        self,
        prefer: MaterialSpec | None,
        busy: Counter,
        allowed: Callable[[Item], bool] = lambda item: True,
    ) -> Item | None:
        """The next job for a worker that last rendered material `prefer`: more of it, else
        the material the fewest other workers are on (ties: file order); items not
        `allowed` now (a clip's chunks too far ahead of its join) wait their turn."""
        firsts: dict[MaterialSpec, int] = {}
        for key, g in self._groups.items():
            for i, item in enumerate(g):
                if allowed(item):
                    firsts[key] = i
                    break
        if not firsts:
            return None
        key = prefer if prefer in firsts else min(firsts, key=lambda k: busy[k])
        g = self._groups[key]
        item = g[firsts[key]]
        del g[firsts[key]]
        if not g:
            del self._groups[key]
        return item

    def drain(self) -> list[Item]:
        out = [it for g in self._groups.values() for it in g]
        self._groups.clear()
        return out

    def remove(self, job: int) -> None:
        """Drop every pending item of a job (the chunks of a clip that failed)."""
        for key in list(self._groups):
            g = deque(it for it in self._groups[key] if it.job != job)
            if g:
                self._groups[key] = g
            else:
                del self._groups[key]


class Scheduler:
    def __init__(
        self,
        executor: Executor,
        items: list[Item],
        records: dict[int, Record],
        *,
        retries: int,
        fail_fast: bool,
        progress: Progress,
        journal: Journal,
        on_event: Callable[..., None] | None = None,
        clips: dict[int, Clip] | None = None,
    ) -> None:
        self.executor = executor
        self.queue = Queue(items)
        self.records = records
        self.clips = clips or {}
        self.interrupted = False
        self.retries = retries
        self.fail_fast = fail_fast
        self.progress = progress
        self.journal = journal
        self.on_event = on_event or (lambda kind, **kw: None)
        self.inflight: dict[int, list[Item]] = {}
        """Per slot, the items sent to its worker and not reported, in the order sent (a
        slot with none has no entry)."""
        self._begun: set[int] = set()  # id() of the items in flight whose worker began them
        self.infos: dict[int, WorkerInfo] = {}
        self.validation_errors = 0
        self._warned: set[str] = set()
        self.stopped: str | None = None  # why no more jobs are dispatched
        self._last_key: dict[int, MaterialSpec] = {}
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
        while True:
            self._poll_joins()
            working = self.inflight or (len(self.queue) and not self.stopped)
            if not working:
                if not self._joining():
                    break
                self._wait_joins(POLL_S)  # only clips' joins left: they run in this process
                continue
            if not self._alive:
                self._no_workers()
                continue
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
        self.interrupted = True
        for ev in events:
            if ev.kind == EventKind.DONE and ev.slot in self.inflight:
                self._handle(ev)

    def _no_workers(self) -> None:
        if not self._ever_ready:
            raise DeviceError(f"no worker could start: {self._last_error}")
        why = f"no worker left ({self._last_error})"
        for item in self.queue.drain():
            clip = self.clips.get(item.job) if isinstance(item, ChunkItem) else None
            if clip is not None:
                if not clip.recorded:
                    self._clip_failed(clip, why)
                continue
            rec = self.records[item.job]
            rec.status, rec.error = Status.FAILED, why
            self.journal.add(rec)

    def _dispatch(self) -> None:
        """Fill the slots that can take an item, the emptiest first, one item per slot per
        round: a worker holding jobs gets another only when none is left without. A clip's
        chunk goes only to a worker holding nothing, and alone (animate overlaps its frames
        itself)."""
        busy = Counter(self._last_key[s] for s in self.inflight if s in self._last_key)
        sent = True
        while sent and len(self.queue):
            sent = False
            for slot in sorted(self.executor.idle(), key=lambda s: len(self.inflight.get(s, ()))):
                held = self.inflight.get(slot, [])
                if any(isinstance(it, ChunkItem) for it in held):
                    continue
                allowed = self._may_run if not held else self._may_follow
                item = self.queue.take(self._last_key.get(slot), busy, allowed)
                if item is None:
                    continue
                key = material_key(item)
                self._last_key[slot] = key
                busy[key] += 1
                self.inflight.setdefault(slot, []).append(item)
                if isinstance(item, ChunkItem):
                    self.clips[item.job].running += 1
                self.executor.submit(slot, item)
                sent = True
                attempt = f" (attempt {item.attempt})" if item.attempt > 1 else ""
                self.progress.worker(slot, f"pid {self.executor.pid(slot)}: {item.label}{attempt}")

    def _may_follow(self, item: Item) -> bool:
        """What a worker already holding jobs may be sent: no clip's chunk."""
        return not isinstance(item, ChunkItem)

    def _handle(self, ev: Event) -> None:
        slot = ev.slot
        if ev.kind == EventKind.READY:
            assert ev.info is not None  # a READY event carries the worker's info
            self._starting.discard(slot)
            self._early_deaths[slot] = 0
            self.infos[slot] = ev.info
            self._ever_ready = True
            self.progress.worker(slot, f"pid {ev.info.pid}: ready")
            self.on_event("ready", slot=slot, pid=ev.info.pid)
        elif ev.kind == EventKind.FATAL:
            self._alive.discard(slot)
            self._last_error = ev.error or "unknown error"
            self.progress.note(f"worker {slot} could not start: {ev.error}")
            self.progress.worker(slot, "could not start")
        elif ev.kind == EventKind.BEGUN:
            item = next((it for it in self.inflight.get(slot, []) if it.job == ev.job), None)
            if item is not None:
                self._begun.add(id(item))
                chunk = {"chunk": item.chunk, "frames": item.span} if self._is_chunk(item) else {}
                self.on_event(
                    "begun",
                    job=item.name,
                    index=item.job,
                    slot=slot,
                    pid=self.executor.pid(slot),
                    attempt=item.attempt,
                    **chunk,
                )
        elif ev.kind == EventKind.DONE:
            # recorded before it leaves `inflight`: an interrupt in between loses nothing
            held = self.inflight[slot]
            item = next((it for it in held if it.job == ev.job), held[0])  # (the oldest)
            res = ev.result
            assert res is not None  # a DONE event carries its result
            self.validation_errors += res.validation_errors
            self._say(res.warnings)
            if self._is_chunk(item):
                self.clips[item.job].running -= 1
            if res.status == Outcome.LOST:
                self._lost(item, f"worker {slot} lost its device: {res.error}")
            elif self._is_chunk(item):
                self._chunk_done(item, res, slot)
            else:
                self._finish(item, res, slot)
            held.remove(item)
            self._begun.discard(id(item))
            if not held:
                del self.inflight[slot]
                self.progress.worker(slot, f"pid {self.executor.pid(slot)}: idle")
        elif ev.kind == EventKind.DIED:
            self._alive.discard(slot)
            self._last_error = ev.error or "a worker died"
            if slot in self._starting:
                self._early_deaths[slot] += 1
            items = self.inflight.pop(slot, [])
            self.progress.worker(slot, "died")
            name = items[0].name if items else None
            self.on_event("died", slot=slot, job=name, error=ev.error)
            begun = [it for it in items if id(it) in self._begun] or items[:1]
            for item in reversed(items):  # (retried in the order they were sent)
                if self._is_chunk(item):
                    self.clips[item.job].running -= 1
                item.remove_temps()
                if any(item is b for b in begun):
                    self._lost(item, ev.error or "its worker died")
                else:  # sent behind the ones it was working on, never started: no attempt
                    self.queue.push_front(item)
                self._begun.discard(id(item))
            again = self._early_deaths[slot] < EARLY_DEATHS and self._restart_budget > 0
            if len(self.queue) and not self.stopped and again:
                self._restart_budget -= 1
                self.executor.restart(slot)
                self._alive.add(slot)
                self._starting.add(slot)
                self.progress.worker(slot, "restarting")

    # -- outcomes --------------------------------------------------------------------------
    def _lost(self, item: Item | ChunkItem, why: str) -> None:
        rec = self.records[item.job]
        clip = None
        if self._is_chunk(item):
            clip = self.clips[item.job]
            why = f"frames {item.span}: {why}"
            clip.lost.update(item.frames)  # some may be written: gone if the clip fails
        rec.retried.append(why)
        rec.attempts = max(rec.attempts, item.attempt)
        if clip is not None and clip.failed:  # the clip failed meanwhile: no retry
            self._settle(clip)
            return
        if item.attempt <= self.retries:
            item.attempt += 1
            self.queue.push_front(item)
            self.progress.note(f"retrying {item.label}: {why}")
            return
        error = f"{why} (gave up after {item.attempt} attempts)"
        if clip is not None:
            self._clip_failed(clip, error)
        else:
            self._failed(rec, error)

    def _say(self, warnings: list[str]) -> None:
        """A job's warnings, each once per batch (none under -q, as for `render`)."""
        for line in warnings:
            if line not in self._warned and not status.quiet():
                self.progress.note(line)
            self._warned.add(line)

    def _failed(self, rec: Record, error: str, slot: int | None = None) -> None:
        rec.status, rec.error = Status.FAILED, error
        self.journal.add(rec)
        self.progress.done(False)
        self.progress.note(f"failed: {rec.job}: {error}")
        self.on_event("done", job=rec.job, index=rec.index, status="failed", error=error, slot=slot)
        if self.fail_fast and not self.stopped:
            self.stopped = f"--fail-fast stopped the batch after job {rec.job} failed"

    def _finish(self, item: Item, res: Result, slot: int) -> None:
        rec = self.records[item.job]
        rec.attempts = item.attempt
        info = self.infos.get(slot)
        host = f" on {info.host}" if info is not None and self.executor.name == "ray" else ""
        rec.worker = f"{self.executor.name} {slot} pid {self.executor.pid(slot)}{host}"
        rec.gpu_ms, rec.wall_ms, rec.job_ms = res.gpu_ms, res.wall_ms, res.job_ms
        _commit_shipped(res)
        if res.status != Outcome.OK:
            item.remove_temps()
            self._failed(rec, res.error or "failed", slot)
            return
        rec.status, rec.error = Status.OK, ""
        self.journal.add(rec)
        self.progress.done(True)
        self.on_event("done", job=rec.job, index=rec.index, status="ok", error="", slot=slot)

    # -- clips (animate jobs: chunks of frames, joined in order) ----------------------------
    @staticmethod
    def _is_chunk(item: Item) -> TypeGuard[ChunkItem]:
        return isinstance(item, ChunkItem)

    def _may_run(self, item: Item | ChunkItem) -> bool:
        """A video's chunk runs only within JOIN_AHEAD chunks per worker of its join, so the
        frames waiting on disk stay bounded when the encoder is the slow part."""
        if not isinstance(item, ChunkItem) or not item.raw:
            return True
        clip = self.clips[item.job]
        joined = clip.joiner.position if clip.joiner is not None else 0
        window = JOIN_AHEAD * max(1, self.executor.slots) * max(1, clip.per_chunk)
        return item.frames[0] - joined < window

    def _chunk_done(self, item: ChunkItem, res: Result, slot: int) -> None:
        clip, rec = self.clips[item.job], self.records[item.job]
        rec.attempts = max(rec.attempts, item.attempt)
        clip.add_timing(res.gpu_ms, res.wall_ms, res.job_ms)
        worker = f"{self.executor.name} {slot} pid {self.executor.pid(slot)}"
        if worker not in clip.workers:
            clip.workers.append(worker)
        rec.worker = ", ".join(clip.workers)
        rec.gpu_ms, rec.wall_ms, rec.job_ms = clip.gpu_ms, clip.wall_ms, clip.job_ms
        _commit_shipped(res)
        if clip.failed:  # another chunk failed the clip: this one's frames go with the rest
            if res.status == Outcome.OK:
                clip.done.update(item.frames)
            item.remove_temps()
            self._settle(clip)
            return
        if res.status != Outcome.OK:
            item.remove_temps()
            self._clip_failed(clip, f"frames {item.span}: {res.error or 'failed'}", slot)
            return
        clip.done.update(item.frames)
        clip.chunks_done += 1
        if clip.folder:
            rec.frames_done = clip.ranges()
            if clip.complete:
                self._clip_ok(clip, slot)
            else:
                self.journal.add(rec, status=Status.PARTIAL)
            return
        if self.interrupted:
            return  # the batch is stopping: no join is started now
        try:
            if clip.joiner is None:
                clip.joiner = Joiner(clip)
            clip.joiner.add(item.frames)
        except VkParallaxError as e:
            self._clip_failed(clip, one_line(e), slot)

    def _clip_failed(self, clip: Clip, error: str, slot: int | None = None) -> None:
        """A chunk failed for good: the clip fails (one line), its other chunks are dropped
        and what this run wrote goes once no chunk of it is on a worker."""
        clip.failed = error
        clip.recorded = True
        self.queue.remove(clip.index)
        if clip.joiner is not None:
            clip.joiner.cancel()
        rec = self.records[clip.index]
        if clip.folder:
            rec.frames_done = runs(clip.kept)
        self._failed(rec, error, slot)
        self._settle(clip)

    def _settle(self, clip: Clip) -> None:
        if clip.failed and not clip.running and not clip.settled:
            clip.discard()

    def _clip_ok(self, clip: Clip, slot: int | None = None) -> None:
        rec = self.records[clip.index]
        clip.recorded = True
        clip.remove_temp()
        rec.status, rec.error = Status.OK, ""
        if clip.folder:
            rec.frames_done = clip.ranges()
        self.journal.add(rec)
        self.progress.done(True)
        self.on_event("done", job=rec.job, index=rec.index, status="ok", error="", slot=slot)

    def _joining(self) -> bool:
        """A clip whose frames are all rendered is still being encoded."""
        return any(c.complete and not c.recorded and c.joiner for c in self.clips.values())

    def _wait_joins(self, timeout: float) -> None:
        for c in self.clips.values():
            if c.complete and not c.recorded and c.joiner is not None:
                c.joiner.wait(timeout)
                return

    def _poll_joins(self) -> None:
        for clip in self.clips.values():
            j = clip.joiner
            if j is None or clip.recorded or j.running:
                continue
            if j.ok:
                self._clip_ok(clip)
            else:  # an error, or a join that ended short of the last frame
                why = one_line(j.error) if j.error is not None else "the join stopped early"
                self._clip_failed(clip, f"writing {clip.output}: {why}")


def _commit_shipped(res: Result) -> None:
    """Writes an ok result's shipped files; a failure to write them fails the result."""
    if res.status == Outcome.OK and res.files:
        try:
            _write_files(res.files)
        except (VkParallaxError, OSError) as e:
            res.status, res.error = Outcome.FAILED, one_line(e)


def _write_files(files: dict[str, bytes]) -> None:
    """Shipped outputs (bytes from a worker with no shared file system), committed together."""
    with Outputs() as out:
        for p in files:
            out.add(Path(p), "output")
        for p, data in files.items():

            def write(tmp: Path, data: bytes = data) -> None:
                Path(tmp).write_bytes(data)

            out.write(Path(p), write)
