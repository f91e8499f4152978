"""Helpers for the `vkparallax serve` tests: a server built from `serve` flags exactly as the
command line builds it, and a small WebSocket client speaking its protocol."""

from __future__ import annotations

import asyncio
import io
import json
import time

import aiohttp
import numpy as np
from PIL import Image

from vkparallax.cli import build_parser
from vkparallax.cli.serve import catalog_from_args, options_from_args
from vkparallax.serve.protocol import unpack_frame


def parts(*flags: str):
    """(ServeOptions, Catalog) of `vkparallax serve --port 0 FLAGS...`."""
    args = build_parser().parse_args(["serve", "--port", "0", *flags])
    return options_from_args(args), catalog_from_args(args)


def pixels(data: bytes) -> np.ndarray:
    """Image bytes -> (H, W, 4) uint8."""
    return np.asarray(Image.open(io.BytesIO(data)).convert("RGBA"))


def ws_url(url: str) -> str:
    """The WebSocket URL of a page URL (token kept)."""
    base, _, query = url.partition("?")
    return base.replace("http://", "ws://") + "ws" + (f"?{query}" if query else "")


class Client:
    """One WebSocket client; use `async with Client(url) as c`."""

    def __init__(self, url: str, **ws_kwargs) -> None:
        self.url, self.ws_kwargs = url, ws_kwargs
        self.seq = 0
        self.errors: list[dict] = []
        self.frames: list[dict] = []
        self.hello: dict | None = None

    async def __aenter__(self) -> Client:
        self.http = aiohttp.ClientSession()
        try:
            self.ws = await self.http.ws_connect(ws_url(self.url), **self.ws_kwargs)
        except BaseException:
            await self.http.close()
            raise
        return self

    async def __aexit__(self, *exc) -> None:
        await self.ws.close()
        await self.http.close()

    async def send(self, **msg) -> int:
        self.seq += 1
        msg.setdefault("seq", self.seq)
        await self.ws.send_str(json.dumps(msg))
        return msg["seq"]

    async def send_raw(self, text: str | bytes) -> None:
        if isinstance(text, bytes):
            await self.ws.send_bytes(text)
        else:
            await self.ws.send_str(text)

    async def recv(self, timeout: float = 60):
        """('text', dict) or ('frame'|'download', header, payload) or ('closed', code)."""
        m = await self.ws.receive(timeout=timeout)
        if m.type == aiohttp.WSMsgType.TEXT:
            d = json.loads(m.data)
            if d.get("type") == "error":
                self.errors.append(d)
            if d.get("type") == "hello":
                self.hello = d
            return ("text", d)
        if m.type == aiohttp.WSMsgType.BINARY:
            header, payload = unpack_frame(m.data)
            if header["kind"] == "frame":
                self.frames.append(header)
            return (header["kind"], header, payload)
        return ("closed", self.ws.close_code)

    async def until(self, pred, timeout: float = 60):
        """Receive until pred(item) is true; returns that item."""
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no matching message in time")
            item = await self.recv(left)
            if pred(item):
                return item
            if item[0] == "closed":
                raise ConnectionError(f"closed ({item[1]}) while waiting")

    async def settled(self, seq: int | None = None, timeout: float = 60):
        """The next settled (PNG) frame showing input `seq` (or any, if None)."""
        return await self.until(
            lambda it: (
                it[0] == "frame"
                and it[1]["settled"]
                and (seq is None or (it[1]["input"] or 0) >= seq)
            ),
            timeout,
        )


def run(coro, timeout: float = 120):
    """Run a test scenario on a fresh event loop of this thread."""
    return asyncio.run(asyncio.wait_for(coro, timeout))
