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
