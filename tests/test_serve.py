"""`vkparallax serve` without a browser: the server in this process (so the validation
fixture sees its Vulkan messages) on 127.0.0.1, driven over its WebSocket by aiohttp.

Message fuzzing, latest-wins under a client that does not read, a client vanishing
mid-frame, --max-clients, the token and Host/Origin rules, flat memory over 1,000 scene
changes, and the printed command line reproducing the frame exactly."""

from __future__ import annotations

import asyncio
import base64
import io
import json
import os
import random
import shlex
import socket
import time
import urllib.error
import urllib.request

import aiohttp
import numpy as np
import pytest
from PIL import Image
from serveclient import Client, parts, pixels, run, ws_url

from vkparallax.cli import main
from vkparallax.serve import BackgroundServer
from vkparallax.serve.protocol import MAX_MESSAGE_BYTES

SIZE = "160x120"


@pytest.fixture(scope="module")
def server():
    options, catalog = parts("--size", SIZE, "--max-clients", "3")
    with BackgroundServer(options, catalog) as bg:
        yield bg


def _sessions(bg) -> int:
    return bg.call(lambda: len(bg.server.sessions))


def _wait_sessions(bg, n: int, timeout: float = 10) -> None:
    deadline = time.monotonic() + timeout
    while _sessions(bg) != n:
        assert time.monotonic() < deadline, f"sessions: {_sessions(bg)}, expected {n}"
        time.sleep(0.02)


def _render(cmd: str, tmp_path, name: str = "cli.png") -> bytes:
    """Run a printed `vkparallax render ... -o out.png` with -o into tmp_path; its bytes."""
    words = shlex.split(cmd)
    assert words[:2] == ["vkparallax", "render"] and words[-2] == "-o"
    out = tmp_path / name
    assert main([*words[1:-1], str(out)]) == 0
    return out.read_bytes()


# -- fuzzing ---------------------------------------------------------------------------------
def _bad_messages(rng: random.Random, n: int) -> list[str | bytes]:
    """n client messages each of which must be refused (one error reply each)."""
    big = 10**400
    objects = [
        {},
        {"type": None},
        {"type": 5},
        {"type": "quit"},
        {"type": "key"},
        {"type": "key", "key": "ESCAPE"},
        {"type": "key", "key": "9"},  # (not A: it shows the render passes)
        {"type": "key", "key": 1},
        {"type": "key", "key": "1", "shift": "yes"},
        {"type": "key", "key": "1", "ctrl": True},
        {"type": "key", "key": "1", "seq": -1},
        {"type": "key", "key": "1", "seq": True},
        {"type": "button", "button": "middle", "pressed": True, "x": 0, "y": 0},
        {"type": "button", "button": "left", "pressed": 1, "x": 0, "y": 0},
        {"type": "button", "button": "left", "pressed": True, "x": 1e300, "y": 0},
        {"type": "cursor", "x": "1", "y": 2},
        {"type": "cursor", "x": 1},
        {"type": "scroll", "dy": 1e9},
        {"type": "scroll", "dy": big},
        {"type": "set"},
        {"type": "set", "fields": []},
        {"type": "set", "fields": {}},
        {"type": "set", "fields": {"nope": 1}},
        {"type": "set", "fields": {"mode": 7}},
        {"type": "set", "fields": {"mode": 1.5}},
        {"type": "set", "fields": {"mode": True}},
        {"type": "set", "fields": {"fov": 0}},
        {"type": "set", "fields": {"fov": 180}},
        {"type": "set", "fields": {"width": 0}},
        {"type": "set", "fields": {"width": 20000}},
        {"type": "set", "fields": {"width": 4096, "height": 4096}},
        {"type": "set", "fields": {"width": big}},
        {"type": "set", "fields": {"tiling": -1}},
        {"type": "set", "fields": {"step_size": 0}},
        {"type": "set", "fields": {"height_scale": 11}},
        {"type": "set", "fields": {"min_samples": 100, "max_samples": 10}},
        {"type": "set", "fields": {"eye": [0, 0, 0], "target": [0, 0, 0]}},
        {"type": "set", "fields": {"light": [0, 0, 0]}},
        {"type": "set", "fields": {"eye": [0, 1]}},
        {"type": "set", "fields": {"eye": "0,1,2"}},
        {"type": "set", "fields": {"background": [2, 0, 0]}},
        {"type": "set", "fields": {"method": "raytrace"}},
        {"type": "set", "fields": {"specular": 1}},
        {"type": "material", "name": "/etc/passwd"},
        {"type": "material", "name": "../bricks"},
        {"type": "material", "name": ""},
        {"type": "material", "name": ["bricks"]},
        {"type": "grid", "on": "yes"},
        {"type": "grid"},
        {"type": "reset", "all": True},
        {"type": "download", "path": "/tmp/x.png"},
        {"type": "download", "passes": "albedos"},
        {"type": "download", "passes": ["all"]},
        {"type": "pass", "name": "albedos"},
        {"type": "pass", "name": 1},
        {"type": "pass"},
    ]
    texts = [
        "",
        "garbage",
        "{",
        "[]",
        "null",
        "42",
        '"key"',
        '{"type": "set", "fields": {"fov": NaN}}',
        '{"type": "set", "fields": {"fov": Infinity}}',
        '{"type": "cursor", "x": -Infinity, "y": 0}',
        '{"type": "set", "fields": {"fov": 1e999}}',
        '{"type": "key", "key": "1"',
        "[" * 3000 + "]" * 3000,
        '{"type": "key", "key": "' + "x" * (MAX_MESSAGE_BYTES + 10) + '"}',
        " " * (MAX_MESSAGE_BYTES + 1),
    ]
    out: list[str | bytes] = []
    for _ in range(n):
        r = rng.random()
        if r < 0.45:
            out.append(json.dumps(rng.choice(objects)))
        elif r < 0.6:
            out.append(rng.choice(texts))
        elif r < 0.7:
            out.append(rng.randbytes(rng.randrange(1, 64)))  # binary: refused
        elif r < 0.85:  # random printable junk
            out.append("".join(chr(rng.randrange(32, 127)) for _ in range(rng.randrange(1, 80))))
        else:  # a valid message type with one random unknown field
            m = dict(rng.choice([{"type": "reset"}, {"type": "key", "key": "1"}]))
            m["f" + base64.b32encode(rng.randbytes(5)).decode()] = rng.random()
            out.append(json.dumps(m))
    return out


def test_fuzz_1000_bad_messages_change_nothing_and_the_server_stays_up(server):
    async def scenario():
        async with Client(server.url) as c:
            await c.settled()
            start = c.frames[-1]["state"]
            bad = _bad_messages(random.Random(14), 1000)
            for m in bad:
                await c.send_raw(m)
            seq = await c.send(type="key", key="1")  # valid: mode 1
            item = await c.settled(seq)
            state = item[1]["state"]
            assert len(c.errors) == len(bad), c.errors[-3:]
            assert all(isinstance(e["message"], str) and e["message"] for e in c.errors)
            assert not [e for e in c.errors if "internal error" in e["message"]]
            # nothing the bad messages said took effect: only the valid key did
            assert state["scene"] == {**start["scene"], "mode": 1}
            assert state["material"] == start["material"] and state["grid"] is False
            assert not any(f["input"] not in (None, seq) for f in c.frames)
            # and later valid messages of every kind work
            seq = await c.send(type="set", fields={"height_scale": 0.02, "width": 128})
            item = await c.settled(seq)
            s = item[1]["state"]["scene"]
            assert (s["height_scale"], s["width"]) == (0.02, 128) and item[1]["width"] == 128
            seq = await c.send(type="material", name="cobbles")
            assert (await c.settled(seq))[1]["state"]["material"] == "cobbles"

    run(scenario())
    _wait_sessions(server, 0)


def test_errors_name_the_problem(server):
    async def scenario():
        async with Client(server.url) as c:
            await c.settled()
            cases = {
                '{"type": "set", "fields": {"fov": 200}}': "fov",
                '{"type": "set", "fields": {"width": 4096, "height": 4096}}': "pixels",
                '{"type": "material", "name": "/etc/passwd"}': "unknown material",
                '{"type": "key", "key": "1", "ctrl": true}': "unknown field 'ctrl'",
                '{"type": "set", "fields": {"nope": 1}}': "unknown scene field 'nope'",
                '{"type": "set", "fields": {"fov": NaN}}': "NaN",
            }
            for text, expected in cases.items():
                await c.send_raw(text)
                kind, msg = await c.until(lambda it: it[0] == "text")
                assert msg["type"] == "error" and expected in msg["message"], (text, msg)

    run(scenario())


# -- latest wins, clients that vanish, --max-clients -------------------------------------------
def test_a_client_that_does_not_read_gets_the_latest_scene_not_a_queue(server):
    async def scenario():
        async with Client(server.url) as c:
            await c.settled()
            n = 300
            for k in range(n):  # a drag's worth of changes, not reading anything
                await c.send(type="set", fields={"height_scale": round(0.001 * (k + 1), 3)})
            await asyncio.sleep(1.0)
            item = await c.settled(c.seq)
            assert item[1]["state"]["scene"]["height_scale"] == 0.3
            frames = len(c.frames)
        rendered = server.server.renderloop.rendered
        return n, frames, rendered

    before = server.server.renderloop.rendered
    n, frames, rendered = run(scenario())
    assert frames < n / 3, f"{frames} frames for {n} changes: intermediate scenes were queued"
    assert rendered - before < n / 3
    assert server.server.renderloop.waiting() == 0


def _raw_ws(port: int, message: bytes) -> socket.socket:
    """A WebSocket handshake by hand, one masked text frame, and the socket (to drop)."""
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    key = base64.b64encode(os.urandom(16)).decode()
    s.sendall(
        (
            f"GET /ws HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
            f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n"
        ).encode()
    )
    head = b""
    while b"\r\n\r\n" not in head:
        head += s.recv(4096)
    assert head.startswith(b"HTTP/1.1 101"), head[:80]
    mask = os.urandom(4)
    masked = bytes(b ^ mask[i % 4] for i, b in enumerate(message))
    assert len(message) < 126
    s.sendall(bytes([0x81, 0x80 | len(message)]) + mask + masked)
    return s


def test_a_client_vanishing_mid_frame_frees_its_session(server):
    port = server.server.port
    for _ in range(3):  # drop the TCP connection while its frames render
        s = _raw_ws(port, b'{"type": "set", "fields": {"mode": 1, "width": 320, "height": 240}}')
        time.sleep(0.01)
        s.close()

    async def close_mid_frame():
        async with Client(server.url) as c:
            await c.recv()  # hello; frame 1 is rendering now
            await c.send(type="key", key="2")

    run(close_mid_frame())
    _wait_sessions(server, 0)
    assert server.server.renderloop.waiting() == 0

    async def still_serving():
        async with Client(server.url) as c:
            seq = await c.send(type="key", key="1")
            return await c.settled(seq)

    assert run(still_serving())[1]["state"]["scene"]["mode"] == 1


def test_max_clients_turns_the_next_one_away_with_a_message(server):
    _wait_sessions(server, 0)

    async def scenario():
        async with Client(server.url) as a, Client(server.url) as b, Client(server.url) as c:
            for x in (a, b, c):
                await x.settled()
            async with Client(server.url) as d:
                kind, msg = await d.recv()
                assert kind == "text" and msg["type"] == "error" and msg.get("fatal")
                assert "--max-clients 3" in msg["message"]
                assert (await d.recv())[0] == "closed"
                assert d.ws.close_code == 1013
        async with Client(server.url) as e:  # a place is free again
            await e.settled()

    run(scenario())
    _wait_sessions(server, 0)


def test_memory_stays_flat_over_1000_scene_changes(server):
    """1,000 changes of scene, size, material and grid from one client, reading frames as they
    come: the process's resident memory after them is within a few MB of what it was after a
    warm-up of the same changes (every size and material already seen)."""

    from vkparallax.soak import rss_mb

    sizes = [(160, 120), (200, 150), (96, 64)]
    materials = ["bricks", "cobbles", "shapes", "noise"]

    def change(k: int) -> dict:
        if k % 97 == 0:
            return {"type": "material", "name": materials[(k // 97) % 4]}
        if k % 89 == 0:
            return {"type": "grid", "on": (k // 89) % 2 == 1}
        w, h = sizes[k % 3] if k % 7 == 0 else (None, None)
        fields = {"height_scale": round(0.01 + 0.0001 * (k % 500), 4), "mode": k % 4}
        if w:
            fields.update(width=w, height=h)
        return {"type": "set", "fields": fields}

    async def changes(c: Client, ks: range) -> int:
        rendered = server.server.renderloop.rendered
        for k in ks:
            seq = await c.send(**change(k))
            if k % 2 == 0:  # every other change is rendered; the others are coalesced
                await c.until(lambda it, s=seq: it[0] == "frame" and (it[1]["input"] or 0) >= s)
        await c.settled(c.seq)
        return server.server.renderloop.rendered - rendered

    async def scenario():
        async with Client(server.url) as c:
            await c.settled()
            await changes(c, range(1, 401))  # warm-up: every size, material, grid, variant
            before = rss_mb()
            rendered = await changes(c, range(401, 1401))
            after = rss_mb()
            return before, after, len(c.errors), rendered

    before, after, errors, rendered = run(scenario(), timeout=300)
    assert errors == 0 and rendered >= 500
    assert after - before < 16, f"RSS grew {after - before:.1f} MB over 1,000 changes"
    assert server.server.renderloop.waiting() == 0


# -- access -----------------------------------------------------------------------------------
def _get(url: str, headers: dict | None = None) -> int:
    try:
        with urllib.request.urlopen(urllib.request.Request(url, headers=headers or {})) as r:
            return r.status
    except urllib.error.HTTPError as e:
        return e.code


def test_page_files_and_no_listing(server):
    base = server.url
    assert _get(base) == 200
    assert _get(base + "static/app.js") == 200 and _get(base + "static/app.css") == 200
    for path in (
        "static/",
        "static/index.html",
        "static/../app.py",
        "static/%2e%2e/app.py",
        "app.py",
        "vkparallax/",
        "ws/..",
    ):
        assert _get(base + path) in (404, 400), path
    # not a loopback Host (DNS rebinding): refused without a token
    assert _get(base, {"Host": "evil.example"}) == 403


def test_token_is_required_on_page_and_websocket():
    options, catalog = parts("--size", "64x48", "--token", "s3cret-token")
    with BackgroundServer(options, catalog) as bg:
        url = bg.url
        assert url.endswith("/?token=s3cret-token")
        base = url.split("?")[0]
        assert _get(base) == 403
        assert _get(base + "?token=wrong") == 403
        assert _get(url) == 200
        assert _get(url, {"Host": "my-laptop.example:8000"}) == 200  # the token is the key

        async def ws(u: str, headers: dict | None = None) -> int:
            async with aiohttp.ClientSession() as s:
                try:
                    async with s.ws_connect(u, headers=headers) as w:
                        m = await w.receive(timeout=30)
                        return 101 if json.loads(m.data)["type"] == "hello" else -1
                except aiohttp.WSServerHandshakeError as e:
                    return e.status

        assert run(ws(ws_url(base))) == 403
        assert run(ws(ws_url(base + "?token=wrong"))) == 403
        assert run(ws(ws_url(url))) == 101
        # another site's page may not open the WebSocket (cross-site WebSocket hijacking)
        assert run(ws(ws_url(url), {"Origin": "http://evil.example"})) == 403
        port = bg.server.port
        assert run(ws(ws_url(url), {"Origin": f"http://127.0.0.1:{port}"})) == 101


def test_binding_rules():
    from vkparallax.serve.access import is_loopback, page_url, plan

    for host in ("127.0.0.1", "localhost", "::1", "[::1]", "127.0.0.2"):
        assert is_loopback(host), host
        access, warning = plan(host, None)
        assert access.token is None and warning is None and not access.public
    for host in ("0.0.0.0", "", "::", "192.168.1.5", "myhost"):
        assert not is_loopback(host), host
        access, warning = plan(host, None)
        assert access.public and warning and "reachable from other machines" in warning
        assert access.token and len(access.token) >= 16
        assert plan(host, None)[0].token != access.token  # random each time
    assert plan("0.0.0.0", "given-token")[0].token == "given-token"
    assert plan("127.0.0.1", "given-token")[0].token == "given-token"  # asked for: required
    assert page_url("127.0.0.1", 8000, None) == "http://127.0.0.1:8000/"
    assert page_url("::1", 8000, "t0ken123") == "http://[::1]:8000/?token=t0ken123"
    assert page_url("0.0.0.0", 80, "x" * 8) == f"http://{socket.gethostname()}:80/?token=xxxxxxxx"


# -- the command line of a frame -----------------------------------------------------------------
def test_the_printed_command_writes_exactly_the_frame_shown(server, tmp_path):
    """Keys, drags, scroll, pickers: the settled frame's PNG, the download and the printed
    `vkparallax render` command's output are the same pixels (download: the same bytes)."""

    async def scenario():
        async with Client(server.url) as c:
            await c.settled()
            steps = [
                dict(type="key", key="LEFT"),
                dict(type="key", key="UP", shift=True),
                dict(type="button", button="left", pressed=True, x=50, y=50),
                dict(type="cursor", x=71, y=38),
                dict(type="button", button="left", pressed=False, x=71, y=38),
                dict(type="button", button="right", pressed=True, x=10, y=10),
                dict(type="cursor", x=-13, y=30),
                dict(type="button", button="right", pressed=False, x=-13, y=30),
                dict(type="scroll", dy=2),
                dict(type="key", key="W"),
                dict(type="key", key="S"),
                dict(type="set", fields={"method": "relief", "width": 150}),
            ]
            for m in steps:
                await c.send(**m)
            seq = c.seq
            frame = await c.settled(seq)
            await c.send(type="download")
            download = await c.until(lambda it: it[0] == "download")
            seq = await c.send(type="key", key="G")
            grid = await c.settled(seq)
            return frame, download, grid

    frame, download, grid = run(scenario())
    header, png = frame[1], frame[2]
    cmd = header["state"]["command"]
    assert "--material cobbles" in cmd and "--no-specular" in cmd and "--method relief" in cmd
    cli = _render(cmd, tmp_path)
    assert download[2] == cli  # byte for byte what render writes
    assert np.array_equal(pixels(png), pixels(cli))
    g = grid[1]["state"]["command"]
    assert "--grid" in g and "--size 75x60" in g
    assert np.array_equal(pixels(grid[2]), pixels(_render(g, tmp_path, "grid.png")))


def test_a_height_map_alone_derives_its_normals_at_the_shown_height_scale(tmp_path):
    """`--height h.png`: render derives the normal map at its --height-scale, so the served
    frame must too after Up/Down; the command says the height scale it was drawn with."""
    from PIL import Image

    yy, xx = np.mgrid[0:64, 0:64]
    h = (127 + 120 * np.sin(xx / 5.0) * np.cos(yy / 7.0)).astype(np.uint8)
    path = tmp_path / "h.png"
    Image.fromarray(h).save(path)
    options, catalog = parts("--size", "96x72", "--height", str(path))
    with BackgroundServer(options, catalog) as bg:

        async def scenario():
            async with Client(bg.url) as c:
                first = await c.settled()
                for _ in range(5):
                    await c.send(type="key", key="UP")
                return first, await c.settled(c.seq)

        first, moved = run(scenario())
    for n, item in enumerate((first, moved)):
        cmd = item[1]["state"]["command"]
        assert f"--height {path}" in cmd and "--height-scale" in cmd
        assert np.array_equal(pixels(item[2]), pixels(_render(cmd, tmp_path, f"{n}.png")))
    assert moved[1]["state"]["scene"]["height_scale"] == pytest.approx(0.1)


# -- the command -------------------------------------------------------------------------------
def _serve_cli(*flags: str):
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=str(root))
    return subprocess.Popen(
        [sys.executable, "-m", "vkparallax", "serve", *flags],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )


def test_cli_prints_the_url_serves_and_stops_on_sigterm():
    import signal

    p = _serve_cli("--port", "0", "--size", "64x48", "--token", "tok-12345678")
    try:
        line = p.stdout.readline()
        assert line.startswith("vkparallax serve: open http://127.0.0.1:"), line
        url = line.split("open ", 1)[1].strip()
        assert url.endswith("/?token=tok-12345678")
        assert _get(url) == 200 and _get(url.split("?")[0]) == 403
        p.send_signal(signal.SIGTERM)
        out, err = p.communicate(timeout=60)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()
    assert p.returncode == 143, err
    assert "stopped by SIGTERM" in err and "Traceback" not in err


@pytest.mark.parametrize(
    "flags, code, expected",
    [
        (["--size", "4096x4096"], 2, "pixels"),
        (["--token", "short"], 2, "--token"),
        (["--max-clients", "0"], 2, "--max-clients"),
        (["--port", "70000"], 2, "--port"),
        (["--material", "/nonexistent/material"], 2, "material"),
        (["--fov", "0"], 2, "fov"),
        (["--pass", "albedos"], 2, "--pass"),
        (["--pass", "normal", "--grid"], 2, "--grid"),
    ],
)
def test_cli_bad_flags_are_one_line(flags, code, expected):
    p = _serve_cli("--port", "0", *flags)
    out, err = p.communicate(timeout=60)
    assert p.returncode == code, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vkparallax: error:") and expected in lines[0]
    assert out == ""


def test_cli_port_in_use_is_one_line():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        p = _serve_cli("--port", str(port), "--size", "32x24")
        out, err = p.communicate(timeout=60)
    assert p.returncode == 1, err
    assert f"cannot listen on 127.0.0.1:{port}" in err and "--port" in err
    assert len(err.strip().splitlines()) == 1 and out == ""


# -- render passes: the pass control, ?pass=, downloads ------------------------------------------
def _render_pass_files(cmd: str, tmp_path, names) -> dict[str, bytes]:
    """Run a printed `vkparallax render ... --passes ... -o out.png` into tmp_path: the bytes
    of each pass PNG it writes beside its output."""
    words = shlex.split(cmd)
    assert words[:2] == ["vkparallax", "render"] and words[-2] == "-o"
    out = tmp_path / "passes.png"
    assert main([*words[1:-1], str(out)]) == 0
    return {n: (tmp_path / f"passes.{n}.png").read_bytes() for n in names}


def test_a_pass_shown_is_the_png_render_passes_writes(server, tmp_path):
    """The `pass` message shows a render pass through the same loop and encodings: the settled
    frame has the pixels of the pass PNG that the printed command (with --passes NAME)
    writes, its download is that file byte for byte, depth shows its 16-bit grey in 8 bits,
    `download passes` gives every pass file of the frame, and `image` shows the image again."""
    from vkparallax.passes import PASSES

    async def scenario():
        async with Client(server.url) as c:
            first = await c.settled()
            await c.send(type="key", key="LEFT")
            got = {}
            for name in ("albedo", "normal", "depth"):
                seq = await c.send(type="pass", name=name)
                got[name] = await c.settled(seq)
            await c.send(type="pass", name="albedo")
            await c.settled(c.seq)
            await c.send(type="download")
            one = await c.until(lambda it: it[0] == "download")
            await c.send(type="download", passes="all")
            every = [await c.until(lambda it: it[0] == "download") for _ in PASSES]
            seq = await c.send(type="key", key="A", shift=True)  # albedo -> image
            back = await c.settled(seq)
            seq = await c.send(type="pass", name="albedos")
            bad = await c.until(lambda it: it[0] == "text")
            return first, got, one, every, back, bad

    first, got, one, every, back, bad = run(scenario())
    for name, (_, header, png) in got.items():
        assert header["state"]["pass"] == name and f"pass {name}" in header["state"]["title"]
        cmd = header["state"]["command"]
        assert f"--passes {name}" in cmd, cmd
        want = pixels(_render_pass_files(cmd, tmp_path, [name])[name]) if name != "depth" else None
        if name == "depth":
            d16 = np.asarray(
                Image.open(io.BytesIO(_render_pass_files(cmd, tmp_path, [name])[name]))
            )
            grey = ((d16.astype(np.uint32) + 128) // 257).astype(np.uint8)
            assert np.array_equal(pixels(png)[..., 0], grey)
        else:
            assert np.array_equal(pixels(png), want), name
    cmd = got["albedo"][1]["state"]["command"]
    files = _render_pass_files(cmd.replace("--passes albedo", "--passes all"), tmp_path, PASSES)
    assert one[1]["filename"].endswith(".albedo.png") and one[2] == files["albedo"]
    assert [d[1]["pass"] for d in every] == list(PASSES)
    for d in every:
        assert d[2] == files[d[1]["pass"]], d[1]["pass"]
        assert d[1]["filename"].endswith(f".{d[1]['pass']}.png")
    assert back[1]["state"]["pass"] == "image" and "--passes" not in back[1]["state"]["command"]
    assert not np.array_equal(pixels(back[2]), pixels(got["albedo"][2]))
    assert bad[1]["type"] == "error" and "unknown pass 'albedos'" in bad[1]["message"]
    assert "occlusion" in bad[1]["message"]
    assert first[1]["state"]["pass"] == "image"


def test_the_url_pass_starts_a_page_on_it_and_a_bad_one_is_http_400(server, tmp_path):
    url = server.url

    async def scenario():
        async with Client(url + "?pass=normal") as c:
            return await c.settled()

    _, header, png = run(scenario())
    assert header["state"]["pass"] == "normal"
    files = _render_pass_files(header["state"]["command"], tmp_path, ["normal"])
    assert np.array_equal(pixels(png), pixels(files["normal"]))
    assert _get(url + "?pass=ao") == 200
    for target in (url, url + "ws"):
        try:
            urllib.request.urlopen(target + "?pass=albedos", timeout=30)
            raise AssertionError("no error")
        except urllib.error.HTTPError as e:
            body = e.read().decode()
            assert e.code == 400, (target, e.code)
            assert body.count("\n") == 1 and "pass=albedos" in body and "occlusion" in body


def test_a_pass_leaves_the_grid_and_passes_are_not_downloaded_from_it(server):
    async def scenario():
        async with Client(server.url) as c:
            await c.settled()
            seq = await c.send(type="grid", on=True)
            await c.settled(seq)
            await c.send(type="download", passes="normal,depth")
            err = await c.until(lambda it: it[0] == "text")
            seq = await c.send(type="pass", name="ao")
            shown = await c.settled(seq)
            seq = await c.send(type="key", key="G")
            grid = await c.settled(seq)
            return err, shown, grid

    err, shown, grid = run(scenario())
    assert err[1]["type"] == "error" and "one render's" in err[1]["message"]
    assert shown[1]["state"]["grid"] is False and shown[1]["state"]["pass"] == "ao"
    assert grid[1]["state"]["grid"] is True and grid[1]["state"]["pass"] == "image"


def test_image_frames_make_no_pass_buffer(monkeypatch):
    """A page showing the image renders as before (no frame target with a pass buffer);
    showing a pass makes one (the control)."""
    from vkparallax.render import targets

    made = []
    init = targets.Target.__init__

    def record(self, ctx, w, h, aux, radiance=False, passes=False):
        made.append(passes)
        init(self, ctx, w, h, aux, radiance, passes)

    monkeypatch.setattr(targets.Target, "__init__", record)
    options, catalog = parts("--size", "64x48")
    with BackgroundServer(options, catalog) as bg:

        async def scenario():
            async with Client(bg.url) as c:
                await c.settled()
                seq = await c.send(type="key", key="1")
                await c.settled(seq)
                assert made and not any(made)
                seq = await c.send(type="pass", name="occlusion")
                await c.settled(seq)
                assert any(made)

        run(scenario())


def test_serve_pass_sets_what_pages_start_with():
    options, catalog = parts("--size", "64x48", "--pass", "depth")
    with BackgroundServer(options, catalog) as bg:

        async def scenario(query: str):
            async with Client(bg.url + query) as c:
                return await c.settled()

        assert run(scenario(""))[1]["state"]["pass"] == "depth"
        assert run(scenario("?pass=image"))[1]["state"]["pass"] == "image"  # the URL wins
