"""`vkparallax view`: the interactive window (GLFW + a Vulkan swapchain) running the same
compute shader as `render` on the same device. Keys and mouse: `vkparallax.present.controls`
(H or F1 in the window prints them). With no input the first frame equals `vkparallax render`
with the same flags; `--max-frames` and `--screenshot` make it scriptable."""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from ..errors import DeviceError, UsageError, VkParallaxError
from .common import (
    add_device_arguments,
    add_scene_arguments,
    material_from_args,
    positive_int,
    scene_from_args,
)

NAME = "view"
HELP = "interactive window: modes, step size, height, materials, camera and light"

TITLE_PERIOD_S = 0.25
SMOOTHING = 0.1  # weight of the newest frame in the title's moving averages


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--vsync",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="present in FIFO mode (--no-vsync: mailbox, else immediate)",
    )
    p.add_argument(
        "--max-frames",
        type=positive_int,
        default=None,
        metavar="N",
        help="exit after N presented frames (default: run until Esc; 1 with --screenshot)",
    )
    p.add_argument(
        "--screenshot",
        type=Path,
        default=None,
        metavar="PATH",
        help="save the last presented frame to PATH and exit",
    )
    p.add_argument(
        "--screenshot-dir",
        type=Path,
        default=Path("."),
        metavar="DIR",
        help="folder for the screenshots P saves (vkparallax-view-NNN.png)",
    )
    p.add_argument(
        "--screenshot-source",
        choices=("auto", "swapchain", "storage"),
        default="auto",
        help="read screenshots back from the swapchain image (auto: where the surface allows "
        "it) or from the storage image(s) blitted into it",
    )
    p.add_argument(
        "--grid",
        action="store_true",
        help="start in the 2x2 mode grid (each cell half the window; G toggles)",
    )
    add_device_arguments(p)
    add_scene_arguments(p)
    p.epilog = "--size is the initial window size."


class _Materials:
    """The texture sets the keys choose from: the built-ins, then the one given by flags if it
    is not a built-in. Loaded once each (the Renderer caches GPU copies by identity)."""

    def __init__(self, args: argparse.Namespace) -> None:
        from .. import textures

        self.args = args
        self.names = list(textures.builtin_names())
        self._loaded: dict[int, object] = {}
        first = material_from_args(args)
        if args.material in self.names:
            self.start = self.names.index(args.material)
        elif args.material is None and all(
            f is None for f in (args.color, args.normal, args.height)
        ):
            self.start = 0
        else:
            self.names.append(getattr(first, "name", None) or "user")
            self.start = len(self.names) - 1
        self._loaded[self.start] = first

    def __getitem__(self, i: int) -> object:
        m = self._loaded.get(i)
        if m is None:
            from .. import textures

            m = self._loaded[i] = textures.load_material(self.names[i])
        return m

    def base_scene(self, i: int) -> object:
        """What `render` would draw with these flags and material i (size aside)."""
        m = self[i]
        s = scene_from_args(self.args, m.defaults)
        return s if s.height_scale is not None else s.replace(height_scale=m.height_scale)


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


def _next_shot(folder: Path) -> Path:
    if not folder.is_dir():
        raise UsageError(f"bad value --screenshot-dir {folder}: expected an existing folder")
    for n in range(1, 100_000):
        p = folder / f"vkparallax-view-{n:03d}.png"
        if not p.exists():
            return p
    raise UsageError(f"--screenshot-dir {folder} is full of screenshots")


def _say(text: str) -> None:
    print(text, flush=True)


def run(args: argparse.Namespace) -> int:
    from ..scene import METHODS

    if args.method not in METHODS:
        raise UsageError(
            f"--method {args.method} has no Vulkan shader: the view offers "
            + ", ".join(METHODS)
            + " (use `vkparallax render --backend reference` for it)"
        )
    if args.screenshot is not None:
        from PIL import Image

        if Path(args.screenshot).suffix.lower() not in Image.registered_extensions():
            raise UsageError(
                f"bad value --screenshot {args.screenshot}: expected an image name such as shot.png"
            )
        if not Path(args.screenshot).resolve().parent.is_dir():
            raise UsageError(f"bad value --screenshot {args.screenshot}: its folder does not exist")
        if args.max_frames is None:
            args.max_frames = 1
    mats = _Materials(args)
    mats.base_scene(mats.start)  # flag errors before a window opens
    return _View(args, mats).run()


class _View:
    def __init__(self, args: argparse.Namespace, mats: _Materials) -> None:
        from ..present.controls import Controls
        from ..scene import METHODS

        self.args, self.mats = args, mats
        self.controls = Controls(
            mats.base_scene, mats.names, METHODS, material=mats.start, grid=args.grid
        )
        self.stats = _Stats()
        self.frames = 0
        self.last_image = None
        self.shot_paths: list[Path] = []  # P presses waiting for their frame

    def run(self) -> int:
        args = self.args
        w, h = args.size
        from ..present.window import Window

        self.window = window = Window(w, h, self.controls.title())
        try:
            renderer = self._open(window)
            ctx, failed = renderer.ctx, True
            try:
                self._loop()
                failed = False
            finally:
                renderer.close()
            if ctx.validate and not failed:
                ctx.check_validation()  # e.g. objects left alive at vkDestroyDevice
        finally:
            window.close()
        if args.screenshot is not None:
            from ..imageio import save_image

            if self.last_image is None:
                raise VkParallaxError("no frame was presented: nothing to save to --screenshot")
            save_image(self.last_image, args.screenshot)
            _say(f"wrote {args.screenshot}")
        self._summary()
        return 0

    def _open(self, window: object) -> object:
        """Renderer, surface, swapchain and presenter on --device. With `auto`, a device that
        cannot present to this display (a GPU under Xvfb, say) gives way to the CPU one."""
        from ..errors import VulkanError
        from ..present.presenter import Presenter
        from ..present.swapchain import SWAPCHAIN_EXTENSION, Swapchain
        from ..renderer import Renderer

        args = self.args
        source = "" if args.screenshot_source == "auto" else args.screenshot_source
        device = args.device
        while True:
            renderer = Renderer(
                device,
                validate=args.validate,
                instance_extensions=window.required_instance_extensions(),
                device_extensions=(SWAPCHAIN_EXTENSION,),
            )
            self.ctx = ctx = renderer.ctx
            try:
                surface = window.create_surface(ctx)
                self.sc = Swapchain(ctx, surface, vsync=args.vsync)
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
        args, window, sc, pr = self.args, self.window, self.sc, self.presenter
        ctx = self.ctx
        _say(
            f"vkparallax view: {ctx.info.name}, {sc.format_name}, present {sc.present_mode_name},"
            f" screenshots from the {pr.read_from} image; press H or F1 for the keys"
        )
        recreate, title_at, t_prev = self.sc.swapchain is None, 0.0, None
        try:
            while True:
                window.poll()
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
                    self.shot_paths.append(_next_shot(args.screenshot_dir))
                material = self.mats[self.controls.material]
                pr.draw(
                    index,
                    self.controls.scenes(*sc.extent),
                    material,
                    readback=shot or args.screenshot is not None,
                )
                t2 = time.perf_counter()
                if not sc.present(index) or suboptimal:
                    recreate = True
                t3 = time.perf_counter()
                self.frames += 1
                self.stats.add("acquire", (t1 - t0) * 1e3)
                self.stats.add("record", pr.record_ms)
                self.stats.add("present", (t3 - t2) * 1e3)
                if t_prev is not None:
                    self.stats.add("frame", (t3 - t_prev) * 1e3)
                t_prev = t3
                if t3 - title_at > TITLE_PERIOD_S or shot:
                    title_at = t3
                    sm = self.stats.smooth
                    window.set_title(self.controls.title(sm.get("gpu"), sm.get("frame")))
                if args.max_frames is not None and self.frames >= args.max_frames:
                    break
        finally:
            self._finish()

    def _finish(self) -> None:
        """Collect the frame in flight: its GPU time and any screenshot it was asked for."""
        gpu, image = self.presenter.finish()
        self.stats.add("gpu", gpu)
        if self.ctx.validate:
            self.ctx.check_validation()
        if image is None:
            return
        self.last_image = image
        if self.shot_paths:
            from ..imageio import save_image

            path = self.shot_paths.pop(0)
            save_image(image, path)
            _say(f"saved {path}")

    def _events(self) -> str | None:
        """Apply queued input in order; stop at a screenshot so that it shows exactly the
        state of the keys pressed before it (the rest waits for the next frame)."""
        from ..present.controls import help_text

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
                _say("vkparallax view keys:\n" + help_text())
            elif act in ("quit", "screenshot"):
                return act
        return None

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
