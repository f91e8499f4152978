"""The interactive window of `vkparallax view` (GLFW + a Vulkan swapchain) running the same
compute shader as `render` on the same device. Keys and mouse: `controls.py` (H or F1 in the
window prints them). With no input the first frame equals `vkparallax render` with the same
flags; `max_frames` and `screenshot` make it scriptable. cli/view.py parses the flags."""

from __future__ import annotations

import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from .. import signals
from ..errors import DeviceError, UsageError, VkParallaxError, VulkanError
from ..scene import METHODS, Scene, resolve

if TYPE_CHECKING:
    import numpy as np

    from ..animate.record import Recorder
    from ..render import Renderer
    from ..textures.material import Material
    from .window import Window

TITLE_PERIOD_S = 0.25
SMOOTHING = 0.1  # weight of the newest frame in the title's moving averages


@dataclass
class ViewOptions:
    """How the window runs (everything but the scene): see `vkparallax view --help`."""

    size: tuple[int, int] = (800, 600)
    device: str = "auto"
    validate: bool | None = None
    vsync: bool = True
    max_frames: int | None = None
    screenshot: Path | None = None
    screenshot_dir: Path = Path(".")
    screenshot_source: str = "auto"
    grid: bool = False
    shown: str = "image"  # --pass: the shaded image or a render pass (vkparallax.passes)


@dataclass(frozen=True)
class ShownPass:
    """The render pass a frame showed (A, --pass): its layers, for the screenshot file."""

    name: str
    layers: dict
    pbr: bool
    height_scale: float

    def save(self, image: np.ndarray, path: Path) -> None:
        """Save what was shown to `path`: a .png is the file `render --passes NAME` writes
        beside its image (for depth its 16-bit grey PNG), another format the image shown."""
        from ..output import atomic_write, save_image
        from ..passes import png_writer

        if Path(path).suffix.lower() != ".png":
            save_image(image, path)
            return
        write = png_writer(self.name, self.layers, pbr=self.pbr, height_scale=self.height_scale)
        atomic_write(Path(path), write)


class Materials:
    """The texture sets the keys choose from (`names`, loaded once each: the Renderer caches
    GPU copies by identity), starting at `start`, whose material is already loaded; the
    scene of material i is `resolve(given, material i)`, what `render` would draw."""

    def __init__(self, names: list[str], start: int, first: Material, given: dict) -> None:
        self.names, self.start, self.given = list(names), start, dict(given)
        self._loaded: dict[int, Material] = {start: first}

    def __getitem__(self, i: int) -> Material:
        m = self._loaded.get(i)
        if m is None:
            from .. import textures

            m = self._loaded[i] = textures.load_material(self.names[i])
        return m

    def base_scene(self, i: int, shape: str | None = None) -> Scene:
        """What `render` would draw with these flags and material i (size aside), with
        --shape `shape` when given."""
        given = self.given if shape is None else {**self.given, "shape": shape}
        return resolve(given, self[i])


class _Stats:
    """Per-frame times (ms): smoothed for the title, all kept for the exit summary."""

    def __init__(self) -> None:
        self.samples: dict[str, list[float]] = {}
        self.smooth: dict[str, float] = {}

    def add(self, name: str, value: float | None) -> None:
        if value is None:
            return
        self.samples.setdefault(name, []).append(value)
        old = self.smooth.get(name)
        self.smooth[name] = value if old is None else old + SMOOTHING * (value - old)

    def median(self, name: str, skip: int = 0) -> float | None:
        v = self.samples.get(name, [])[skip:]
        return statistics.median(v) if v else None


def next_shot(folder: Path, suffix: str = ".png") -> Path:
    """The next free vkparallax-view-NNN.png (or .mp4: recordings) in `folder`."""
    if not folder.is_dir():
        raise UsageError(f"bad value --screenshot-dir {folder}: expected an existing folder")
    for n in range(1, 100_000):
        p = folder / f"vkparallax-view-{n:03d}{suffix}"
        if not p.exists():
            return p
    raise UsageError(f"--screenshot-dir {folder} is full of screenshots")


def _say(text: str) -> None:
    """A status line: stderr, silenced by -q (docs/cli.md)."""
    from .. import status

    status.status(text)


def run_view(opts: ViewOptions, mats: Materials) -> int:
    """Open the window and run until Esc (or `max_frames`); returns the exit code."""
    mats.base_scene(mats.start)  # scene errors before a window opens
    return _View(opts, mats).run()


class _View:
    def __init__(self, opts: ViewOptions, mats: Materials) -> None:
        from .controls import Controls

        self.opts, self.mats = opts, mats
        self.controls = Controls(
            mats.base_scene,
            mats.names,
            METHODS,
            material=mats.start,
            grid=opts.grid,
            base_for_shape=mats.base_scene,
            shown=opts.shown,
        )
        self.stats = _Stats()
        self.frames = 0
        self.last_image: np.ndarray | None = None
        self.last_pass: ShownPass | None = None  # the pass last_image shows, if any
        self._drawn_pass: ShownPass | None = None  # the pass of the frame in flight
        self.shot_paths: list[Path] = []  # P presses waiting for their frame
        self.recorder: Recorder | None = None  # V: while recording
        self.presented_at = 0.0

    def run(self) -> int:
        opts = self.opts
        w, h = opts.size
        from .window import Window

        self.window = window = Window(w, h, self.controls.title())
        try:
            renderer = self._open(window)
            ctx, failed = renderer.ctx, True
            try:
                self._loop()
                failed = False
            finally:
                self._stop_recording(keep=not failed)
                renderer.close()
            if ctx.validate and not failed:
                ctx.check_validation()  # e.g. objects left alive at vkDestroyDevice
        finally:
            window.close()
        if opts.screenshot is not None:
            from ..output import save_image

            if self.last_image is None:
                raise VkParallaxError("no frame was presented: nothing to save to --screenshot")
            if self.last_pass is not None:
                self.last_pass.save(self.last_image, opts.screenshot)
            else:
                save_image(self.last_image, opts.screenshot)
            _say(f"wrote {opts.screenshot}")
        self._summary()
        return 0

    def _open(self, window: Window) -> Renderer:
        """Renderer, surface, swapchain and presenter on --device. With `auto`, a device that
        cannot present to this display (a GPU under Xvfb, say) gives way to the CPU one."""
        from ..render import Renderer
        from .presenter import Presenter
        from .swapchain import SWAPCHAIN_EXTENSION, Swapchain

        opts = self.opts
        source = "" if opts.screenshot_source == "auto" else opts.screenshot_source
        device = opts.device
        while True:
            self.renderer = renderer = Renderer(
                device,
                validate=opts.validate,
                instance_extensions=window.required_instance_extensions(),
                device_extensions=(SWAPCHAIN_EXTENSION,),
            )
            self.ctx = ctx = renderer.ctx
            try:
                surface = window.create_surface(ctx)
                self.sc = Swapchain(ctx, surface, vsync=opts.vsync)
                if source == "swapchain" and not self.sc.can_read:
                    raise DeviceError(
                        f"--screenshot-source swapchain: {ctx.info.name} does not allow reading "
                        "swapchain images back here (use storage)"
                    )
                if not self.sc.create(*window.framebuffer_size()):
                    window.wait(0.1)  # minimised from the start: the loop creates it later
                self.presenter = Presenter(renderer, self.sc, read_from=source)
                return renderer
            except (DeviceError, VulkanError) as e:
                renderer.close()
                has_cpu = any(d.type == "cpu" for d in ctx.infos)
                if device != "auto" or ctx.info.type == "cpu" or not has_cpu:
                    raise
                _say(f"note: {ctx.info.name} cannot present here ({e}); using --device cpu")
                device = "cpu"

    # -- the loop --------------------------------------------------------------------------------
    def _loop(self) -> None:
        opts, window, sc, pr = self.opts, self.window, self.sc, self.presenter
        ctx = self.ctx
        _say(
            f"vkparallax view: {ctx.info.name}, {sc.format_name}, present {sc.present_mode_name},"
            f" screenshots from the {pr.read_from} image; press H or F1 for the keys"
        )
        recreate, title_at, t_prev = self.sc.swapchain is None, 0.0, None
        try:
            while True:
                window.poll()
                # a stop that landed in a glfw callback (CPython cannot raise it there) ends
                # the loop now, not when the window closes
                signals.check()
                action = self._events()
                if action == "quit" or window.should_close():
                    break
                fb = window.framebuffer_size()
                if fb[0] == 0 or fb[1] == 0:  # minimised: nothing to draw into
                    window.wait(0.1)
                    continue
                if recreate or window.resized or sc.extent != fb:
                    self._finish()
                    window.resized = False
                    if not sc.create(*fb):
                        window.wait(0.1)
                        continue
                    recreate = False
                tw = time.perf_counter()
                self._finish()
                t0 = time.perf_counter()
                self.stats.add("wait", (t0 - tw) * 1e3)
                index, suboptimal = sc.acquire()
                t1 = time.perf_counter()
                if index is None:
                    recreate = True
                    continue
                shot = action == "screenshot"
                if shot:
                    self.shot_paths.append(next_shot(opts.screenshot_dir))
                material = self.mats[self.controls.material]
                recording = self.recorder is not None
                readback = shot or recording or opts.screenshot is not None
                if self.controls.shown == "image":
                    pr.draw(index, self.controls.scenes(*sc.extent), material, readback=readback)
                else:
                    self._draw_pass(index, self.controls.scenes(*sc.extent)[0], material, readback)
                t2 = time.perf_counter()
                if not sc.present(index) or suboptimal:
                    recreate = True
                t3 = time.perf_counter()
                self.presented_at = t3  # the recording's time of this frame
                self.frames += 1
                self.stats.add("acquire", (t1 - t0) * 1e3)
                self.stats.add("record", pr.record_ms)
                self.stats.add("present", (t3 - t2) * 1e3)
                if t_prev is not None:
                    self.stats.add("frame", (t3 - t_prev) * 1e3)
                t_prev = t3
                if t3 - title_at > TITLE_PERIOD_S or shot:
                    title_at = t3
                    window.set_title(self._title())
                if opts.max_frames is not None and self.frames >= opts.max_frames:
                    break
        finally:
            self._finish()

    def _draw_pass(self, index: int, scene: Scene, material: Material, readback: bool) -> None:
        """Show the render pass `controls.shown` of `scene`: its passes rendered as `render
        --passes` renders them, made into its image by vkparallax.passes (the PNG's pixels)
        and copied into the swapchain image."""
        from ..passes import shown_pixels
        from ..scene import height_scale_of

        name = self.controls.shown
        hits = self.renderer.render_hits(scene, material, passes=True)
        assert hits.passes is not None  # (passes=True)
        shown = ShownPass(
            name, hits.passes, scene.shading_model.physical, height_scale_of(scene, material)
        )
        rgba = shown_pixels(name, shown.layers, pbr=shown.pbr, height_scale=shown.height_scale)
        self._drawn_pass = shown if readback else None
        self.presenter.draw_image(index, rgba, readback=readback)

    def _finish(self) -> None:
        """Collect the frame in flight: its GPU time and any screenshot it was asked for."""
        gpu, image = self.presenter.finish()
        drawn, self._drawn_pass = self._drawn_pass, None
        self.stats.add("gpu", gpu)
        if self.ctx.validate:
            self.ctx.check_validation()
        if image is None:
            return
        self.last_image, self.last_pass = image, drawn
        if self.recorder is not None:
            if image.shape[1::-1] != self.recorder.window_size:
                self._stop_recording(why="the window was resized")
            else:
                self.recorder.add(image, self.presented_at)
        if self.shot_paths:
            from ..output import save_image

            path = self.shot_paths.pop(0)
            if drawn is not None:
                drawn.save(image, path)
            else:
                save_image(image, path)
            _say(f"saved {path}")

    def _events(self) -> str | None:
        """Apply queued input in order; stop at a screenshot so that it shows exactly the
        state of the keys pressed before it (the rest waits for the next frame)."""
        from .controls import help_text

        c, window, q = self.controls, self.window, self.window.events
        while q:
            ev = q.popleft()
            kind = ev[0]
            act = None
            if kind == "key":
                _, name, how, mods = ev
                act = c.key(name, shift=window.shift_down(mods), repeat=how == "repeat")
            elif kind == "button":
                _, name, pressed, mods, x, y = ev
                act = c.mouse_button(name, pressed, x, y, shift=window.shift_down(mods))
            elif kind == "cursor":
                act = c.cursor(ev[1], ev[2])
            elif kind == "scroll":
                act = c.scroll(ev[1])
            if act == "help":
                print("vkparallax view keys:\n" + help_text(), flush=True)  # asked for: stdout
            elif act == "record":
                self._toggle_recording()
            elif act in ("quit", "screenshot"):
                return act
        return None

    # -- recording (V) -----------------------------------------------------------------------
    def _title(self) -> str:
        sm = self.stats.smooth
        return self.controls.title(
            sm.get("gpu"), sm.get("frame"), recording=self.recorder is not None
        )

    def _toggle_recording(self) -> None:
        """V: start recording what is shown (each frame read back and encoded on a thread) to
        the next vkparallax-view-NNN.mp4 in --screenshot-dir, or stop and finish the file."""
        if self.recorder is not None:
            self._stop_recording()
        else:
            from ..animate.record import Recorder

            path = next_shot(self.opts.screenshot_dir, ".mp4")
            self.recorder = Recorder(path, self.sc.extent)
            w, h = self.recorder.size
            _say(f"recording {path} ({w}x{h}); V stops")
        self.window.set_title(self._title())

    def _stop_recording(self, *, keep: bool = True, why: str = "") -> None:
        rec, self.recorder = self.recorder, None
        if rec is None:
            return
        if not keep:
            rec.abort()
            return
        n = rec.close()
        note = f" (stopped: {why})" if why else ""
        if n:
            _say(f"saved {rec.path}: {n} frames, {rec.seconds:.1f} s{note}")
        else:
            _say(f"recording stopped before a frame was shown: no {rec.path}{note}")

    def _summary(self) -> None:
        """One line of medians. `present` is the vkQueuePresentKHR call, which on lavapipe
        also waits for the frame's dispatch (the compute runs on the queue's thread); `wait`
        is the fence wait before the next frame; frame - GPU is what presenting costs."""
        st = self.stats

        def med(name: str) -> float | None:
            return st.median(name, skip=1 if name == "gpu" else 0)

        def fmt(v: float | None) -> str:
            return "-" if v is None else f"{v:.2f}"

        frame, gpu = med("frame"), med("gpu")
        over = None if frame is None or gpu is None else frame - gpu
        _say(
            f"view: {self.frames} frames; median ms: frame {fmt(frame)}, GPU {fmt(gpu)} "
            f"(frame - GPU {fmt(over)}); acquire {fmt(med('acquire'))}, record "
            f"{fmt(med('record'))}, present {fmt(med('present'))}, wait {fmt(med('wait'))}"
        )
        sys.stdout.flush()
