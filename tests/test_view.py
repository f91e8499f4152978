"""`vkparallax view` in a real window under an Xvfb started here, on lavapipe, validation on.

The view runs in-process (GLFW wants the main thread) so the autouse fixture of conftest.py
sees every validation message, including those of vkDestroyDevice (objects left alive); a
driver thread sends input through the X server with xdotool and waits for the screenshots
that `P` saves. Screenshots are compared with `vkparallax render` of the same scene."""

from __future__ import annotations

import os
import random
import re
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import skip_or_fail
from imagecheck import assert_close
from PIL import Image

from vkparallax.cli import build_parser, main
from vkparallax.passes import PASSES
from vkparallax.vk.context import VALIDATION_LOG

SHOT = re.compile(r"vkparallax-view-(\d+)\.png$")
TIMEOUT_S = 40


def _start_xvfb() -> tuple[subprocess.Popen, str]:
    """Xvfb on a free display number, up once a client sees its 1280x720 screen. Numbers are
    random and high: a display of another session sharing this host's abstract socket
    namespace may hold a low one without a lock file visible here."""
    rng = random.Random()
    for _ in range(10):
        n = rng.randrange(200, 2000)
        if Path(f"/tmp/.X{n}-lock").exists() or Path(f"/tmp/.X11-unix/X{n}").exists():
            continue
        proc = subprocess.Popen(
            ["Xvfb", f":{n}", "-screen", "0", "1280x720x24", "-nolisten", "tcp"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        env = dict(os.environ, DISPLAY=f":{n}")
        deadline = time.monotonic() + 10
        while proc.poll() is None and time.monotonic() < deadline:
            r = subprocess.run(
                ["xdotool", "getdisplaygeometry"], env=env, capture_output=True, text=True
            )
            if r.returncode == 0 and r.stdout.split() == ["1280", "720"]:
                return proc, f":{n}"
            time.sleep(0.05)
        _stop(proc)
    pytest.fail("could not start Xvfb on a free display")


def _stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(5)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


@pytest.fixture(scope="module")
def xvfb():
    """A fresh Xvfb for this module's tests, killed afterwards."""
    if not (shutil.which("Xvfb") and shutil.which("xdotool")):
        skip_or_fail("needs Xvfb and xdotool (apt-get install xvfb xdotool)")
    proc, name = _start_xvfb()
    try:
        yield name
    finally:
        _stop(proc)


@pytest.fixture
def display(xvfb, monkeypatch):
    monkeypatch.setenv("DISPLAY", xvfb)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    return xvfb


def load(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGBA"))


def render(tmp_path: Path, name: str, *flags: str) -> np.ndarray:
    """`vkparallax render` (in-process) of the same flags."""
    out = tmp_path / f"render-{name}.png"
    assert main(["render", "-o", str(out), *flags]) == 0
    return load(out)


def same(got: np.ndarray, want: np.ndarray, name: str) -> None:
    assert got.shape == want.shape, (name, got.shape, want.shape)
    assert_close(got, want, f"view-{name}", max_share=0.001, threshold=2, min_psnr=45)


class Driver(threading.Thread):
    """Sends input to the view's window and waits for each screenshot (`P`) to be saved."""

    def __init__(self, display: str, shots: Path, steps: list[tuple]) -> None:
        super().__init__(daemon=True)
        self.env = dict(os.environ, DISPLAY=display)
        self.shots, self.steps = shots, steps
        self.error: BaseException | None = None
        self.wid = ""
        self.titles: list[str] = []  # the window title after each screenshot step

    def xdo(self, *args: str) -> str:
        for i in range(5):  # a new X connection is sometimes dropped at once (see window.py)
            r = subprocess.run(
                ["xdotool", *args], env=self.env, capture_output=True, text=True, timeout=20
            )
            if "open display" not in r.stderr:
                break
            time.sleep(0.05 * (i + 1))
        return r.stdout.strip()

    def saved(self) -> int:
        return sum(1 for p in self.shots.iterdir() if SHOT.match(p.name))

    def run(self) -> None:
        try:
            deadline = time.monotonic() + 20
            while not self.wid and time.monotonic() < deadline:
                self.wid = self.xdo("search", "--name", "^vkparallax view").split("\n")[0]
                time.sleep(0.05)
            assert self.wid, "the window did not appear"
            self.xdo("windowfocus", "--sync", self.wid)
            for kind, *args in self.steps:
                if kind == "keys":  # the last of them is P: wait for its screenshot(s)
                    want = self.saved() + args.count("p")
                    self.xdo("key", "--delay", "20", *args)
                    deadline = time.monotonic() + 20
                    while self.saved() < want:
                        assert time.monotonic() < deadline, f"no screenshot after {args}"
                        time.sleep(0.02)
                    self.titles.append(self.xdo("getwindowname", self.wid))
                elif kind == "resize":
                    self.xdo("windowsize", "--sync", self.wid, *map(str, args))
                elif kind == "drag":  # left-drag from (x0, y0) to (x1, y1), window pixels
                    x0, y0, x1, y1 = map(str, args)
                    self.xdo("mousemove", "--window", self.wid, x0, y0, "mousedown", "1")
                    self.xdo("mousemove", "--window", self.wid, x1, y1, "mouseup", "1")
        except BaseException as e:
            self.error = e
        finally:
            if self.wid:
                self.xdo("key", "Escape")


def run_view(display: str, shots: Path, steps: list[tuple], *flags: str) -> tuple:
    """Run `vkparallax view` here in the main thread while a Driver sends `steps`: the exit
    code, the screenshots in order and the window titles seen after each of them."""
    shots.mkdir(exist_ok=True)
    driver = Driver(display, shots, steps)

    def too_long(*_: object) -> None:
        raise TimeoutError(f"view still running after {TIMEOUT_S} s")

    old = signal.signal(signal.SIGALRM, too_long)
    signal.alarm(TIMEOUT_S)
    try:
        driver.start()
        rc = main(["view", "--validate", "--no-vsync", "--screenshot-dir", str(shots), *flags])
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
        driver.join(10)
    if driver.error:
        raise driver.error
    saved = (p for p in shots.iterdir() if SHOT.match(p.name))
    return rc, sorted(saved, key=lambda p: int(SHOT.match(p.name)[1])), driver.titles


def test_view_takes_every_scene_flag_of_render():
    import argparse

    from vkparallax.cli.common import add_device_arguments, add_scene_arguments

    shared = argparse.ArgumentParser(add_help=False)
    add_scene_arguments(shared)
    add_device_arguments(shared)
    sub = build_parser()._subparsers._group_actions[0].choices
    render = {a.dest: a for a in sub["render"]._actions}
    view = {a.dest: a for a in sub["view"]._actions}
    for a in shared._actions:
        for cmd in (render, view):
            assert a.dest in cmd, a.dest
            assert cmd[a.dest].option_strings == a.option_strings, a.dest
            assert cmd[a.dest].default == a.default, a.dest


def test_no_display_is_one_clean_line(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", "--max-frames", "1"]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "vkparallax render" in err and "xvfb-run" in err


def test_first_frame_equals_render(display, tmp_path, capsys):
    flags = ["--size", "120x90", "--mode", "2", "--material", "cobbles", "--eye", "0.3,1,1.8"]
    shot = tmp_path / "first.png"
    assert main(["view", "--validate", "--screenshot", str(shot), *flags]) == 0
    assert "wrote" in capsys.readouterr().err
    same(load(shot), render(tmp_path, "first", *flags), "first-frame")


def test_grid_screenshot_from_the_storage_images_equals_render_grid(display, tmp_path):
    shot = tmp_path / "grid.png"
    rc = main(
        ["view", "--validate", "--grid", "--size", "161x121", "--max-frames", "2"]
        + ["--screenshot", str(shot), "--screenshot-source", "storage", "--no-specular"]
    )
    assert rc == 0
    got = load(shot)
    want = render(tmp_path, "grid", "--grid", "--size", "80x60", "--no-specular")
    same(got[:120, :160], want, "grid-storage")
    assert (got[120:, :, :3] == 0).all() and (got[:, 160:, :3] == 0).all()  # background


def test_a_leaked_object_is_reported_at_close():
    """The control for "validation stays silent after close": a leak is not silent."""
    from vkparallax.vk.context import Context

    start = len(VALIDATION_LOG)
    ctx = Context("auto", validate=True)
    vk = ctx.vk
    vk.vkCreateSemaphore(ctx.device, vk.VkSemaphoreCreateInfo(), None)
    ctx.close()
    leaks = [m for s, m in VALIDATION_LOG[start:] if s == "error"]
    del VALIDATION_LOG[start:]  # expected here: keep the autouse check quiet
    assert any("vkDestroyDevice" in m and "SEMAPHORE" in m for m in leaks), leaks


def test_keys_resize_and_mouse_change_what_is_shown(display, tmp_path, capsys):
    from vkparallax.textures import load_material

    hs = load_material("bricks").height_scale
    up, down = round(round(hs + 0.01, 6) + 0.01, 6), round(hs - 0.02 + 1e-12, 6)
    steps = [
        ("keys", "p"),  # 1: the start
        ("keys", "1", "p", "3", "p"),  # 2, 3: one burst; each P sees only the keys before it
        ("keys", "Up", "Up", "p"),  # 4
        ("keys", *["Down"] * 4, "p"),  # 5
        ("keys", *["Down"] * 12, "p"),  # 6: height exactly 0 (the lab's question 2)
        ("keys", "g", "p"),  # 7: the grid
        ("resize", 230, 170),  # three resizes in a row, no frame waited for in between
        ("resize", 320, 200),
        ("resize", 260, 180),
        ("keys", "p"),  # 8: the grid at the new size
        ("keys", "g", "r", "p"),  # 9: reset, new size
        ("drag", 100, 100, 160, 80),
        ("keys", "p"),  # 10: orbited
        ("keys", "h"),
    ]
    start = len(VALIDATION_LOG)
    rc, shots, titles = run_view(display, tmp_path / "shots", steps, "--size", "200x150")
    # The window is closed and every Vulkan object destroyed: nothing was reported, leaks at
    # vkDestroyDevice included.
    assert [m for s, m in VALIDATION_LOG[start:] if s == "error"] == []
    out, err = capsys.readouterr()
    assert rc == 0 and len(shots) == 10, (rc, shots, out, err)
    assert "Up / Down" in out  # H printed the key table
    for i, parts in {
        0: ("mode 3 bump+parallax", "pom", "step auto 1/8..1/32", "height 0.060", "bricks"),
        1: ("mode 3", "GPU", "ms / frame"),
        2: (f"height {up:.3f}",),
        4: ("height 0.000",),
        5: ("grid 0-3",),
    }.items():
        assert all(p in titles[i] for p in parts), (titles[i], parts)
    summary = r"view: \d+ frames; median ms: frame [\d.]+, GPU [\d.]+"
    assert re.search(summary, err), err  # a status line: stderr (spec §4)
    img = [load(p) for p in shots]
    size = ["--size", "200x150"]
    same(img[0], render(tmp_path, "start", *size), "start")
    same(img[1], render(tmp_path, "mode1", *size, "--mode", "1"), "mode-1")
    same(img[2], img[0], "mode-3")
    assert not np.array_equal(img[1], img[2])
    same(img[3], render(tmp_path, "up", *size, "--height-scale", str(up)), "up")
    same(img[4], render(tmp_path, "down", *size, "--height-scale", str(down)), "down")
    assert not np.array_equal(img[3], img[4])
    zero = render(tmp_path, "zero", *size, "--height-scale", "0")
    same(img[5], zero, "height-0")
    grid = ["--grid", "--height-scale", "0"]
    same(img[6], render(tmp_path, "grid", "--size", "100x75", *grid), "grid")
    same(img[7], render(tmp_path, "grid2", "--size", "130x90", *grid), "grid-resized")
    same(img[8], render(tmp_path, "reset", "--size", "260x180"), "reset-resized")
    assert img[9].shape == img[8].shape and not np.array_equal(img[9], img[8])  # orbited


def test_method_specular_normal_material_and_step_keys(display, tmp_path):
    from vkparallax.present.controls import STEP_COUNTS
    from vkparallax.scene import METHODS
    from vkparallax.textures import load_material

    others = list(METHODS[1:])
    steps = [("keys", "m", "p") for _ in others]  # M walks every method, P after each
    steps += [("keys", "m", "s", "p"), ("keys", "n", "p"), ("keys", "w", "p")]
    steps += [("keys", "Right", "p"), ("keys", "Left", "Left", "p")]
    rc, shots, titles = run_view(display, tmp_path / "shots", steps, "--size", "160x120")
    assert rc == 0 and len(shots) == len(steps)
    img = [load(p) for p in shots]
    size = ["--size", "160x120"]
    for i, m in enumerate(others):
        assert m in titles[i]
        same(img[i], render(tmp_path, m, *size, "--method", m), f"method-{m}")
    k = len(others)
    flat = [*size, "--no-specular"]
    same(img[k], render(tmp_path, "nospec", *flat), "no-specular")
    flat += ["--shading-normal", "surface"]
    same(img[k + 1], render(tmp_path, "surface", *flat), "surface-normal")
    flat += ["--material", "cobbles"]
    same(img[k + 2], render(tmp_path, "cobbles", *flat), "material-w")
    n = load_material("cobbles").defaults.get("max_samples", 32)
    n1 = min(c for c in STEP_COUNTS if c > n)
    n2 = max(c for c in STEP_COUNTS if c < max(c for c in STEP_COUNTS if c < n1))
    assert f"step 1/{n1}" in titles[k + 3] and "cobbles" in titles[k + 3]
    same(img[k + 3], render(tmp_path, "right", *flat, "--step-size", repr(1 / n1)), "step-right")
    same(img[k + 4], render(tmp_path, "left", *flat, "--step-size", repr(1 / n2)), "step-left")


def test_auto_device_that_cannot_present_gives_way_to_the_cpu(
    display, tmp_path, monkeypatch, capsys
):
    """A GPU under Xvfb usually cannot present: `--device auto` then uses lavapipe."""
    import dataclasses

    import vkparallax.present.swapchain as swapchain
    import vkparallax.vk.context as context
    from vkparallax.errors import DeviceError

    real_choose, real_init = context.choose_device, swapchain.Swapchain.__init__

    def choose(infos, want):  # pretend `auto` and device 0 are a GPU
        info, why = real_choose(infos, want)
        gpu = want in ("auto", "0")
        return (dataclasses.replace(info, type="discrete") if gpu else info), why

    def init(self, ctx, surface, *, vsync):
        if ctx.info.type == "discrete":
            raise DeviceError(f"{ctx.info.name} cannot present to this window")
        real_init(self, ctx, surface, vsync=vsync)

    monkeypatch.setattr(context, "choose_device", choose)
    monkeypatch.setattr(swapchain.Swapchain, "__init__", init)
    shot = tmp_path / "s.png"
    assert main(["view", "--validate", "--size", "64x48", "--screenshot", str(shot)]) == 0
    assert load(shot).shape == (48, 64, 4)
    assert "cannot present here" in capsys.readouterr().err
    # A device asked for by name is not replaced.
    assert main(["view", "--device", "0", "--size", "64x48", "--max-frames", "1"]) == 1


def test_v_records_what_is_shown_to_an_mp4(display, tmp_path, capsys):
    import av

    steps = [("keys", "v", "p"), ("keys", "1", "p"), ("keys", "v", "p")]
    shots = tmp_path / "shots"
    rc, _, titles = run_view(display, shots, steps, "--size", "200x150")
    out = capsys.readouterr().err
    assert rc == 0
    assert "REC" in titles[0] and "REC" in titles[1] and "REC" not in titles[2]
    clips = sorted(shots.glob("*.mp4"))
    assert [p.name for p in clips] == ["vkparallax-view-001.mp4"]
    with av.open(str(clips[0])) as c:
        decoded = list(c.decode(video=0))
    frames = [f.to_ndarray(format="rgb24") for f in decoded]
    times = [f.time for f in decoded]
    assert re.search(rf"saved .*vkparallax-view-001\.mp4: {len(frames)} frames", out), out
    assert len(frames) >= 2 and all(
        a < b for a, b in zip(times, times[1:], strict=False)
    )  # shown times

    def psnr(a, b):
        d = np.mean((a.astype(float) - b[..., :3].astype(float)) ** 2)
        return 10 * np.log10(255**2 / d) if d else float("inf")

    size = ["--size", "200x150"]
    mode3, mode1 = render(tmp_path, "m3", *size), render(tmp_path, "m1", *size, "--mode", "1")
    assert frames[0].shape == (150, 200, 3)
    assert psnr(frames[0], mode3) >= 30 and psnr(frames[0], mode3) > psnr(frames[0], mode1)
    assert psnr(frames[-1], mode1) >= 30 and psnr(frames[-1], mode1) > psnr(frames[-1], mode3)


def test_a_stop_lost_in_a_callback_ends_the_loop_at_the_next_frame(display, monkeypatch):
    # a SIGTERM that arrives inside a glfw callback cannot be raised there: signals keeps
    # it pending. The loop must raise it at its next poll, not run on until the window closes
    from vkparallax import signals
    from vkparallax.present.window import Window

    polls = []
    poll = Window.poll

    def counted(self):
        poll(self)
        polls.append(1)
        if len(polls) == 3:
            signals._PENDING = signal.SIGTERM  # as signals' callback guard leaves it

    monkeypatch.setattr(Window, "poll", counted)
    try:
        code = main(["view", "--size", "64x48", "--mode", "2", "--max-frames", "200"])
    finally:
        signals._PENDING = None
        signals.install()  # re-arm what the stop silenced
    assert code == 128 + signal.SIGTERM
    assert len(polls) == 3


# -- render passes (--pass, A) ---------------------------------------------------------------
PASS_FLAGS = ["--size", "96x72", "--material", "cobbles", "--eye", "0.3,1,1.8"]


def _render_passes(tmp_path: Path, *flags: str) -> dict[str, np.ndarray]:
    """`render --passes all -o r.png`: the image and every pass PNG beside it, as stored."""
    out = tmp_path / "r.png"
    assert main(["render", "--passes", "all", "-o", str(out), *flags]) == 0
    files = {"image": out} | {n: tmp_path / f"r.{n}.png" for n in PASSES}
    return {n: np.asarray(Image.open(p)) for n, p in files.items()}


def test_a_cycles_the_passes_and_p_saves_renders_pass_pngs(display, tmp_path):
    """Starting at --pass albedo, A walks normal, depth, ao, occlusion, image, and Shift+A
    back to occlusion; each P saves the very file `render --passes` writes (the same pixels,
    the depth PNG's 16 bits included), and the title names the pass."""
    steps = [("keys", "p")] + [("keys", "a", "p") for _ in range(5)]
    steps += [("keys", "shift+a", "p")]
    rc, shots, titles = run_view(
        display, tmp_path / "shots", steps, "--pass", "albedo", *PASS_FLAGS
    )
    assert rc == 0 and len(shots) == 7
    want = _render_passes(tmp_path, *PASS_FLAGS)
    order = ["albedo", "normal", "depth", "ao", "occlusion", "image", "occlusion"]
    for i, name in enumerate(order):
        got = np.asarray(Image.open(shots[i]))
        if name == "image":
            assert "pass " not in titles[i], titles[i]
            same(load(shots[i]), np.asarray(Image.open(tmp_path / "r.png").convert("RGBA")), name)
            continue
        assert f"pass {name}" in titles[i], (i, titles[i])
        assert got.dtype == want[name].dtype and np.array_equal(got, want[name]), name
    assert np.asarray(Image.open(shots[2])).dtype == np.uint16  # depth: 16-bit grey


@pytest.mark.parametrize("source", ["swapchain", "storage"])
def test_the_window_shows_the_pass_as_render_writes_it(display, tmp_path, source):
    """What the window holds (read back from the swapchain image, lossless .tga) is the pass
    PNG's pixels; depth's 16-bit grey reduced to 8 bits."""
    want = _render_passes(tmp_path, *PASS_FLAGS)
    for name in ("normal", "depth"):
        shot = tmp_path / f"{name}-{source}.tga"
        flags = ["--screenshot", str(shot), "--screenshot-source", source, "--pass", name]
        assert main(["view", "--validate", *flags, *PASS_FLAGS]) == 0
        got = np.asarray(Image.open(shot).convert("RGBA"))
        if name == "depth":
            grey = ((want["depth"].astype(np.uint32) + 128) // 257).astype(np.uint8)
            assert np.array_equal(got[..., 0], grey) and (got[..., 3] == 255).all()
        else:
            assert np.array_equal(got, want[name]), name


def test_bad_pass_is_one_line(capsys):
    assert main(["view", "--pass", "albedos", "--max-frames", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert "--pass" in err and "albedos" in err and "occlusion" in err
    assert main(["view", "--pass", "normal", "--grid", "--max-frames", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--grid" in err, err


def test_image_frames_make_no_pass_buffer(display, tmp_path, monkeypatch):
    """Frames of the image run as before: no frame target with a pass buffer is made; one
    showing a pass makes one (the control)."""
    from vkparallax.render import targets

    made = []
    init = targets.Target.__init__

    def record(self, ctx, w, h, aux, radiance=False, passes=False):
        made.append(passes)
        init(self, ctx, w, h, aux, radiance, passes)

    monkeypatch.setattr(targets.Target, "__init__", record)
    assert main(["view", "--size", "64x48", "--max-frames", "3"]) == 0
    assert made and not any(made)
    made.clear()
    assert main(["view", "--size", "64x48", "--max-frames", "3", "--pass", "ao"]) == 0
    assert any(made)
