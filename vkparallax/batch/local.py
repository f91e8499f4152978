"""Local worker processes (`vkparallax batch --workers N`): each a fresh Python process
(`python -m vkparallax.batch.proc`) with its own Vulkan context, started with its environment
set before anything runs -- LP_NUM_THREADS (lavapipe's thread count, read when the device is
created) and the device it should open -- and a socket to the parent.

Processes rather than threads: a lavapipe device is a pool of threads plus single-threaded
host work (readback, PNG encoding) that holds the GIL; independent processes run those in
parallel. Each runs in its own session, so a Ctrl-C on the terminal reaches only the parent,
which then stops the workers with SIGTERM (their temp files removed) and writes the summary."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import tempfile
from multiprocessing.connection import Connection, wait
from pathlib import Path

from .executor import Event, Executor, died_how, input_bytes

_PACKAGE_ROOT = str(Path(__file__).resolve().parents[2])


class _Proc:
    def __init__(self, slot: int, popen: subprocess.Popen, conn: Connection, log: Path) -> None:
        self.slot = slot
        self.popen = popen
        self.conn = conn
        self.log = log
        self.ready = False
        self.job: int | None = None
        self.sent: set[str] = set()  # shipped input paths this worker already holds

    def last_line(self) -> str:
        try:
            lines = [ln.strip() for ln in self.log.read_text(errors="replace").splitlines()]
        except OSError:
            return ""
        lines = [ln for ln in lines if ln]
        return lines[-1][:200] if lines else ""


class LocalExecutor(Executor):
    """N local worker processes. devices[k % len] is slot k's --device; env holds what every
    worker's environment gets on top of ours (LP_NUM_THREADS among it)."""

    name = "local"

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
        with open(log, "wb") as logf:
            popen = subprocess.Popen(
                [
                    sys.executable,
                    "-m",
                    "vkparallax.batch.proc",
                    str(child.fileno()),
                    device,
                    "1" if self.validate else "0",
                ],
                pass_fds=(child.fileno(),),
                env=env,
                stdin=subprocess.DEVNULL,
                stdout=logf,
                stderr=logf,
                start_new_session=True,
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
        return [s for s, p in self._procs.items() if p.ready and p.job is None]

    # -- jobs ------------------------------------------------------------------------------
    def submit(self, slot: int, item: object) -> None:
        p = self._procs[slot]
        if self.ship:
            files = {}
            for path in item.inputs:  # type: ignore[attr-defined]
                if path not in p.sent:
                    files[path] = self._read(path)
                    p.sent.add(path)
            item.files = files  # type: ignore[attr-defined]
            item.ship = True  # type: ignore[attr-defined]
        p.job = item.job  # type: ignore[attr-defined]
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
        for conn in wait(list(conns), timeout):
            p = conns[conn]
            try:
                kind, value = conn.recv()
            except (EOFError, OSError):
                events.append(self._died(p))
                continue
            if kind == "ready":
                p.ready = True
                events.append(Event("ready", p.slot, info=value))
            elif kind == "fatal":
                events.append(Event("fatal", p.slot, error=value))
                self._reap(p.slot)
                self._dead.add(p.slot)
            elif kind == "begun":
                events.append(Event("begun", p.slot, job=value))
            elif kind == "done":
                p.job = None
                events.append(Event("done", p.slot, job=value.job, result=value))
        return events

    def _died(self, p: _Proc) -> Event:
        try:
            code = p.popen.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.popen.kill()
            code = p.popen.wait()
        how = died_how(code)
        last = p.last_line()
        job, p.job = p.job, None
        p.ready = False
        self._dead.add(p.slot)
        p.conn.close()
        text = f"worker {p.slot} (pid {p.popen.pid}) {how}" + (f": {last}" if last else "")
        return Event("died", p.slot, job=job, error=text)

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
                    if kind == "done":
                        p.job = None
                        events.append(Event("done", p.slot, job=value.job, result=value))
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
