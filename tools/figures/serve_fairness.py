"""Another page's key latency while one page cycles through expensive variants of the shader
(the hardening round-4 probe of `vkparallax serve`; figures in docs/serve.md).

Starts the server in this process (127.0.0.1, a free port) with the given `serve` flags and
connects two WebSocket clients (aiohttp, nothing else on the machine):

- **B** presses a key (DOWN and UP in turn: the height scale, the variant stays) every
  --gap seconds and times send -> the first frame showing it;
- **A**, in the second phase, asks for the next of 32 variants (sphere, cube, cylinder and
  torus x relief, secant, cone and exact x lab and pbr, soft shadows) as soon as each frame
  or refusal comes back: every one is a new pipeline, a compile on the render thread.

It prints B's latency alone and beside A (median, 90th percentile, max), how many of A's
variants were rendered, and the render thread's own record of the jobs where the server
keeps one (`RenderLoop.trace`: A's cold jobs and their ms). Example (docs/serve.md):

    MESA_SHADER_CACHE_DISABLE=true LP_NUM_THREADS=1 \\
    VK_DRIVER_FILES=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json \\
        .venv/bin/python -m tools.figures.serve_fairness --presses 20 --size 320x240

(MESA_SHADER_CACHE_DISABLE: every compile is a cold one, run after run.)"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import sys
import time
from pathlib import Path

import aiohttp

from vkparallax.cli import build_parser
from vkparallax.cli.serve import catalog_from_args, options_from_args
from vkparallax.serve import BackgroundServer
from vkparallax.serve.protocol import unpack_frame

VARIANTS = [
    {"shape": shape, "method": method, "shading": shading, "shadows": "soft"}
    for shape in ("sphere", "cube", "cylinder", "torus")
    for method in ("relief", "secant", "cone", "exact")
    for shading in ("lab", "pbr")
]


class Page:
    """One WebSocket client: `send` a message, `wait` for the frame or error answering it."""

    def __init__(self, url: str) -> None:
        base, _, query = url.partition("?")
        self.url = base.replace("http://", "ws://") + "ws" + (f"?{query}" if query else "")
        self.seq = 0

    async def __aenter__(self) -> Page:
        self.http = aiohttp.ClientSession()
        self.ws = await self.http.ws_connect(self.url)
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.ws.close()
        await self.http.close()

    async def send(self, **msg: object) -> int:
        self.seq += 1
        await self.ws.send_str(json.dumps({**msg, "seq": self.seq}))
        return self.seq

    async def wait(self, seq: int | None, timeout: float = 600) -> str:
        """'frame' (a frame showing input >= seq) or 'error' (an error for seq)."""
        while True:
            m = await self.ws.receive(timeout=timeout)
            if m.type == aiohttp.WSMsgType.BINARY:
                head, _ = unpack_frame(m.data)
                if head["kind"] == "frame" and (seq is None or (head["input"] or 0) >= seq):
                    return "frame"
            elif m.type == aiohttp.WSMsgType.TEXT:
                d = json.loads(m.data)
                if d.get("type") == "error" and d.get("seq") == seq:
                    return "error"
            else:
                raise ConnectionError(f"closed: {m.type}")


async def _presses(b: Page, n: int, gap: float) -> list[float]:
    out = []
    for k in range(n):
        t0 = time.perf_counter()
        seq = await b.send(type="key", key="UP" if k % 2 else "DOWN")
        await b.wait(seq)
        out.append(time.perf_counter() - t0)
        await asyncio.sleep(gap)
    return out


async def _cycle(a: Page, stop: asyncio.Event, done: list[str]) -> None:
    for v in VARIANTS:
        if stop.is_set():
            return
        seq = await a.send(type="set", fields=v)
        done.append(await a.wait(seq))


async def scenario(url: str, presses: int, gap: float) -> dict:
    async with Page(url) as b:
        await b.wait(None)
        alone = await _presses(b, presses, gap)
        async with Page(url) as a:
            await a.wait(None)
            stop, done = asyncio.Event(), []
            cycling = asyncio.ensure_future(_cycle(a, stop, done))
            t0 = time.perf_counter()
            beside = await _presses(b, presses, gap)
            span = time.perf_counter() - t0
            stop.set()
            await cycling
    return {"alone": alone, "beside": beside, "span_s": span, "a": done}


def _stats(v: list[float]) -> str:
    s = sorted(x * 1e3 for x in v)
    p90 = s[min(len(s) - 1, round(0.9 * (len(s) - 1)))]
    return f"median {statistics.median(s):7.0f}  p90 {p90:7.0f}  max {s[-1]:7.0f} ms  (n={len(s)})"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--presses", type=int, default=20, help="B's key presses per phase")
    p.add_argument("--gap", type=float, default=0.3, help="seconds between B's presses")
    p.add_argument("--json", type=Path, default=None, help="also write the raw figures here")
    a, flags = p.parse_known_args(argv)
    args = build_parser().parse_args(["serve", "--port", "0", "--max-clients", "2", *flags])
    options, catalog = options_from_args(args), catalog_from_args(args)
    with BackgroundServer(options, catalog) as bg:
        r = asyncio.run(scenario(bg.url, a.presses, a.gap))
        loop = bg.server.renderloop
        trace = list(getattr(loop, "trace", []))
        r["device"] = loop.device_name
        r["held"] = getattr(loop, "held", None)
    print(f"vkparallax serve fairness, {r['device']}, flags {' '.join(flags) or '(none)'}")
    print(f"B key -> frame, alone:          {_stats(r['alone'])}")
    print(f"B key -> frame, beside A:       {_stats(r['beside'])}")
    n_ok = r["a"].count("frame")
    print(
        f"A in {r['span_s']:.1f} s: {len(r['a'])} variants asked, {n_ok} rendered, "
        f"{len(r['a']) - n_ok} refused"
    )
    if trace:
        sessions = {t.key[0] for t in trace if t.cold}
        for sid in sorted(sessions):
            cold = [(t.ended - t.started) * 1e3 for t in trace if t.key[0] == sid and t.cold]
            busy = sum(t.ended - t.started for t in trace if t.key[0] == sid)
            print(
                f"  session {sid}: {len(cold)} cold jobs, median {statistics.median(cold):.0f} "
                f"ms, max {max(cold):.0f} ms; {busy:.1f} s of render thread in all"
            )
        print(f"  cold jobs held back by the compile allowance: {r['held']} time(s)")
    if a.json is not None:
        a.json.write_text(json.dumps(r, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
