"""One client of `vkparallax serve`: its own `Controls` (the keys and mouse of `view`, same
names, same meanings), frame size and frames.

Latest wins: a change only marks the scene as wanted. When no frame of this session is being
rendered, encoded or sent, the current scene is snapshotted into a job; changes that arrive
meanwhile overwrite one another and the next job takes whatever is current then. So a slow
client (or a slow device) gets fewer frames, never a queue: each session holds at most one
job and one frame.

Format, chosen here: a change that comes within `settle_s` of the previous one is
interaction -- that frame goes out as JPEG (or WebP); once no change has come for `settle_s`
the last frame goes out again as lossless PNG (re-encoded, not re-rendered). An isolated
change (a key press after a pause) goes out as PNG directly.

What a frame shows, the shaded image or one render pass (`Controls.shown`: the `pass`
message, the A key, the URL's `?pass=`), goes through the same loop and encodings; Download
gives what is shown as the file `render` writes (a pass: `render --passes NAME`'s PNG), and
`{"type": "download", "passes": LIST}` every pass of LIST of the current frame, one file each."""

from __future__ import annotations

import asyncio
import dataclasses
import math
import sys
import time
from collections.abc import Awaitable, Callable
from concurrent.futures import Executor
from dataclasses import dataclass

import numpy as np

from ..errors import SceneError, VkParallaxError
from ..passes import SHOWN
from ..present.controls import HEIGHT_MAX, KEY_HELP, MODE_NAMES, STEP_COUNTS, Controls
from ..scene import METHODS, Scene
from ..shapes import SHAPES
from . import encode as enc
from . import protocol
from .catalog import Catalog
from .costs import FRAME_BUDGET_MS
from .protocol import Message, ProtocolError
from .renderloop import Job, RenderLoop

PAGE_KEYS: tuple[tuple[str, str], ...] = tuple(
    ("P", "download a PNG of what is shown (the file `render` writes)") if k == "P" else (k, v)
    for k, v in KEY_HELP
    if k != "Esc"
)
"""`view`'s key table as the page shows it: P downloads, there is no Esc."""


@dataclass(frozen=True)
class Snapshot:
    """A session's scene at one moment: the job to render and what its frame header says."""

    job: Job
    state: dict
    input: int | None
    interacting: bool
    at: float


@dataclass
class _Last:
    rgba: np.ndarray
    snap: Snapshot
    fmt: str
    gpu_ms: float | None
    render_ms: float


def scene_json(scene: Scene) -> dict:
    """A Scene as JSON-ready fields (tuples become lists; None stays null)."""
    return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(scene).items()}


class Session:
    """`send(item)` delivers a dict (as JSON text) or bytes (one binary message) to the
    client; `encoder` runs the encoding off the event loop."""

    def __init__(
        self,
        sid: str,
        catalog: Catalog,
        renderloop: RenderLoop,
        send: Callable[[dict | bytes], Awaitable[None]],
        encoder: Executor,
        *,
        size: tuple[int, int],
        grid: bool = False,
        settle_s: float = 0.15,
        live_format: str = "jpeg",
        budget_ms: float = FRAME_BUDGET_MS,
        sample_budget: int | None = None,
        shown: str = "image",
    ) -> None:
        self.id, self.catalog, self.renderloop = sid, catalog, renderloop
        self.budget_ms, self.sample_budget = budget_ms, sample_budget
        self._send, self._encoder = send, encoder
        self.size, self.settle_s, self.live_format = (size[0], size[1]), settle_s, live_format
        self.controls = Controls(
            catalog.base_scene,
            catalog.names,
            METHODS,
            material=catalog.start,
            grid=grid,
            base_for_shape=catalog.base_scene,
            shown=shown,
        )
        self.closed = False
        self.input: int | None = None  # seq of the last client message applied
        self.frames = 0  # frames sent
        self._shown: tuple | None = None  # _view() of the last scene asked for
        self._wanted = False
        self._busy = False  # a frame is being rendered, encoded or sent
        self._changed_at = -math.inf
        self._interacting = False
        self._last: _Last | None = None
        self._settle: asyncio.TimerHandle | None = None
        self._tasks: set[asyncio.Task] = set()
        self._download: asyncio.Task | None = None

    # -- lifetime ------------------------------------------------------------------------------
    async def start(self, device: str) -> None:
        """Greet the client (materials, methods, keys, limits, the state) and draw frame 1."""
        await self._send(
            {
                "type": "hello",
                "session": self.id,
                "device": device,
                "materials": self.catalog.names,
                "methods": list(METHODS),
                "shapes": list(SHAPES),
                "environments": self.controls.environments(),
                "modes": {str(k): v for k, v in MODE_NAMES.items()},
                "passes": list(SHOWN),
                "keys": [list(kv) for kv in PAGE_KEYS],
                "key_names": sorted(protocol.KEYS),
                "limits": {
                    "max_pixels": protocol.MAX_PIXELS,
                    "frame_budget_ms": self.budget_ms,
                    "frame_budget": self.sample_budget,  # (serve --frame-budget; null: none)
                    "max_message_bytes": protocol.MAX_MESSAGE_BYTES,
                    "height_max": HEIGHT_MAX,
                    "step_counts": list(STEP_COUNTS),
                },
                "settle_ms": round(self.settle_s * 1e3),
                "state": self.state(),
            }
        )
        self._changed()

    def close(self) -> None:
        """The client is gone: drop its waiting job, its timer, its tasks and its frame."""
        self.closed = True
        if self._settle is not None:
            self._settle.cancel()
        self.renderloop.forget(self.id)
        for t in list(self._tasks):
            t.cancel()
        self._last = None

    # -- input ---------------------------------------------------------------------------------
    def receive(self, text: str | bytes) -> None:
        """Apply one client message, or answer it with an error and change nothing."""
        seq, msg = None, None
        before = self._state_of()
        try:
            msg = protocol.parse(text)
            seq = msg.seq
            action = self._apply(msg)
            if action in ("changed", "material"):
                scenes = list(self._view()[0])
                self.renderloop.costs.check(scenes, self.budget_ms, self.sample_budget)
        except (ProtocolError, SceneError) as e:
            self._restore(before)
            self._spawn(self._send(protocol.error(str(e), seq=seq)))
            return
        except Exception as e:  # a bug: say so to this client and the log, keep serving
            self._restore(before)
            print(f"vkparallax serve: session {self.id}: {type(e).__name__}: {e}", file=sys.stderr)
            self._spawn(self._send(protocol.error(_reason(e), seq=seq)))
            return
        if seq is not None:
            self.input = seq
        if action in ("changed", "material"):
            self._changed()
        elif action == "help":
            self._spawn(self._send({"type": "help", "keys": [list(kv) for kv in PAGE_KEYS]}))
        elif action == "screenshot":
            assert msg is not None  # (parsed: the action is its)
            self._start_download(seq, msg.fields.get("passes"))

    def _state_of(self) -> tuple[dict, tuple[int, int]]:
        """What a message may change (the controls' fields, the size), to put back."""
        state = dict(vars(self.controls))
        state["overrides"] = dict(state["overrides"])
        return state, self.size

    def _restore(self, state: tuple[dict, tuple[int, int]]) -> None:
        vars(self.controls).update(state[0])
        self.size = state[1]

    def _apply(self, msg: Message) -> str | None:
        c, t = self.controls, msg.type
        if t == "key":
            return c.key(
                msg.text("key"),
                shift=msg.fields.get("shift", False),
                repeat=msg.fields.get("repeat", False),
            )
        if t == "button":
            return c.mouse_button(
                msg.text("button"),
                msg.flag("pressed"),
                msg.number("x"),
                msg.number("y"),
                shift=msg.fields.get("shift", False),
            )
        if t == "cursor":
            return c.cursor(msg.number("x"), msg.number("y"))
        if t == "scroll":
            return c.scroll(msg.number("dy"))
        if t == "set":
            return self._set(dict(msg.fields["fields"]))
        if t == "material":
            i = self.catalog.index(msg.text("name"))
            if i is None:
                raise ProtocolError(
                    f"unknown material {msg.text('name')[:40]!r}: expected one of "
                    + ", ".join(self.catalog.names)
                )
            return c.choose(i)
        if t == "grid":
            return c.set_grid(msg.flag("on"))
        if t == "pass":
            return c.show(msg.text("name"))
        if t == "reset":
            c.reset()
            return "material"
        if t == "download":
            return "screenshot"
        raise ProtocolError(f"unhandled message type {t!r}")  # pragma: no cover

    def _set(self, fields: dict) -> str | None:
        w = fields.pop("width", self.size[0])
        h = fields.pop("height", self.size[1])
        protocol.check_pixels(w, h)
        env = fields.get("environment")
        if env is not None and env not in self.controls.environments():
            # a page may not make the server read a file it names: the built-ins and the
            # server's own --environment only
            raise SceneError(
                f"bad value environment {env!r}: expected one of "
                + ", ".join(self.controls.environments())
            )
        if fields:
            self.controls.set(**fields)  # SceneError: nothing changed
        elif (w, h) == self.size:
            return None
        self.size = (w, h)
        return "changed"

    # -- state ---------------------------------------------------------------------------------
    def state(self) -> dict:
        """What the page shows beside the frame: scene, material, grid, title, command."""
        c = self.controls
        scenes = c.scenes(*self.size)
        return {
            "scene": scene_json(c.scene.replace(width=self.size[0], height=self.size[1])),
            "material": c.material_name,
            "grid": c.grid,
            "pass": c.shown,
            "title": c.title().split(" | ", 1)[1],
            "step": c.step_label(),
            "command": self.catalog.command(c.material, scenes, c.grid, shown=c.shown),
        }

    def _snapshot(self) -> Snapshot:
        c = self.controls
        scenes = tuple(c.scenes(*self.size))
        index, catalog = c.material, self.catalog
        material = (
            catalog.materials[index]
            if index != catalog.user
            else (
                lambda: catalog.material(index, scenes[0])  # may rebuild: on the render thread
            )
        )
        return Snapshot(
            Job(scenes, material, c.grid, c.shown),
            self.state(),
            self.input,
            self._interacting,
            time.perf_counter(),
        )

    # -- frames --------------------------------------------------------------------------------
    def _view(self) -> tuple:
        """What decides the frame: its scene(s), material, grid and what it shows."""
        c = self.controls
        return tuple(c.scenes(*self.size)), c.material, c.grid, c.shown

    def _changed(self) -> None:
        view = self._view()
        if view == self._shown:
            return  # e.g. a mode button for the mode already shown: nothing to render
        self._shown = view
        now = time.monotonic()
        self._interacting = now - self._changed_at < self.settle_s
        self._changed_at = now
        self._wanted = True
        if self._settle is not None:
            self._settle.cancel()
            self._settle = None
        self._kick()

    def _kick(self) -> None:
        if self.closed or self._busy or not self._wanted:
            return
        self._wanted = False
        self._busy = True
        self._spawn(self._frame(self._snapshot()))

    async def _frame(self, snap: Snapshot) -> None:
        fmt = None
        try:
            try:
                r = await self.renderloop.render((self.id, "frame"), snap.job)
            except Exception as e:  # the device refused this scene: tell the client, go on
                self._shown = None  # asking for the same scene again tries again
                await self._send(protocol.error(_reason(e), seq=snap.input))
                return
            fmt = self.live_format if (snap.interacting or self._wanted) else "png"
            self._last = _Last(r.rgba, snap, fmt, r.gpu_ms, r.render_ms)
            await self._emit(self._last)
        finally:
            self._busy = False
        self._after(fmt)

    def _after(self, fmt: str | None) -> None:
        if self.closed:
            return
        if self._wanted:
            self._kick()
        elif fmt is not None and fmt != "png":
            delay = max(0.0, self._changed_at + self.settle_s - time.monotonic())
            self._settle = asyncio.get_running_loop().call_later(delay, self._settled)

    def _settled(self) -> None:
        """No change for settle_s: send the last frame again, lossless."""
        self._settle = None
        last = self._last
        if self.closed or self._busy or self._wanted or last is None or last.fmt == "png":
            return
        self._busy = True

        async def resend() -> None:
            try:
                last.fmt = "png"
                await self._emit(last)
            finally:
                self._busy = False
            self._after("png")

        self._spawn(resend())

    async def _emit(self, last: _Last) -> None:
        loop = asyncio.get_running_loop()
        t0 = time.perf_counter()
        data = await loop.run_in_executor(self._encoder, enc.encode, last.rgba, last.fmt)
        t1 = time.perf_counter()
        if self.closed:
            return
        h, w = last.rgba.shape[:2]
        self.frames += 1
        header = {
            "kind": "frame",
            "frame": self.frames,
            "format": last.fmt,
            "mime": enc.MIME[last.fmt],
            "settled": last.fmt == "png",
            "input": last.snap.input,
            "width": w,
            "height": h,
            "gpu_ms": last.gpu_ms,
            "render_ms": round(last.render_ms, 3),
            "encode_ms": round((t1 - t0) * 1e3, 3),
            "server_ms": round((t1 - last.snap.at) * 1e3, 3),
            "bytes": len(data),
            "state": last.snap.state,
        }
        await self._send(protocol.pack_frame(header, data))

    # -- download ------------------------------------------------------------------------------
    def _start_download(self, seq: int | None, passes: tuple[str, ...] | None = None) -> None:
        if self._download is not None and not self._download.done():
            self._spawn(self._send(protocol.error("a download is already being prepared", seq=seq)))
            return
        snap = self._snapshot()
        if passes and snap.job.grid:
            self._spawn(
                self._send(
                    protocol.error(
                        "bad passes in a download message: passes are one render's; leave the "
                        "grid first",
                        seq=seq,
                    )
                )
            )
            return
        self._download = self._spawn(self._download_png(snap, seq, passes or ()))

    async def _download_png(self, snap: Snapshot, seq: int | None, passes: tuple[str, ...]) -> None:
        job = dataclasses.replace(snap.job, passes=True) if passes else snap.job
        try:
            r = await self.renderloop.render((self.id, "download"), job)
        except Exception as e:
            await self._send(protocol.error(_reason(e), seq=seq))
            return
        loop = asyncio.get_running_loop()
        c = snap.job
        what = "grid" if c.grid else f"mode{c.scenes[0].mode}"
        stem = f"vkparallax-{snap.state['material']}-{what}"
        files: list[tuple[str, str, bytes]] = []  # (what, file name, bytes)
        for name in passes or (c.shown,):
            if name == "image":
                data = await loop.run_in_executor(self._encoder, enc.render_png, r.rgba)
                files.append((name, f"{stem}.png", data))
            else:  # (render --passes NAME -o STEM.png writes STEM.NAME.png)
                assert r.passes is not None  # (a pass shown or asked for: Job.passes)
                data = await loop.run_in_executor(self._encoder, r.passes.png, name)
                files.append((name, f"{stem}.{name}.png", data))
        self._download = None  # (prepared: a next download may start while these go out)
        for name, filename, data in files:
            if self.closed:
                return
            header = {
                "kind": "download",
                "format": "png",
                "mime": "image/png",
                "filename": "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in filename),
                "pass": name,
                "input": seq,
                "bytes": len(data),
                "state": snap.state,
            }
            await self._send(protocol.pack_frame(header, data))

    # -- tasks ---------------------------------------------------------------------------------
    def _spawn(self, coro: Awaitable[None]) -> asyncio.Task:
        task = asyncio.ensure_future(coro)
        self._tasks.add(task)
        task.add_done_callback(self._done)
        return task

    def _done(self, task: asyncio.Task) -> None:
        self._tasks.discard(task)
        if task.cancelled():
            return
        e = task.exception()
        if e is not None and not self.closed and not isinstance(e, ConnectionError):
            print(f"vkparallax serve: session {self.id}: {type(e).__name__}: {e}", file=sys.stderr)


def _reason(e: Exception) -> str:
    """An error for the client: ours as they are, anything else named as internal."""
    if isinstance(e, VkParallaxError):
        return " ".join(str(e).split())
    return f"internal error: {type(e).__name__}: {e}"
