"""One Renderer (one Vulkan context) for the whole server, on one thread of its own: Vulkan
objects are not thread-safe, and one device queue is what there is to share.

Sessions hand in jobs under a key ((session id, "frame") or (session id, "download")); each
key holds at most one waiting job and a newer one replaces it (latest wins: the older job's
future is cancelled, nothing queues up behind a slow client). Clients take turns: the next job
is the oldest waiting one of the session served least recently, so one client's backlog (a
frame and a download) never puts more than one of its jobs before another client's next
frame; with each frame's cost bounded (protocol.FRAME_BUDGET) that bounds the wait. The
render thread renders a job's
scenes (four for the grid, composed by `output.grid` like `render --grid`) and resolves the
job's future with the pixels and their timings; `forget(session)` drops what a vanished
client left waiting."""

from __future__ import annotations

import asyncio
import concurrent.futures
import threading
import time
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..scene import Scene

if TYPE_CHECKING:
    from ..render import Renderer
    from ..textures.material import Material


@dataclass(frozen=True)
class Job:
    """What to draw: one scene, or the grid's four (modes 0-3), of `material` (a Material,
    or a function giving it, called on the render thread: a material rebuilt per height
    scale is made there, off the event loop)."""

    scenes: tuple[Scene, ...]
    material: Material | Callable[[], Material]
    grid: bool = False


@dataclass
class Rendered:
    """A job's frame: (H, W, 4) uint8, GPU ms (sum over the scenes; None without
    timestamps) and the render thread's wall ms."""

    rgba: np.ndarray
    gpu_ms: float | None
    render_ms: float


class RenderLoop:
    """Start with `start()` (opens the device on the render thread; its errors are raised
    here), submit with `render(key, job)`, stop with `close()`."""

    def __init__(self, device: str = "auto", *, validate: bool | None = None) -> None:
        self.device, self.validate = device, validate
        self._cond = threading.Condition()
        self._jobs: OrderedDict[tuple, tuple[Job, concurrent.futures.Future]] = OrderedDict()
        self._stop = False
        self._thread: threading.Thread | None = None
        self._ready: concurrent.futures.Future = concurrent.futures.Future()
        self.device_name = ""
        self.rendered = 0  # jobs rendered (for tests and stats)
        self.replaced = 0  # jobs dropped because a newer one of the same key came
        self._error: BaseException | None = None
        self._served: dict[Hashable, int] = {}  # session -> the turn it was last served in
        self._turn = 0

    # -- lifetime ------------------------------------------------------------------------------
    def start(self) -> None:
        """Open the Renderer on the render thread; DeviceError etc. come out of here."""
        self._thread = threading.Thread(target=self._main, name="vkparallax-render", daemon=True)
        self._thread.start()
        self.device_name = self._ready.result()

    def close(self) -> None:
        """Stop the thread (after the job it is on) and close the Renderer; waiting jobs are
        cancelled. Idempotent."""
        with self._cond:
            self._stop = True
            for _, fut in self._jobs.values():
                fut.cancel()
            self._jobs.clear()
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        if self._error is not None:
            err, self._error = self._error, None
            raise err

    # -- jobs ----------------------------------------------------------------------------------
    def submit(self, key: tuple, job: Job) -> concurrent.futures.Future:
        """Queue `job` under `key`, replacing (and cancelling) a job still waiting there."""
        fut: concurrent.futures.Future = concurrent.futures.Future()
        with self._cond:
            if self._stop:
                fut.cancel()
                return fut
            old = self._jobs.get(key)
            if old is not None:
                old[1].cancel()
                self.replaced += 1
            self._jobs[key] = (job, fut)  # a replaced key keeps its place in the turn order
            self._cond.notify()
        return fut

    def render(self, key: tuple, job: Job) -> asyncio.Future:
        """`submit` for the event loop: an awaitable of the Rendered frame."""
        return asyncio.wrap_future(self.submit(key, job))

    def forget(self, session: Hashable) -> None:
        """Cancel every waiting job of `session` (keys whose first item it is)."""
        with self._cond:
            for key in [k for k in self._jobs if k[0] == session]:
                self._jobs.pop(key)[1].cancel()
            self._served.pop(session, None)

    def waiting(self) -> int:
        """Jobs waiting now (bounded by two per session)."""
        with self._cond:
            return len(self._jobs)

    # -- the thread ----------------------------------------------------------------------------
    def _main(self) -> None:
        from ..render import Renderer

        try:
            renderer = Renderer(self.device, validate=self.validate)
        except BaseException as e:
            self._ready.set_exception(e)
            return
        self._ready.set_result(renderer.device_name)
        ctx, failed = renderer.ctx, True
        try:
            self._loop(renderer)
            failed = False
        except BaseException as e:  # pragma: no cover - a bug in the loop itself
            self._error = e
        finally:
            renderer.close()
        if ctx.validate and not failed:
            try:
                ctx.check_validation()  # e.g. objects left alive at vkDestroyDevice
            except BaseException as e:
                self._error = e

    def _next(self) -> tuple[Job, concurrent.futures.Future] | None:
        with self._cond:
            while not self._jobs and not self._stop:
                self._cond.wait()
            if self._stop:
                return None
            # the session served least recently (never: first), its oldest job
            key = min(self._jobs, key=lambda k: self._served.get(k[0], -1))
            self._turn += 1
            self._served[key[0]] = self._turn
            return self._jobs.pop(key)

    def _loop(self, renderer: Renderer) -> None:
        while True:
            item = self._next()
            if item is None:
                return
            job, fut = item
            if not fut.set_running_or_notify_cancel():
                continue
            try:
                fut.set_result(self._draw(renderer, job))
            except Exception as e:  # an error for that client, the server goes on
                fut.set_exception(e)
            self.rendered += 1

    @staticmethod
    def _draw(renderer: Renderer, job: Job) -> Rendered:
        from ..output import grid

        t0 = time.perf_counter()
        material = job.material() if callable(job.material) else job.material
        images, gpu = [], 0.0
        for scene in job.scenes:
            images.append(renderer.render(scene, material))
            g = renderer.last_timing.gpu_ms
            gpu = None if g is None or gpu is None else gpu + g
        rgba = grid(dict(enumerate(images))) if job.grid else images[0]
        return Rendered(rgba, gpu, (time.perf_counter() - t0) * 1e3)
