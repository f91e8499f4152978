"""The MP4 `vkparallax animate` writes plays in a browser: headless Chromium (Debian's, started
by vkparallax.serve.browser so that it reaches nothing but 127.0.0.1) loads the clip from a
server on 127.0.0.1, reports it playable, plays it to the end, and shows the four modes of the
`modes` preset: a frame of each segment, drawn into a canvas, is closest to `render` of that
frame's scene."""

from __future__ import annotations

import base64
import functools
import http.server
import threading
from pathlib import Path

import numpy as np
import pytest
from conftest import skip_or_fail
from PIL import Image

from vkparallax.cli import build_parser, main
from vkparallax.scene import command_flags

FLAGS = ["--preset", "modes", "--frames", "16", "--fps", "8", "--size", "320x240"]
PAGE = "<!doctype html><video id=v muted playsinline></video><canvas id=c></canvas>"


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args: object) -> None:
        pass


@pytest.fixture
def served(tmp_path):
    (tmp_path / "index.html").write_text(PAGE)
    handler = functools.partial(_Quiet, directory=str(tmp_path))
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    t = threading.Thread(target=httpd.serve_forever, daemon=True)
    t.start()
    try:
        yield tmp_path, f"http://127.0.0.1:{httpd.server_address[1]}"
    finally:
        httpd.shutdown()
        httpd.server_close()


@pytest.fixture
def browser():
    from vkparallax.serve import browser as chromium

    missing = chromium.available()
    if missing:
        skip_or_fail(f"needs {missing}")
    with chromium.Browser(800, 600) as b:
        yield b


LOAD = """
const done = arguments[arguments.length - 1];
const v = document.getElementById('v');
fetch(arguments[0]).then(r => r.blob()).then(b => {
  v.onloadeddata = () => done({
    probably: v.canPlayType('video/mp4; codecs="avc1.42E01E"'),
    width: v.videoWidth, height: v.videoHeight, duration: v.duration});
  v.onerror = () => done({error: String(v.error && v.error.message)});
  v.src = URL.createObjectURL(b);
});
"""

FRAME_AT = """
const done = arguments[arguments.length - 1];
const v = document.getElementById('v'), c = document.getElementById('c');
// A frame drawn at once on 'seeked' can still be the previous one under load: draw after two
// animation frames (the seeked frame composited).
const capture = () => {
  c.width = v.videoWidth; c.height = v.videoHeight;
  const g = c.getContext('2d');
  g.drawImage(v, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let s = '';
  for (let i = 0; i < d.length; i += 0x8000)
    s += String.fromCharCode.apply(null, d.subarray(i, i + 0x8000));
  done(btoa(s));
};
v.onseeked = () => requestAnimationFrame(() => requestAnimationFrame(capture));
v.currentTime = arguments[0];
"""

PLAY = """
const done = arguments[arguments.length - 1];
const v = document.getElementById('v');
v.currentTime = 0;
v.onended = () => done({ended: true, time: v.currentTime});
v.play().catch(e => done({error: String(e)}));
"""


def psnr(a: np.ndarray, b: np.ndarray) -> float:
    d = np.mean((a.astype(np.float64) - b.astype(np.float64)) ** 2)
    return float("inf") if d == 0 else float(10 * np.log10(255**2 / d))


def test_the_mp4_plays_in_chromium_and_shows_the_four_modes(served, browser, tmp_path):
    from vkparallax.cli.animate import build_timeline
    from vkparallax.cli.common import material_from_args

    folder, url = served
    assert main(["animate", "-o", str(folder / "modes.mp4"), *FLAGS, "--caption", "none"]) == 0
    args = build_parser().parse_args(["animate", "-o", "x.mp4", *FLAGS])
    tl = build_timeline(args, material_from_args(args))
    d = browser.driver
    d.get(url + "/index.html")
    info = d.execute_async_script(LOAD, url + "/modes.mp4")
    assert "error" not in info, info
    assert info["probably"] == "probably"
    assert (info["width"], info["height"]) == (320, 240)
    assert info["duration"] == pytest.approx(2.0, abs=0.05)  # 16 frames at 8 fps
    renders = {}
    for k in (2, 6, 10, 14):  # the middle of each mode's segment
        scene = tl[k]
        out = tmp_path / f"r{k}.png"
        assert main(["render", "-o", str(out), *command_flags(scene)]) == 0
        renders[scene.mode] = np.asarray(Image.open(out).convert("RGB"))
    for k in (2, 6, 10, 14):
        mode = tl[k].mode
        for _ in range(3):  # a loaded machine may still hand over the previous frame
            data = d.execute_async_script(FRAME_AT, (k + 0.5) / 8)  # within frame k's interval
            shown = np.frombuffer(base64.b64decode(data), np.uint8).reshape(240, 320, 4)[..., :3]
            scores = {m: psnr(shown, r) for m, r in renders.items()}
            if max(scores, key=scores.get) == mode:
                break
        assert max(scores, key=scores.get) == mode, (k, scores)  # this segment's mode
        assert scores[mode] >= 35, (k, scores)  # through the browser's own YUV -> RGB
    played = d.execute_async_script(PLAY)
    assert played.get("ended") and played["time"] == pytest.approx(2.0, abs=0.1), played
    assert not Path(folder / ".modes.mp4").exists()
