"""`vkparallax serve` against a greedy or broken client: a frame over the budget is an error
to that client (it used to hold the render thread for half a minute), clients take turns
session by session, half-open HTTP connections are closed after --idle-timeout, a malformed
request is one line on stderr (it was a traceback), a bad --host is blamed as such (it blamed
the port), and the Origin check compares the scheme too."""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import aiohttp
import pytest
from serveclient import Client, parts, run, ws_url
from synthetic import raised_block

from vkparallax.scene import Scene
from vkparallax.serve import BackgroundServer
from vkparallax.serve.costs import FRAME_BUDGET_MS, CostModel
from vkparallax.serve.protocol import frame_cost
from vkparallax.serve.renderloop import Job, RenderLoop

GREEDY = {
    "width": 2048,
    "height": 2048,
    "min_samples": 4096,
    "max_samples": 4096,
    "shadows": "soft",
    "method": "steep",
}
ROOT = Path(__file__).resolve().parents[1]


def _cli(*flags: str) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "vkparallax", "serve", *flags],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
    )


def test_the_sample_pixel_cap_counts_pixels_samples_and_shadows():
    s = Scene(width=100, height=50, max_samples=32, refine_steps=5)
    assert frame_cost([s]) == 100 * 50 * 37
    assert frame_cost([s.replace(shadows="soft")]) == 2 * 100 * 50 * 37
    assert frame_cost([s.replace(step_size=1 / 64)]) == 100 * 50 * 69
    # before anything is measured, the time budget refuses the greedy frame by far
    assert CostModel().predict([Scene(**GREEDY)]).seconds * 1e3 > 20 * FRAME_BUDGET_MS
    assert CostModel().predict([Scene(width=2048, height=2048)]).seconds * 1e3 < FRAME_BUDGET_MS


def test_a_frame_over_the_budget_is_an_error_and_others_are_not_delayed():
    options, catalog = parts("--size", "96x72", "--max-clients", "2")
    with BackgroundServer(options, catalog) as bg:

        async def scenario():
            async with Client(bg.url) as greedy, Client(bg.url) as other:
                await greedy.settled()
                await other.settled()
                assert greedy.hello["limits"]["frame_budget_ms"] == FRAME_BUDGET_MS
                assert greedy.hello["limits"]["frame_budget"] is None
                seq = await greedy.send(type="set", fields=GREEDY)
                item = await greedy.until(lambda it: it[0] != "frame", timeout=20)
                assert item[0] == "text" and item[1]["type"] == "error", item
                assert item[1]["seq"] == seq and "budget" in item[1]["message"]
                t0 = time.monotonic()
                k = await other.send(type="key", key="1")
                await other.until(lambda it: it[0] == "frame" and it[1]["input"] == k, 20)
                waited = time.monotonic() - t0
                # the scene is as it was, and a valid message afterwards works
                k = await greedy.send(type="set", fields={"mode": 2})
                got = await greedy.until(lambda it: it[0] == "frame" and it[1]["input"] == k)
                scene = got[1]["state"]["scene"]
                assert scene["mode"] == 2 and scene["width"] == 96 and scene["max_samples"] < 4096
                return waited

        assert run(scenario()) < 10
        assert bg.server.renderloop.waiting() == 0


def test_clients_take_turns_by_session():
    """Session A's frame blocks the render thread while A queues a download and B a frame:
    B's frame comes next, not A's second job."""
    loop = RenderLoop()
    loop.start()
    try:
        release, order = threading.Event(), []
        m = raised_block(16, 4, 12)

        def material(tag: str, wait: bool = False):
            def make():
                order.append(tag)
                if wait:
                    release.wait(30)
                return m

            return make

        scenes = (Scene(width=24, height=18),)
        first = loop.submit(("A", "frame"), Job(scenes, material("A-frame", wait=True)))
        deadline = time.monotonic() + 30
        while not order and time.monotonic() < deadline:
            time.sleep(0.01)
        later = [
            loop.submit(("A", "download"), Job(scenes, material("A-download"))),
            loop.submit(("B", "frame"), Job(scenes, material("B-frame"))),
            loop.submit(("C", "frame"), Job(scenes, material("C-frame"))),
        ]
        release.set()
        for f in (first, *later):
            f.result(60)
        assert order == ["A-frame", "B-frame", "C-frame", "A-download"], order
    finally:
        loop.close()


def test_half_open_connections_are_closed_after_the_idle_timeout():
    options, catalog = parts("--size", "32x24", "--idle-timeout", "0.5")
    with BackgroundServer(options, catalog) as bg:
        port = bg.server.port
        socks = []
        for k in range(20):
            s = socket.create_connection(("127.0.0.1", port), timeout=10)
            partial = [b"", b"GET / HTTP/1.1\r\n", b"GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nX-"]
            s.sendall(partial[k % 3])
            socks.append(s)
        t0 = time.monotonic()
        for s in socks:
            s.settimeout(max(0.1, 8 - (time.monotonic() - t0)))
            try:
                assert s.recv(4096) == b""  # closed by the server, nothing sent
            except TimeoutError:
                pytest.fail("a half-open connection was still open 8 s after a 0.5 s timeout")
            finally:
                s.close()
        assert time.monotonic() - t0 < 8
        # whole requests are still served, and a WebSocket idle for longer stays open
        with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
            s.sendall(f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode())
            assert s.recv(64).startswith(b"HTTP/1.1 200")

        async def idle_page():
            async with Client(bg.url) as c:
                await c.settled()
                await asyncio.sleep(2.0)
                k = await c.send(type="key", key="2")
                await c.until(lambda it: it[0] == "frame" and it[1]["input"] == k, 20)

        run(idle_page())


def test_a_malformed_request_is_one_line_on_stderr_and_rate_limited():
    p = _cli("--port", "0", "--size", "32x24")
    try:
        line = p.stdout.readline()
        port = int(line.rsplit(":", 1)[1].strip(" /\n"))
        for k in range(30):
            with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
                bad = f"GET / HTTP/1.1\r\nHost: localhost\r\nContent-Length: x{k}\r\n\r\n"
                s.sendall(bad.encode())
                assert s.recv(64).startswith(b"HTTP/1.")
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    assert p.returncode == 143, err
    assert "Traceback" not in err and "File " not in err, err
    bad = [ln for ln in err.splitlines() if "Content-Length" in ln]
    assert 1 <= len(bad) <= 5, err  # at most the burst in one window
    assert all(ln.startswith("vkparallax serve: ") for ln in err.splitlines()), err


@pytest.mark.parametrize("host", ["999.1.1.1", "no-such-host.invalid"])
def test_a_bad_host_is_blamed_on_the_host(host):
    p = _cli("--port", "0", "--size", "32x24", "--host", host)
    out, err = p.communicate(timeout=60)
    lines = err.strip().splitlines()
    assert p.returncode == 2, err
    assert len(lines) == 1 and f"--host {host!r}" in lines[0] and "--port" not in lines[0], err


def test_a_starting_scene_over_the_budget_is_refused():
    p = _cli("--port", "0", "--size", "2048x2048", "--max-samples", "4096", "--min-samples", "8")
    out, err = p.communicate(timeout=60)
    lines = err.strip().splitlines()
    assert p.returncode == 2 and len(lines) == 1 and "budget" in lines[0], err


def test_the_origin_check_compares_the_scheme():
    options, catalog = parts("--size", "32x24")
    with BackgroundServer(options, catalog) as bg:
        port = bg.server.port

        async def ws(origin: str) -> int:
            async with aiohttp.ClientSession() as s:
                try:
                    async with s.ws_connect(ws_url(bg.url), headers={"Origin": origin}) as w:
                        m = await w.receive(timeout=30)
                        return 101 if json.loads(m.data)["type"] == "hello" else -1
                except aiohttp.WSServerHandshakeError as e:
                    return e.status

        assert run(ws(f"http://127.0.0.1:{port}")) == 101
        assert run(ws(f"https://127.0.0.1:{port}")) == 403
        assert run(ws(f"http://127.0.0.1:{port + 1}")) == 403
        assert run(ws("http://127.0.0.1")) == 403
