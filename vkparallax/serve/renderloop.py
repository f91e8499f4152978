"""One Renderer (one Vulkan context) for the whole server, on one thread of its own: Vulkan
objects are not thread-safe, and one device queue is what there is to share.

Sessions hand in jobs under a key ((session id, "frame") or (session id, "download")); each
key holds at most one waiting job and a newer one replaces it (latest wins: the older job's
future is cancelled, nothing queues up behind a slow client).

**Fair share of the render thread.** Every job's render-thread time (material, pipeline
compiles, the frames) is charged to its session, and the charges decay with a half-life of
`HALF_LIFE_S`: a session's *recent render time*. The next job is the one whose session would
have the least recent render time once it ran: recent time + the job's predicted cost
(`costs.CostModel`; a variant never rendered here also its expected pipeline compile), ties
broken by turns (the session served least recently first). So a client whose frames are dear,
or who keeps asking for new variants, waits while cheaper clients' frames go, and one
client's backlog (a frame and a download) never puts more than one of its jobs before
another client's next frame unless that client's own time is larger. With each frame's
predicted cost bounded (`serve --frame-budget-ms`) that bounds the wait, pipeline compiles
aside: they are not moved off this thread (docs/serve.md says why) but charged, in advance
and measured, to the session that caused them, and a session past `COMPILE_ALLOWANCE_S` of
recent compile time starts no new one while another session is active.

The render thread renders a job's scenes (four for the grid, composed by `output.grid` like
`render --grid`), times each one for the cost model and resolves the job's future with the
pixels and their timings; `forget(session)` drops what a vanished client left waiting. A job
showing a render pass (`Job.shown`, the page's pass control) renders the scene's passes as
`render --passes` does and its pixels are vkparallax.passes' image of that pass; the layers
come back with it (the pass downloads). A job of the image renders exactly as before."""

from __future__ import annotations

import asyncio
import concurrent.futures
import math
import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..render import Renderer
from ..scene import Scene
from .costs import CostModel

if TYPE_CHECKING:
    from ..backends import Backend
    from ..textures.material import Material


@dataclass(frozen=True)
class Job:
    """What to draw: one scene, or the grid's four (modes 0-3), of `material` (a Material,
    or a function giving it, called on the render thread: a material rebuilt per height
    scale is made there, off the event loop)."""

    scenes: tuple[Scene, ...]
    material: Material | Callable[[], Material]
    grid: bool = False
    shown: str = "image"  # or a render pass (vkparallax.passes): one scene, no grid
    passes: bool = False  # also the render passes (Rendered.passes; a download of them)


@dataclass
class Rendered:
    """A job's frame: (H, W, 4) uint8, GPU ms (sum over the scenes; None without
    timestamps) and the render thread's wall ms."""

    rgba: np.ndarray
    gpu_ms: float | None
    render_ms: float
    passes: PassFiles | None = None  # with Job.shown a pass: what its PNGs are made of


@dataclass(frozen=True)
class PassFiles:
    """The render passes of a one-scene frame and what their PNGs need (passes.png_writer)."""

    layers: dict
    pbr: bool
    height_scale: float

    def png(self, name: str) -> bytes:
        """The file `render --passes NAME -o x.png` writes as x.NAME.png."""
        import io

        from ..passes import png_writer

        buf = io.BytesIO()
        png_writer(name, self.layers, pbr=self.pbr, height_scale=self.height_scale)(buf)
        return buf.getvalue()


HALF_LIFE_S = 4.0
"""Half-life of a session's recent render time (what the fair share compares)."""
COMPILE_ALLOWANCE_S = 1.5
"""A session may start a cold job (one that compiles pipelines) only while its recent
compile time is under this, when another session was active within two half-lives: so a
client cycling through new variants spends at most about ln 2 x 1.5 / 4 = 26 % of the render
thread compiling while others are there (each compile whole: one cannot be cut short)."""
TRACE = 512
"""Jobs the loop remembers in `trace` (for tests, tools and the docs' figures)."""


@dataclass(frozen=True)
class Traced:
    """One job the render thread ran: whose, when it was submitted, started and ended
    (perf_counter seconds), whether a scene of it was cold (a variant's first frame)."""

    key: tuple
    submitted: float
    started: float
    ended: float
    cold: bool


class RenderLoop:
    """Start with `start()` (opens the device on the render thread; its errors are raised
    here), submit with `render(key, job)`, stop with `close()`."""

    def __init__(
        self,
        device: str = "auto",
        *,
        validate: bool | None = None,
        costs: CostModel | None = None,
        half_life_s: float = HALF_LIFE_S,
    ) -> None:
        self.device, self.validate = device, validate
        self.costs = CostModel() if costs is None else costs
        self.half_life_s = half_life_s
        self._cond = threading.Condition()
        self._jobs: OrderedDict[tuple, tuple[Job, concurrent.futures.Future, float]] = OrderedDict()
        self._stop = False
        self._thread: threading.Thread | None = None
        self._ready: concurrent.futures.Future = concurrent.futures.Future()
        self.device_name = ""
        self.rendered = 0  # jobs rendered (for tests and stats)
        self.replaced = 0  # jobs dropped because a newer one of the same key came
        self._error: BaseException | None = None
        self._served: dict[Hashable, int] = {}  # session -> the turn it was last served in
        self._turn = 0
        self._used: dict[Hashable, tuple[float, float]] = {}  # session -> (seconds, at)
        self._compiled: dict[Hashable, tuple[float, float]] = {}  # the same, cold jobs only
        self._active: dict[Hashable, float] = {}  # session -> its last submit or job's end
        self.compile_allowance_s = COMPILE_ALLOWANCE_S
        self.held = 0  # times a cold job was held back by the compile allowance
        self.trace: deque[Traced] = deque(maxlen=TRACE)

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
            for _, fut, _ in self._jobs.values():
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
            # a replaced key keeps its place in the turn order (and its submission time)
            now = time.perf_counter()
            self._jobs[key] = (job, fut, now if old is None else old[2])
            self._active[key[0]] = now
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
            for table in (self._used, self._compiled, self._active):
                table.pop(session, None)
            self._cond.notify()  # (a held job may be free to go now)

    def used(self, session: Hashable) -> float:
        """`session`'s recent render time: its jobs' seconds, each halved every half-life."""
        with self._cond:
            return self._used_now(session, time.perf_counter())

    def compiled(self, session: Hashable) -> float:
        """`session`'s recent time in cold jobs (pipeline compiles), decayed as `used`."""
        with self._cond:
            return self._decayed(self._compiled, session, time.perf_counter())

    def _used_now(self, session: Hashable, now: float) -> float:
        return self._decayed(self._used, session, now)

    def _decayed(self, table: dict, session: Hashable, now: float) -> float:
        seconds, at = table.get(session, (0.0, now))
        return seconds * 0.5 ** ((now - at) / self.half_life_s)

    def _hold_for(self, key: tuple, now: float) -> float:
        """Seconds `key`'s job must still wait: a cold job of a session over its compile
        allowance while another session is active; 0 to go now."""
        session = key[0]
        over = self._decayed(self._compiled, session, now) / self.compile_allowance_s
        if over <= 1 or not self.costs.predict(self._jobs[key][0].scenes).cold:
            return 0.0
        recent = 2 * self.half_life_s
        if not any(s != session and now - t < recent for s, t in self._active.items()):
            return 0.0
        return self.half_life_s * math.log2(over)

    def charge(self, job: Job) -> float:
        """What `job` is expected to cost: its frame's predicted seconds, plus the expected
        compile when a variant of it was never rendered here."""
        p = self.costs.predict(job.scenes)
        return p.seconds + (self.costs.compile_s if p.cold else 0.0)

    def waiting(self) -> int:
        """Jobs waiting now (bounded by two per session)."""
        with self._cond:
            return len(self._jobs)

    # -- the thread ----------------------------------------------------------------------------
    def _main(self) -> None:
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

    def _next(self) -> tuple[tuple, Job, concurrent.futures.Future, float] | None:
        with self._cond:
            while True:
                while not self._jobs and not self._stop:
                    self._cond.wait()
                if self._stop:
                    return None
                now = time.perf_counter()
                holds = {k: self._hold_for(k, now) for k in self._jobs}
                free = [k for k, h in holds.items() if h == 0]
                if free:
                    break
                self.held += 1
                self._cond.wait(min(holds.values()) + 1e-3)

            def after(k: tuple) -> tuple[float, int]:
                # the least recent render time once the job ran; ties: the session served
                # least recently (never: first); then the oldest job (min keeps the first)
                return self._used_now(k[0], now) + self.charge(self._jobs[k][0]), self._served.get(
                    k[0], -1
                )

            key = min(free, key=after)
            self._turn += 1
            self._served[key[0]] = self._turn
            return (key, *self._jobs.pop(key))

    def _charge(self, session: Hashable, seconds: float, cold: bool) -> None:
        with self._cond:
            if session in self._served:  # (not forgotten meanwhile)
                now = time.perf_counter()
                self._used[session] = (self._used_now(session, now) + seconds, now)
                if cold:
                    c = self._decayed(self._compiled, session, now)
                    self._compiled[session] = (c + seconds, now)
                self._active[session] = now

    def _loop(self, renderer: Backend) -> None:
        while True:
            item = self._next()
            if item is None:
                return
            key, job, fut, submitted = item
            if not fut.set_running_or_notify_cancel():
                continue
            t0, cold = time.perf_counter(), [False]
            try:
                fut.set_result(self._draw(renderer, job, cold))
            except Exception as e:  # an error for that client, the server goes on
                fut.set_exception(e)
            t1 = time.perf_counter()
            self._charge(key[0], t1 - t0, cold[0])
            self.trace.append(Traced(key, submitted, t0, t1, cold[0]))
            self.rendered += 1

    def _draw(self, renderer: Backend, job: Job, cold: list[bool]) -> Rendered:
        """Render `job`, timing each scene for the cost model; cold[0]: a scene was cold."""
        from ..output import grid

        t0 = time.perf_counter()
        material = job.material() if callable(job.material) else job.material
        if job.passes or job.shown != "image":
            return self._draw_pass(renderer, job, material, cold, t0)
        images: list[np.ndarray] = []
        gpu: float | None = 0.0
        for scene in job.scenes:
            first = self.costs.cold(scene)
            cold[0] |= first
            ts = time.perf_counter()
            images.append(renderer.render(scene, material))
            self.costs.record(scene, time.perf_counter() - ts, cold=first)
            assert renderer.last_timing is not None  # set by the frame just rendered
            g = renderer.last_timing.gpu_ms
            gpu = None if g is None or gpu is None else gpu + g
        rgba = grid(dict(enumerate(images))) if job.grid else images[0]
        return Rendered(rgba, gpu, (time.perf_counter() - t0) * 1e3)

    def _draw_pass(
        self, renderer: Backend, job: Job, material: Material, cold: list[bool], t0: float
    ) -> Rendered:
        """A job with the render passes: the scene's passes (render_hits, as `render
        --passes`) and the image shown, the shaded one or a pass's (passes.shown_pixels)."""
        from ..passes import shown_pixels
        from ..scene import height_scale_of

        (scene,) = job.scenes  # (a pass is one render's: the session never grids one)
        first = self.costs.cold(scene)
        cold[0] |= first
        ts = time.perf_counter()
        hits = renderer.render_hits(scene, material, passes=True)
        self.costs.record(scene, time.perf_counter() - ts, cold=first)
        assert hits.passes is not None and renderer.last_timing is not None  # (just rendered)
        files = PassFiles(
            hits.passes, scene.shading_model.physical, height_scale_of(scene, material)
        )
        rgba = hits.image
        if job.shown != "image":
            rgba = shown_pixels(
                job.shown, files.layers, pbr=files.pbr, height_scale=files.height_scale
            )
        ms = (time.perf_counter() - t0) * 1e3
        return Rendered(rgba, renderer.last_timing.gpu_ms, ms, files)
