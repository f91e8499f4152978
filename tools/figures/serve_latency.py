"""Frame rate and latency of `vkparallax serve` as a browser sees them.

Starts the server in this process (127.0.0.1, a free port) with the given `serve` flags and
loads the page in headless Chromium (vkparallax.serve.browser: nothing leaves the machine),
then measures, in the page's own clock (performance.now):

- **drag fps**: a left-button drag across the canvas, one pointer move per animation frame
  (the page's own mouse handlers, so the same messages as a hand), for --drag-s seconds:
  frames drawn per second, and how many were JPEG (moving) vs PNG (settled);
- **key -> frame / settled**: --presses key presses (real key events through WebDriver,
  alternating between two keys), each after the previous one settled plus a pause longer than
  --settle-ms: the time from the page sending the key to drawing the first frame showing it,
  and to drawing the settled (lossless) one.

Medians and 90th percentiles, with the server's own render / encode / GPU times of the same
frames. Example (the figures in docs/serve.md):

    VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json \\
        .venv/bin/python -m tools.figures.serve_latency --size 800x600

On the 16-core/H100 machine, the same command measures lavapipe there (with the
VK_DRIVER_FILES above) or the GPU (`--device gpu`, no VK_DRIVER_FILES)."""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

from vkparallax.cli import build_parser
from vkparallax.cli.serve import catalog_from_args, options_from_args
from vkparallax.serve import BackgroundServer
from vkparallax.serve.browser import Browser, available

DRAG_JS = """
const [seconds, done] = [arguments[0], arguments[arguments.length - 1]];
const c = document.getElementById('frame');
const r = c.getBoundingClientRect();
const cx = r.left + r.width / 2, cy = r.top + r.height / 2;
const frames = [];
const onFrame = (e) => frames.push({t: performance.now(), format: e.detail.format,
  render_ms: e.detail.render_ms, encode_ms: e.detail.encode_ms, gpu_ms: e.detail.gpu_ms,
  server_ms: e.detail.server_ms});
c.addEventListener('vkp-frame', onFrame);
const opts = (x, y, buttons) => ({clientX: x, clientY: y, button: 0, buttons, bubbles: true});
c.dispatchEvent(new MouseEvent('mousedown', opts(cx, cy, 1)));
const t0 = performance.now();
function step() {
  const t = performance.now() - t0;
  const x = cx + 120 * Math.sin(t / 700), y = cy + 40 * Math.sin(t / 1100);
  window.dispatchEvent(new MouseEvent('mousemove', opts(x, y, 1)));
  if (t < seconds * 1000) { requestAnimationFrame(step); return; }
  window.dispatchEvent(new MouseEvent('mouseup', opts(x, y, 0)));
  const t1 = performance.now();
  setTimeout(() => { c.removeEventListener('vkp-frame', onFrame);
    done({frames, t0, t1}); }, 1500);
}
requestAnimationFrame(step);
"""


def _stats(values: list[float]) -> str:
    if not values:
        return "-"
    v = sorted(values)
    p90 = v[min(len(v) - 1, round(0.9 * (len(v) - 1)))]
    return f"median {statistics.median(v):7.1f}  p90 {p90:7.1f}  (n={len(v)})"


def measure(flags: list[str], drag_s: float, presses: int, keys: tuple[str, str]) -> dict:
    from selenium.webdriver.common.action_chains import ActionChains

    args = build_parser().parse_args(["serve", "--port", "0", *flags])
    options, catalog = options_from_args(args), catalog_from_args(args)
    with BackgroundServer(options, catalog) as bg, Browser() as b:
        first = b.open(bg.url)
        device = bg.server.renderloop.device_name
        settle_s = options.settle_s
        # drag: frames drawn while moving
        b.driver.set_script_timeout(drag_s + 60)
        res = b.driver.execute_async_script(DRAG_JS, drag_s)
        moving = [f for f in res["frames"] if f["t"] <= res["t1"]]
        span_s = (res["t1"] - res["t0"]) / 1e3
        drag = {
            "seconds": span_s,
            "frames": len(moving),
            "fps": len(moving) / span_s,
            "jpeg": sum(f["format"] != "png" for f in moving),
            "png": sum(f["format"] == "png" for f in moving),
            "render_ms": [f["render_ms"] for f in moving],
            "encode_ms": [f["encode_ms"] for f in moving],
            "gpu_ms": [f["gpu_ms"] for f in moving if f["gpu_ms"] is not None],
            "settled_after": sum(f["format"] == "png" for f in res["frames"] if f["t"] > res["t1"]),
        }
        # key presses: press -> first frame and -> settled frame
        b.js("window.vkp.latencies.length = 0")
        settled_render, settled_encode, settled_server = [], [], []
        for k in range(presses):
            n = len(b.js("return window.vkp.latencies"))
            ActionChains(b.driver).send_keys(keys[k % 2]).perform()
            deadline = time.monotonic() + 60
            while len(b.js("return window.vkp.latencies")) <= n:
                if time.monotonic() > deadline:
                    raise TimeoutError("no settled frame after a key press")
                time.sleep(0.005)
            last = b.last()
            settled_render.append(last["render_ms"])
            settled_encode.append(last["encode_ms"])
            settled_server.append(last["server_ms"])
            time.sleep(settle_s + 0.3)
        lat = b.js("return window.vkp.latencies")
    return {
        "device": device,
        "size": [first["width"], first["height"]],
        "flags": flags,
        "drag": drag,
        "keys": {
            "pressed": list(keys),
            "frame_ms": [x["frame_ms"] for x in lat],
            "settled_ms": [x["settled_ms"] for x in lat],
            "render_ms": settled_render,
            "encode_ms": settled_encode,
            "server_ms": settled_server,
        },
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--drag-s", type=float, default=8.0, help="length of the drag")
    p.add_argument("--presses", type=int, default=20, help="key presses to time")
    p.add_argument("--keys", default="2,3", help="the two keys pressed in turn")
    p.add_argument("--json", type=Path, default=None, help="also write the raw figures here")
    a, flags = p.parse_known_args(argv)
    missing = available()
    if missing:
        print(f"serve_latency: needs {missing}", file=sys.stderr)
        return 1
    first, _, second = a.keys.partition(",")
    keys = (first, second or first)
    r = measure(flags, a.drag_s, a.presses, keys)
    d, k = r["drag"], r["keys"]
    w, h = r["size"]
    print(f"vkparallax serve, {w}x{h}, {r['device']}, flags {' '.join(flags) or '(none)'}")
    print(
        f"drag {d['seconds']:.1f} s: {d['frames']} frames drawn = {d['fps']:.1f} fps in the "
        f"browser ({d['jpeg']} JPEG, {d['png']} PNG; {d['settled_after']} PNG after release)"
    )
    print(f"  server render ms  {_stats(d['render_ms'])}")
    print(f"  GPU ms            {_stats(d['gpu_ms'])}")
    print(f"  encode ms         {_stats(d['encode_ms'])}")
    print(f"key presses ({'/'.join(keys)} in turn, each after the last settled):")
    print(f"  key -> frame ms   {_stats(k['frame_ms'])}")
    print(f"  key -> settled ms {_stats(k['settled_ms'])}")
    print(f"  server render ms  {_stats(k['render_ms'])}")
    print(f"  encode ms (PNG)   {_stats(k['encode_ms'])}")
    print(f"  server ms         {_stats(k['server_ms'])}  (job made -> frame encoded)")
    if a.json is not None:
        a.json.write_text(json.dumps(r, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
