"""`vkparallax serve` in a real browser: headless Chromium (Debian's, through Selenium and the
system chromedriver, nothing fetched from the network) loads the page from a server running in
this process on 127.0.0.1; the canvas pixels are read back with getImageData and compared with
`vkparallax render` of the same flags. One browser for the module (a second one for the
two-clients test)."""

from __future__ import annotations

import asyncio
import os
import shlex
from pathlib import Path

import numpy as np
import pytest
from conftest import skip_or_fail
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys
from serveclient import parts, pixels

from vkparallax.cli import main
from vkparallax.reference.metrics import image_metrics
from vkparallax.serve import BackgroundServer
from vkparallax.serve import browser as chromium

SIZE = "320x240"
DOCS = Path(__file__).resolve().parents[1] / "docs"


@pytest.fixture(scope="module")
def server():
    # The time budget is tested in test_serve_budget.py; here a loaded machine's slow frames
    # (a 640x480 grid predicted at 0.8 s beside other work) must not be refused.
    options, catalog = parts("--size", SIZE, "--frame-budget-ms", "60000")
    with BackgroundServer(options, catalog) as bg:
        yield bg


@pytest.fixture(scope="module")
def browser():
    missing = chromium.available()
    if missing:
        skip_or_fail(f"needs {missing}")
    with chromium.Browser() as b:
        yield b


def render(tmp_path: Path, *flags: str, name: str = "r.png") -> bytes:
    """The bytes `vkparallax render FLAGS -o FILE` writes."""
    out = tmp_path / name
    assert main(["render", *flags, "-o", str(out)]) == 0
    return out.read_bytes()


def run_command(cmd: str, tmp_path: Path, name: str = "cmd.png") -> bytes:
    """Run the page's `vkparallax render ... -o out.png` line with -o into tmp_path."""
    words = shlex.split(cmd)
    assert words[:2] == ["vkparallax", "render"] and words[-2] == "-o"
    return render(tmp_path, *words[2:-2], name=name)


def press(browser, *keys: str) -> None:
    ActionChains(browser.driver).send_keys(*keys).perform()


def test_first_frame_equals_render(server, browser, tmp_path):
    header = browser.open(server.url)
    assert header["format"] == "png" and header["frame"] == 1
    assert np.array_equal(browser.canvas(), pixels(render(tmp_path, "--size", SIZE)))


def test_pressing_1_settles_to_render_mode_1(server, browser, tmp_path):
    browser.open(server.url)
    press(browser, "1")
    header = browser.wait_frame(lambda h: h["settled"] and h["state"]["scene"]["mode"] == 1)
    assert header["input"] is not None  # the frame says it shows that key press
    want = pixels(render(tmp_path, "--size", SIZE, "--mode", "1"))
    assert np.array_equal(browser.canvas(), want)
    # and the canvas shows the stats line and the command
    stats = browser.driver.find_element(By.ID, "stats").text
    assert "GPU" in stats and "fps" in stats and "PNG 320\u00d7240" in stats
    cmd = browser.driver.find_element(By.ID, "command").get_attribute("value")
    assert cmd == f"vkparallax render --material bricks --size {SIZE} --mode 1 -o out.png"


def test_a_slider_move_changes_the_height_scale_the_server_reports(server, browser):
    start = browser.open(server.url)["state"]["scene"]["height_scale"]
    slider = browser.driver.find_element(By.ID, "height")
    slider.send_keys(Keys.ARROW_RIGHT * 5)  # the range input's own keys: +5 steps of 0.001
    header = browser.wait_frame(
        lambda h: h["settled"] and h["state"]["scene"]["height_scale"] != start
    )
    got = header["state"]["scene"]["height_scale"]
    assert got == pytest.approx(start + 0.005, abs=1e-9)
    label = browser.driver.find_element(By.ID, "height-label").text
    assert label == f"{got:.3f}"


def test_mouse_and_download_png_equal_render(server, browser, tmp_path):
    """Drag to orbit, right-drag for the light, scroll, a method from the picker, then
    Download PNG: its bytes are what the page's command line makes `render` write."""
    browser.open(server.url)
    d = browser.driver
    canvas = d.find_element(By.ID, "frame")
    ActionChains(d).move_to_element(canvas).click_and_hold().move_by_offset(
        30, -12
    ).release().perform()
    ActionChains(d).move_to_element(canvas).context_click().perform()  # press+release, no move
    d.execute_script(
        "arguments[0].dispatchEvent(new WheelEvent('wheel', {deltaY: -200, deltaMode: 0,"
        " bubbles: true, cancelable: true}))",
        canvas,
    )
    from selenium.webdriver.support.ui import Select

    Select(d.find_element(By.ID, "method")).select_by_value("secant")
    header = browser.wait_frame(
        lambda h: h["settled"] and h["state"]["scene"]["method"] == "secant"
    )
    scene = header["state"]["scene"]
    assert scene["eye"] != [0.0, 1.2, 2.2]  # orbited and zoomed
    data = browser.download()
    cmd = browser.last()["state"]["command"]
    assert "--eye" in cmd and "--method secant" in cmd
    assert data == run_command(cmd, tmp_path)  # byte for byte
    assert np.array_equal(browser.canvas(), pixels(data))


def test_frames_while_moving_are_jpeg_close_to_render(browser, tmp_path):
    """A server whose scene never 'settles' (--settle-ms 60000): after the first frame every
    change counts as interaction and comes as JPEG; it stays within 35 dB of render."""
    options, catalog = parts("--size", SIZE, "--settle-ms", "60000")
    with BackgroundServer(options, catalog) as bg:
        assert browser.open(bg.url)["format"] == "png"
        press(browser, "1")
        header = browser.wait_frame(lambda h: h["state"]["scene"]["mode"] == 1)
        assert header["format"] == "jpeg" and not header["settled"]
        got = browser.canvas()
    want = pixels(render(tmp_path, "--size", SIZE, "--mode", "1"))
    m = image_metrics(got[..., :3], want[..., :3])
    assert m.psnr >= 35.0, m


def test_two_browsers_keep_separate_scenes(server, browser, tmp_path):
    browser.open(server.url)
    with chromium.Browser() as other:
        other.open(server.url)
        press(browser, "2")
        press(other, "W", "0")
        a = browser.wait_frame(lambda h: h["settled"] and h["state"]["scene"]["mode"] == 2)
        b = other.wait_frame(
            lambda h: (
                h["settled"]
                and h["state"]["scene"]["mode"] == 0
                and h["state"]["material"] == "cobbles"
            )
        )
        assert a["state"]["material"] == "bricks"
        got_b = other.canvas()
        assert server.call(lambda: len(server.server.sessions)) == 2
    assert np.array_equal(browser.canvas(), pixels(render(tmp_path, "--size", SIZE, "--mode", "2")))
    want_b = render(tmp_path, "--size", SIZE, "--material", "cobbles", "--mode", "0", name="b.png")
    assert np.array_equal(got_b, pixels(want_b))
    assert b["state"]["command"].endswith("--material cobbles --size 320x240 --mode 0 -o out.png")


def test_through_a_tunnel_on_another_local_port(server, browser, tmp_path):
    """What `ssh -L 9000:localhost:8000 server` does: a TCP forwarder on another port; the
    browser opens http://localhost:9000/ (Host and Origin name the tunnel's end) and gets
    the lab, keys included."""

    async def pipe(reader, writer):
        try:
            while data := await reader.read(65536):
                writer.write(data)
                await writer.drain()
        except ConnectionError:
            pass
        finally:
            writer.close()

    async def forward(reader, writer):
        r2, w2 = await asyncio.open_connection("127.0.0.1", server.server.port)
        await asyncio.gather(pipe(reader, w2), pipe(r2, writer))

    async def start():
        return await asyncio.start_server(forward, "127.0.0.1", 0)

    tunnel = server.run(start())
    try:
        port = tunnel.sockets[0].getsockname()[1]
        assert port != server.server.port
        browser.open(f"http://localhost:{port}/")
        press(browser, "2")
        browser.wait_frame(lambda h: h["settled"] and h["state"]["scene"]["mode"] == 2)
        want = pixels(render(tmp_path, "--size", SIZE, "--mode", "2"))
        assert np.array_equal(browser.canvas(), want)
    finally:
        tunnel.close()
        browser.driver.get("about:blank")


def test_page_screenshot(server, browser, tmp_path):
    """The page as docs/serve.md shows it (written there with VKPARALLAX_UPDATE_DOCS=1): the
    2x2 grid at 640x480 (picked in the size menu)."""
    from selenium.webdriver.support.ui import Select

    browser.driver.set_window_size(1000, 860)
    try:
        browser.open(server.url)
        Select(browser.driver.find_element(By.ID, "size")).select_by_value("640x480")
        browser.wait_frame(lambda h: h["settled"] and h["width"] == 640)
        press(browser, "G")
        header = browser.wait_frame(lambda h: h["settled"] and h["state"]["grid"])
        assert (header["width"], header["height"]) == (640, 480)
        assert header["state"]["command"].endswith("--size 320x240 --grid -o out.png")
        shot = tmp_path / "serve.png"
        browser.js("window.scrollTo(0, 0)")
        browser.driver.save_screenshot(str(shot))
        img = pixels(shot.read_bytes())
        assert img.shape[1] == 1000
        canvas = browser.canvas()
        assert canvas.std() > 10  # a picture, not a blank canvas
        if os.environ.get("VKPARALLAX_UPDATE_DOCS") == "1":
            (DOCS / "serve.png").write_bytes(shot.read_bytes())
    finally:
        browser.driver.set_window_size(1280, 900)


def test_the_show_menu_and_url_show_render_passes(server, browser, tmp_path):
    """`?pass=normal` opens the page on the normal pass, the Show menu picks albedo and `A`
    steps on to normal: each canvas is the pass PNG `render --passes` writes (where the
    surface is: a canvas reads alpha-0 pixels back as 0, 0, 0, 0)."""
    from selenium.webdriver.support.ui import Select

    out = tmp_path / "r.png"
    assert main(["render", "--size", SIZE, "--passes", "albedo,normal", "-o", str(out)]) == 0
    want = {n: pixels((tmp_path / f"r.{n}.png").read_bytes()) for n in ("albedo", "normal")}

    def check(name: str) -> None:
        got, w = browser.canvas(), want[name]
        hit = w[..., 3] == 255
        assert hit.any() and np.array_equal(got[..., 3], w[..., 3]), name
        assert np.array_equal(got[hit], w[hit]), name

    try:
        header = browser.open(server.url + "?pass=normal")
        assert header["state"]["pass"] == "normal"
        check("normal")
        assert browser.js("return document.getElementById('pass').value") == "normal"
        Select(browser.driver.find_element(By.ID, "pass")).select_by_value("albedo")
        header = browser.wait_frame(lambda h: h["settled"] and h["state"]["pass"] == "albedo")
        assert header["state"]["command"].endswith("--passes albedo -o out.png")
        check("albedo")
        press(browser, "a")
        browser.wait_frame(lambda h: h["settled"] and h["state"]["pass"] == "normal")
        check("normal")
    finally:
        browser.driver.get("about:blank")
