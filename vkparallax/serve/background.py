"""A Server on an event loop of its own thread, for tests, tools and notebooks:

    with BackgroundServer(ServeOptions(port=0), catalog) as bg:
        print(bg.url)             # open it in a browser; bg.call(fn) runs fn on its loop

The CLI runs the Server on the main thread instead (`vkparallax serve`)."""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable, Coroutine
from typing import Any, TypeVar

from .app import ServeOptions, Server
from .catalog import Catalog

T = TypeVar("T")


class BackgroundServer:
    """Starts on `__enter__` (errors of start come out there), stops on `__exit__`."""

    def __init__(self, options: ServeOptions, catalog: Catalog) -> None:
        self.options, self.catalog = options, catalog
        self.loop = asyncio.new_event_loop()
        self.server: Server | None = None
        self._thread = threading.Thread(
            target=self.loop.run_forever, name="vkparallax-serve", daemon=True
        )

    @property
    def url(self) -> str:
        return self.server.url if self.server else ""

    def run(self, coro: Coroutine[Any, Any, T], timeout: float | None = 60) -> T:
        """Run a coroutine on the server's loop and return its result."""
        fut = asyncio.run_coroutine_threadsafe(coro, self.loop)
        return fut.result(timeout)

    def call(self, fn: Callable[[], T], timeout: float | None = 10) -> T:
        """Run a plain function on the server's loop (to look at sessions safely)."""

        async def wrap() -> T:
            return fn()

        return self.run(wrap(), timeout)

    def __enter__(self) -> BackgroundServer:
        self._thread.start()

        async def start() -> Server:
            server = Server(self.options, self.catalog)
            await server.start()
            return server

        try:
            self.server = self.run(start(), timeout=120)
        except BaseException:
            self._finish()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        try:
            if self.server is not None:
                self.run(self.server.stop(), timeout=120)
        finally:
            self._finish()

    def _finish(self) -> None:
        self.loop.call_soon_threadsafe(self.loop.stop)
        self._thread.join(30)
        try:
            self.loop.close()
        except RuntimeError:  # still running after the join timeout
            pass
