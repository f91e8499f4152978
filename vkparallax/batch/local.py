"""Local worker processes (`vkparallax batch --workers N`): each a fresh Python process
(`python -m vkparallax.batch.proc`) with its own Vulkan context, started with its environment
set before anything runs -- LP_NUM_THREADS (lavapipe's thread count, read when the device is
created) and the device it should open -- and a socket to the parent.

Processes rather than threads: a lavapipe device is a pool of threads plus single-threaded
host work (readback, PNG encoding) that holds the GIL; independent processes run those in
parallel. Each runs in its own session, so a Ctrl-C on the terminal reaches only the parent,
which then stops the workers with SIGTERM (their temp files removed) and writes the summary;
and each is tied to the parent (vkparallax.batch.lifeline): a parent killed outright (`kill
-9`) takes its workers with it, and none publishes an output after the parent is gone.

A hand-written pool rather than concurrent.futures.ProcessPoolExecutor or multiprocessing.Pool,
for needs those pools do not meet:
- isolation from a worker that dies: one SIGKILLed worker (a crash in the driver, the OOM
  killer, a lost device) breaks a ProcessPoolExecutor as a whole -- checked: 2 workers, 6
  jobs, job 1 SIGKILLs its process, and all 6 futures fail with BrokenProcessPool, the
  innocent ones too, and nothing says which job did it; multiprocessing.Pool waits forever
  for the lost task. Here only that slot's job is retried (`--retries`) and only that slot
  restarts (tests/test_batch_run.py: a worker killed mid-job, a job that kills every worker);
- each worker's own environment from its first instruction: LP_NUM_THREADS, which lavapipe
  reads when the device is created, and its own GPU; a pool's workers share one;
- Vulkan context reuse under the scheduler's control: a worker keeps one context and its
  uploaded materials for its life, and the scheduler picks the worker (more jobs of the
  material it holds), where a pool picks for itself;
- stopping: SIGTERM to each worker's session, after which a worker has committed a job's
  files and reported it, or neither, and the reports still in its socket are read (`drain`)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
from collections import deque
from multiprocessing.connection import Connection, wait
from pathlib import Path
from typing import cast

from .. import signals
from . import lifeline
from .executor import died_how, input_bytes
from .items import Event, EventKind, Item, Shipped

_PACKAGE_ROOT = str(Path(__file__).resolve().parents[2])


class _Proc:
    def __init__(self, slot: int, popen: subprocess.Popen, conn: Connection, log: Path) -> None:
        self.slot = slot
        self.popen = popen
        self.conn = conn
        self.log = log
        self.ready = False
        self.jobs: deque[int] = deque()  # sent, not reported (in the order sent)
        self.depth = 1  # how many it may hold: 1 + its encoders (it says so when ready)
        self.sent: set[str] = set()  # shipped input paths this worker already holds

    def last_line(self) -> str:
        try:
            lines = [ln.strip() for ln in self.log.read_text(errors="replace").splitlines()]
        except OSError:
            return ""
        lines = [ln for ln in lines if ln]
        return lines[-1][:200] if lines else ""


def _reported(p: _Proc, job: int) -> None:
    """A job its worker reported done leaves what it holds (the oldest of that job)."""
    if job in p.jobs:
        p.jobs.remove(job)
    elif p.jobs:
        p.jobs.popleft()


class LocalExecutor:
    """N local worker processes. devices[k % len] is slot k's --device; env holds what every
    worker's environment gets on top of ours (LP_NUM_THREADS among it)."""

    name = "local"
    slots = 0

    def __init__(
        self,
        *,
        devices: list[str],
        validate: bool,
        env: dict[str, str],
        ship: bool = False,
    ) -> None:
        self.devices = devices
        self.validate = validate
        self.env = env
        self.ship = ship
        self._procs: dict[int, _Proc] = {}
        self._dead: set[int] = set()
        self._bytes: dict[str, bytes] = {}
        self._logs = Path(tempfile.mkdtemp(prefix="vkparallax-batch-logs-"))
        self._spawned = 0

    # -- workers ---------------------------------------------------------------------------
    def start(self, n: int) -> None:
        self.slots = n
        for slot in range(n):
            self._spawn(slot)

    def _spawn(self, slot: int) -> None:
        parent, child = socket.socketpair()
        env = dict(os.environ)
        env.update(self.env)
        path = env.get("PYTHONPATH", "")
        env["PYTHONPATH"] = _PACKAGE_ROOT + (os.pathsep + path if path else "")
        self._spawned += 1
        log = self._logs / f"worker{slot}-{self._spawned}.log"
        device = self.devices[slot % len(self.devices)]
        argv = [
            sys.executable,
            "-m",
            "vkparallax.batch.proc",
            str(child.fileno()),
            device,
            "1" if self.validate else "0",
            str(os.getpid()),  # the worker dies with this process (lifeline.bind)
        ]
        with open(log, "wb") as logf, signals.held():
            popen = lifeline.spawn(
                lambda: subprocess.Popen(
                    argv,
                    pass_fds=(child.fileno(),),
                    env=env,
                    stdin=subprocess.DEVNULL,
                    stdout=logf,
                    stderr=logf,
                    start_new_session=True,
                )
            )
        child.close()
        self._procs[slot] = _Proc(slot, popen, Connection(parent.detach()), log)
        self._dead.discard(slot)

    def restart(self, slot: int) -> None:
        self._reap(slot)
        self._spawn(slot)

    def pid(self, slot: int) -> int | None:
        p = self._procs.get(slot)
        return p.popen.pid if p is not None else None

    def idle(self) -> list[int]:
        return [s for s, p in self._procs.items() if p.ready and len(p.jobs) < p.depth]

    # -- jobs ------------------------------------------------------------------------------
    def submit(self, slot: int, item: Item) -> None:
        p = self._procs[slot]
        if self.ship:
            files: dict[str, Shipped] = {}
            for path in item.inputs:
                if path not in p.sent:
                    files[path] = self._read(path)
                    p.sent.add(path)
            item.files = files
            item.ship = True
        p.jobs.append(item.job)
        try:
            p.conn.send(item)
        except OSError:
            pass  # it died; poll() reports it with this job

    def _read(self, path: str) -> bytes:
        data = self._bytes.get(path)
        if data is None:
            data = self._bytes[path] = input_bytes(path)
        return data

    def poll(self, timeout: float) -> list[Event]:
        conns = {p.conn: p for p in self._procs.values() if p.slot not in self._dead}
        if not conns:
            return []
        events = []
        for conn in cast("list[Connection]", wait(list(conns), timeout)):  # of conns' keys
            p = conns[conn]
            try:
                kind, value = conn.recv()
            except (EOFError, OSError):
                events.append(self._died(p))
                continue
            if kind == EventKind.READY:
                p.ready = True
                p.depth = 1 + max(0, int(getattr(value, "encoders", 0)))
                events.append(Event(EventKind.READY, p.slot, info=value))
            elif kind == EventKind.FATAL:
                events.append(Event(EventKind.FATAL, p.slot, error=value))
                self._reap(p.slot)
                self._dead.add(p.slot)
            elif kind == EventKind.BEGUN:
                events.append(Event(EventKind.BEGUN, p.slot, job=value))
            elif kind == EventKind.DONE:
                _reported(p, value.job)
                events.append(Event(EventKind.DONE, p.slot, job=value.job, result=value))
        return events

    def _died(self, p: _Proc) -> Event:
        try:
            code = p.popen.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.popen.kill()
            code = p.popen.wait()
        how = died_how(code)
        last = p.last_line()
        job = p.jobs[0] if p.jobs else None
        p.jobs.clear()
        p.ready = False
        self._dead.add(p.slot)
        p.conn.close()
        text = f"worker {p.slot} (pid {p.popen.pid}) {how}" + (f": {last}" if last else "")
        return Event(EventKind.DIED, p.slot, job=job, error=text)

    def _reap(self, slot: int) -> None:
        p = self._procs.get(slot)
        if p is None:
            return
        if p.popen.poll() is None:
            p.popen.kill()
        p.popen.wait()
        p.conn.close()

    def drain(self) -> list[Event]:
        """SIGTERM every worker (a worker holds it while it commits a job's files and reports
        it), wait for them, then read what they sent before they went."""
        live = [p for p in self._procs.values() if p.popen.poll() is None]
        for p in live:
            p.popen.terminate()
        for p in live:
            try:
                p.popen.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.popen.kill()
                p.popen.wait()
        events = []
        for p in self._procs.values():
            try:
                while p.conn.poll(0):
                    kind, value = p.conn.recv()
                    if kind == EventKind.DONE:
                        _reported(p, value.job)
                        events.append(Event(EventKind.DONE, p.slot, job=value.job, result=value))
            except Exception:  # a message cut short by the SIGKILL after the grace period
                pass
        return events

    def close(self, *, kill: bool = False) -> None:
        """Stop every worker: a polite None (let it finish and close its device), or with
        kill=True SIGTERM (its job's temp files removed); SIGKILL after a grace period."""
        live = [p for p in self._procs.values() if p.popen.poll() is None]
        for p in live:
            try:
                if kill:
                    p.popen.terminate()
                else:
                    p.conn.send(None)
            except OSError:
                pass
        for p in live:
            try:
                p.popen.wait(timeout=10 if not kill else 5)
            except subprocess.TimeoutExpired:
                p.popen.kill()
                p.popen.wait()
        for p in self._procs.values():
            p.conn.close()
        for f in self._logs.glob("*"):
            f.unlink(missing_ok=True)
        try:
            self._logs.rmdir()
        except OSError:
            pass
