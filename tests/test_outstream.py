"""The output pipeline (vkparallax.outstream): a batch worker renders job N+1 while job N's
files are written on its pool, commits and reports them in order; a stop while files are
written leaves no temp file and keeps what was committed; a --grid's cells go through
Renderer.frames with the same bytes as one render each. Ordered by hooks and events, never
by timing."""

from __future__ import annotations

import os
import signal
import socket
import threading
from multiprocessing.connection import Connection
from pathlib import Path

import numpy as np
import pytest
from batchkit import write

from vkparallax import outstream
from vkparallax.batch import load_jobs
from vkparallax.batch import proc as worker_proc
from vkparallax.batch.items import EventKind
from vkparallax.batch.plan import plan
from vkparallax.batch.worker import Worker
from vkparallax.output import Outputs

WAIT_S = 60.0  # (bounds on waits: the order is asserted, never a time)
STALL_S = 15.0  # how long a stalled encoder waits at most for what it waits for

JOBS = """
[defaults]
size = "48x32"
material = "bricks"
[[job]]
output = "a.png"
[[job]]
output = "b.png"
mode = 2
[[job]]
output = "c.png"
grid = true
"""


def items(tmp_path: Path) -> list:
    jobs = write(tmp_path / "jobs.toml", JOBS)
    out = tmp_path / "out"
    out.mkdir()
    return plan(load_jobs(jobs), out).items


@pytest.fixture
def in_process_worker(monkeypatch):
    """proc.serve run in this process (one encoder thread: at most two jobs held), the test
    as its parent on another thread; the signal handlers it installs are put back after."""
    monkeypatch.setenv("LP_NUM_THREADS", "1")
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    ours, theirs = socket.socketpair()
    parent, child = Connection(ours.detach()), Connection(theirs.detach())
    yield parent, child
    for s, h in saved.items():
        signal.signal(s, h)
    parent.close()
    child.close()


def events(parent: Connection, kind: str, n: int) -> list:
    got = []
    while len([e for e in got if e[0] == kind]) < n:
        assert parent.poll(WAIT_S), f"no {kind} event from the worker"
        got.append(parent.recv())
    return got


def test_the_pool_size_comes_from_the_cores(monkeypatch):
    monkeypatch.setattr(outstream, "cores", lambda: 12)
    assert outstream.default_workers("files") == 12
    assert outstream.default_workers("files", share=3) == 3
    assert outstream.default_workers("folder") == 11
    assert outstream.default_workers("video") == 6
    monkeypatch.setattr(outstream, "cores", lambda: 64)
    assert outstream.default_workers("files") == outstream.MAX_WORKERS


def test_a_worker_renders_the_next_job_before_the_last_ones_files_are_committed(
    in_process_worker, tmp_path, monkeypatch
):
    parent, child = in_process_worker
    work = items(tmp_path)
    order: list[tuple[str, str]] = []
    second_rendering = threading.Event()
    render, commit, write_file = Worker._render, Outputs.commit, Outputs.write

    def hooked_render(self, item, stream=None):
        order.append(("render", item.name))
        if item.name == "b":
            second_rendering.set()
        return render(self, item, stream)

    def slow_write(self, path, w):  # job a's encoder waits until job b renders
        if Path(path).name == "a.png":
            second_rendering.wait(STALL_S)  # (sequential: b never renders first)
        return write_file(self, path, w)

    def hooked_commit(self):
        order.append(("commit", ",".join(sorted(Path(p).name for p in self._temps))))
        return commit(self)

    monkeypatch.setattr(Worker, "_render", hooked_render)
    monkeypatch.setattr(Outputs, "write", slow_write)
    monkeypatch.setattr(Outputs, "commit", hooked_commit)

    def parent_side():
        try:
            for it in work:
                parent.send(it)
            events(parent, EventKind.DONE, len(work))
        finally:
            parent.send(None)

    t = threading.Thread(target=parent_side)
    t.start()
    code = worker_proc.serve(child, "auto", validate=False)
    t.join(WAIT_S)
    assert code == 0
    assert order.index(("render", "b")) < order.index(("commit", "a.png"))
    commits = [what for kind, what in order if kind == "commit"]
    assert commits == ["a.png", "b.png", "c.png"]  # committed in the order they came
    for it in work:
        assert Path(it.outputs[0]).is_file()


def test_a_stop_while_files_are_written_leaves_no_temp_file_and_keeps_the_committed_ones(
    in_process_worker, tmp_path, monkeypatch
):
    parent, child = in_process_worker
    work = items(tmp_path)
    out = Path(work[0].outputs[0]).parent
    writing_b, release = threading.Event(), threading.Event()
    write_file = Outputs.write

    def stalled_write(self, path, w):  # b's temp file half there, then it stalls
        write_file(self, path, w)
        if Path(path).name == "b.png":
            writing_b.set()
            release.wait(STALL_S)

    stopping = threading.Event()
    stop = outstream.OutputStream.stop

    def seen_stop(self):
        stopping.set()
        return stop(self)

    monkeypatch.setattr(Outputs, "write", stalled_write)
    monkeypatch.setattr(outstream.OutputStream, "stop", seen_stop)
    done: list = []
    temps: list[str] = []

    def parent_side():
        try:
            parent.send(work[0])
            done.extend(events(parent, EventKind.DONE, 1))
            parent.send(work[1])
            parent.send(work[2])
            assert writing_b.wait(WAIT_S)
            temps.extend(p.name for p in out.iterdir() if p.name.startswith(".b-"))
            os.kill(os.getpid(), signal.SIGTERM)  # -> Stopped in the worker's (main) thread
            assert stopping.wait(WAIT_S)  # (b's writing ends once the worker is stopping)
        finally:
            release.set()

    t = threading.Thread(target=parent_side)
    t.start()
    code = worker_proc.serve(child, "auto", validate=False)
    t.join(WAIT_S)
    assert code == 128 + signal.SIGTERM
    assert temps, "b's temp file was not there while it was written"
    assert [e[1].job for e in done if e[0] == EventKind.DONE] == [work[0].job]
    names = sorted(p.name for p in out.iterdir())
    assert names == ["a.png"], names  # a committed and kept; b, c and every temp file gone
    while parent.poll(0):  # what it said after the stop: nothing more done
        assert parent.recv()[0] != EventKind.DONE


def test_grid_cells_go_through_frames_with_the_bytes_of_one_render_each(
    renderer, materials, monkeypatch
):
    from vkparallax.backends import each_rendered
    from vkparallax.render import Renderer
    from vkparallax.scene import Scene

    scenes = [Scene(width=40, height=28, mode=m) for m in range(4)]
    material = materials["bricks"]
    one_each = [renderer.render(s, material) for s in scenes]
    calls = []
    frames = Renderer.frames

    def counted(self, scenes, material):
        calls.append(len(scenes))
        return frames(self, scenes, material)

    monkeypatch.setattr(Renderer, "frames", counted)
    cells = list(each_rendered(renderer, scenes, material))
    assert calls == [4]
    for a, b in zip(one_each, cells, strict=True):
        np.testing.assert_array_equal(a, b)


class TwoJobWorker:
    """A scripted executor of one slot whose worker holds two jobs (one encoder), as the
    local executor's is: it dies once, with the first job begun and the second only sent."""

    name = "scripted"
    slots = 0

    def __init__(self) -> None:
        self.sent: list[tuple[int, int]] = []  # (job, attempt) in the order sent
        self.held: list[int] = []
        self.ready = False
        self.died = False
        self.pending: list = []
        self.waits = 0

    def start(self, n: int) -> None:
        self.slots = n
        self.pending.append(self._ready())

    def _ready(self):
        from vkparallax.batch.items import Event, WorkerInfo

        return Event(EventKind.READY, 0, info=WorkerInfo(1, "host", "dev", "1", False, 1))

    def idle(self) -> list[int]:
        return [0] if self.ready and len(self.held) < 2 else []

    def submit(self, slot: int, item) -> None:
        self.held.append(item.job)
        self.sent.append((item.job, item.attempt))

    def poll(self, timeout: float) -> list:
        from vkparallax.batch.items import Event, Outcome, Result

        if self.pending:
            out, self.pending = self.pending, []
            self.ready = True
            return out
        if len(self.held) < 2:
            self.waits += 1
            if self.held and self.waits > 5:  # (a scheduler sending one job at a time)
                j = self.held.pop(0)
                return [
                    Event(EventKind.BEGUN, 0, job=j),
                    Event(EventKind.DONE, 0, job=j, result=Result(job=j, status=Outcome.OK)),
                ]
            return []
        first, self.held = self.held[0], list(self.held)
        if not self.died:  # the first job kills its worker; the second was never begun
            self.died, self.ready, self.held = True, False, []
            return [Event(EventKind.BEGUN, 0, job=first), Event(EventKind.DIED, 0, job=first)]
        done, self.held = self.held, []
        return [Event(EventKind.BEGUN, 0, job=j) for j in done] + [
            Event(EventKind.DONE, 0, job=j, result=Result(job=j, status=Outcome.OK)) for j in done
        ]

    def restart(self, slot: int) -> None:
        self.pending.append(self._ready())

    def pid(self, slot: int) -> int | None:
        return 4242

    def drain(self) -> list:
        return []

    def close(self, *, kill: bool = False) -> None:
        pass


def test_a_worker_is_sent_its_next_job_before_the_last_is_done_and_only_begun_ones_are_charged(
    tmp_path,
):
    from vkparallax.batch.progress import Progress
    from vkparallax.batch.schedule import Scheduler
    from vkparallax.batch.summary import Journal, Record

    work = items(tmp_path)[:2]
    jobs = load_jobs(tmp_path / "jobs.toml")
    records = {j.index: Record(j.index, j.name, j.output) for j in jobs.jobs}
    journal = Journal(tmp_path / "out", keep=False)
    ex = TwoJobWorker()
    try:
        Scheduler(
            ex,
            work,
            records,
            retries=1,
            fail_fast=False,
            progress=Progress(2, 1, enabled=False),
            journal=journal,
        ).run(1)
    finally:
        journal.close(remove=True)
    a, b = work[0].job, work[1].job
    # both sent before either was done; after the death a again (attempt 2), b as it was
    assert ex.sent == [(a, 1), (b, 1), (a, 2), (b, 1)]
    assert records[a].status == "ok" and records[a].attempts == 2
    assert len(records[a].retried) == 1
    assert records[b].status == "ok" and records[b].attempts == 1 and not records[b].retried
