"""The aiohttp application of `vkparallax serve`: one page, its two static files, one
WebSocket per client, nothing else (no directory listing: the static files are a fixed list
read from the package).

`Server` owns the render loop (one Renderer), the sessions (at most `max_clients`; the next
one gets an error saying so and is closed) and the listening socket."""

from __future__ import annotations

import asyncio
import errno
import json
import secrets
import socket
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from importlib import resources

from ..errors import UsageError, VkParallaxError
from ..extras import missing

try:
    from aiohttp import WSCloseCode, WSMsgType, web
except ModuleNotFoundError as e:
    raise missing(e, "aiohttp", "vkparallax serve") from None
from . import protocol
from .access import page_url, plan
from .catalog import Catalog
from .costs import FRAME_BUDGET_MS
from .encode import LIVE_FORMATS
from .httplog import http_logger
from .renderloop import RenderLoop
from .session import Session

STATIC = {
    "app.js": "text/javascript",
    "app.css": "text/css",
}
"""The files under /static/ (package data in vkparallax/serve/static/)."""
HEARTBEAT_S = 20.0
"""WebSocket ping period: a client that stopped answering is closed (and freed) after it."""
HEADERS = {
    "Cache-Control": "no-store",
    "X-Content-Type-Options": "nosniff",
    "Referrer-Policy": "no-referrer",
    "X-Frame-Options": "DENY",
}
PAGE_CSP = (
    "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' blob: data:; "
    "connect-src 'self'; base-uri 'none'; form-action 'none'; frame-ancestors 'none'"
)


@dataclass
class ServeOptions:
    """How the server runs (the scene comes from the Catalog): see `vkparallax serve -h`."""

    host: str = "127.0.0.1"
    port: int = 8000
    token: str | None = None
    max_clients: int = 4
    settle_s: float = 0.15
    live_format: str = "jpeg"
    size: tuple[int, int] = (800, 600)
    grid: bool = False
    device: str = "auto"
    validate: bool | None = None
    frame_budget_ms: float = FRAME_BUDGET_MS
    frame_budget: int | None = None  # sample-pixels (the old budget): a cap only if given
    idle_timeout_s: float = 10.0
    shown: str = "image"  # --pass: what a page shows at first (its URL's ?pass= wins)


def _listen_error(e: OSError, host: str, port: int) -> VkParallaxError:
    """Why the socket could not listen, blaming the flag at fault: a host that is no
    address (or not one of this machine's) is --host's, a port in use or not allowed --port's."""
    if isinstance(e, socket.gaierror) or e.errno in (errno.EADDRNOTAVAIL, errno.EAFNOSUPPORT):
        return UsageError(
            f"bad value --host {host!r}: not an address of this machine ({e.strerror or e}); "
            "expected e.g. 127.0.0.1 (the default), ::1, 0.0.0.0 or one of its own addresses"
        )
    return VkParallaxError(
        f"cannot listen on {host}:{port}: {e.strerror or e} (pick another --port, or "
        "--port 0 for any free one)"
    )


def _static(name: str) -> bytes:
    return (resources.files(__package__) / "static" / name).read_bytes()


class Server:
    """`await start()` opens the device and listens (then `url`, `warning`); `await stop()`
    closes every client, the socket and the device."""

    def __init__(self, options: ServeOptions, catalog: Catalog) -> None:
        if options.live_format not in LIVE_FORMATS:
            raise ValueError(f"live_format must be one of {LIVE_FORMATS}")
        self.options, self.catalog = options, catalog
        self.access, self.warning = plan(options.host, options.token)
        self.renderloop = RenderLoop(options.device, validate=options.validate)
        self.sessions: dict[str, Session] = {}
        self.refused = 0  # clients turned away by --max-clients
        self._sockets: set[web.WebSocketResponse] = set()
        self._encoder = ThreadPoolExecutor(
            max_workers=max(1, min(4, options.max_clients)), thread_name_prefix="vkparallax-encode"
        )
        self._files = {"index.html": _static("index.html"), **{n: _static(n) for n in STATIC}}
        self._runner: web.AppRunner | None = None
        self._ready: asyncio.Event | None = None
        self.url = ""
        self.port = 0

    # -- lifetime ------------------------------------------------------------------------------
    async def start(self) -> None:
        """Listen first (a port in use fails at once), then load the materials and open the
        device; clients that connect meanwhile wait for that (`_ready`)."""
        loop = asyncio.get_running_loop()
        self._ready = asyncio.Event()
        try:
            app = web.Application()
            app.router.add_get("/", self._page)
            app.router.add_get("/ws", self._websocket)
            app.router.add_get("/static/{name}", self._file)
            app.on_shutdown.append(self._close_clients)
            # keepalive_timeout also closes a connection whose request never completes (a
            # half-open or trickling one): aiohttp arms it when the connection is made
            self._runner = web.AppRunner(
                app,
                access_log=None,
                handle_signals=False,
                keepalive_timeout=self.options.idle_timeout_s,
                logger=http_logger(),
            )
            await self._runner.setup()
            site = web.TCPSite(self._runner, self.options.host, self.options.port)
            try:
                await site.start()
            except OSError as e:
                raise _listen_error(e, self.options.host, self.options.port) from None
            self.port = site._server.sockets[0].getsockname()[1]  # type: ignore[union-attr]
            self.url = page_url(self.options.host, self.port, self.access.token)
            await loop.run_in_executor(None, self.catalog.preload)
            await loop.run_in_executor(None, self.renderloop.start)
            self._ready.set()
        except BaseException:
            await self.stop()
            raise

    async def stop(self) -> None:
        """Close the clients (1001), the socket, the device; idempotent."""
        if self._runner is not None:
            runner, self._runner = self._runner, None
            await runner.cleanup()
        for s in list(self.sessions.values()):
            s.close()
        self.sessions.clear()
        loop = asyncio.get_running_loop()
        await loop.run_in_executor(None, self.renderloop.close)
        self._encoder.shutdown(wait=True)

    async def _close_clients(self, app: web.Application) -> None:
        for ws in list(self._sockets):
            await ws.close(code=WSCloseCode.GOING_AWAY, message=b"server stopping")

    # -- routes --------------------------------------------------------------------------------
    def _refused(self, reason: str) -> web.Response:
        return web.Response(status=403, text=reason + "\n", headers=HEADERS)

    def _shown(self, request: web.Request) -> str | web.Response:
        """The URL's `pass` (what the page shows at first), else --pass; a name that is
        no pass is HTTP 400 with one line saying so."""
        given = request.query.get("pass")
        if given is None:
            return self.options.shown
        try:
            return protocol.shown_name(given)
        except protocol.ProtocolError as e:
            return web.Response(
                status=400, text=f"bad value pass={given[:40]}: {e}\n", headers=HEADERS
            )

    async def _page(self, request: web.Request) -> web.StreamResponse:
        reason = self.access.refuse(request)
        if reason:
            return self._refused(reason)
        shown = self._shown(request)
        if isinstance(shown, web.Response):
            return shown
        headers = {**HEADERS, "Content-Security-Policy": PAGE_CSP}
        return web.Response(
            body=self._files["index.html"],
            content_type="text/html",
            charset="utf-8",
            headers=headers,
        )

    async def _file(self, request: web.Request) -> web.StreamResponse:
        name = request.match_info["name"]
        if name not in STATIC:
            raise web.HTTPNotFound(text="404: not found\n")
        return web.Response(
            body=self._files[name], content_type=STATIC[name], charset="utf-8", headers=HEADERS
        )

    async def _websocket(self, request: web.Request) -> web.StreamResponse:
        reason = self.access.refuse(request, websocket=True)
        if reason:
            return self._refused(reason)
        shown = self._shown(request)
        if isinstance(shown, web.Response):
            return shown
        assert self._ready is not None  # set by start(), before any route
        await self._ready.wait()  # the device is open
        ws = web.WebSocketResponse(
            max_msg_size=protocol.HARD_MESSAGE_BYTES, heartbeat=HEARTBEAT_S, compress=False
        )
        await ws.prepare(request)
        n = self.options.max_clients
        if len(self.sessions) >= n:
            self.refused += 1
            await ws.send_str(
                json.dumps(
                    protocol.error(
                        f"this server already has {n} client{'s' if n != 1 else ''} "
                        f"(--max-clients {n}): close another page of it, or restart the "
                        "server with a larger --max-clients",
                        fatal=True,
                    )
                )
            )
            await ws.close(code=WSCloseCode.TRY_AGAIN_LATER, message=b"server full")
            return ws
        sid = secrets.token_hex(8)
        lock = asyncio.Lock()

        async def send(item: dict | bytes) -> None:
            async with lock:
                if ws.closed:
                    return
                if isinstance(item, bytes):
                    await ws.send_bytes(item)
                else:
                    await ws.send_str(json.dumps(item, allow_nan=False))

        o = self.options
        session = Session(
            sid,
            self.catalog,
            self.renderloop,
            send,
            self._encoder,
            size=o.size,
            grid=o.grid,
            settle_s=o.settle_s,
            live_format=o.live_format,
            budget_ms=o.frame_budget_ms,
            sample_budget=o.frame_budget,
            shown=shown,
        )
        self.sessions[sid] = session
        self._sockets.add(ws)
        try:
            await session.start(self.renderloop.device_name)
            async for msg in ws:
                if msg.type in (WSMsgType.TEXT, WSMsgType.BINARY):
                    session.receive(msg.data)
                else:  # ERROR: e.g. a message over HARD_MESSAGE_BYTES (aiohttp closes: 1009)
                    break
        except ConnectionError:
            pass
        finally:
            self._sockets.discard(ws)
            self.sessions.pop(sid, None)
            session.close()
        return ws
