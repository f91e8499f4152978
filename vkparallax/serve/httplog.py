"""What the HTTP layer says on stderr: one line per bad request, rate-limited.

aiohttp logs a malformed request (a bad Content-Length, bytes that are not HTTP, a broken
WebSocket handshake) with its whole traceback: a dozen lines that anyone who can reach the
port can make the server print as fast as they can send. The server's handler turns each
into one line naming the peer and the error, and prints at most `BURST` of them per `WINDOW_S`
seconds; the rest are counted and reported in one line when the window reopens."""

from __future__ import annotations

import logging
import sys
import time

BURST = 5
"""Lines printed per window at most."""
WINDOW_S = 10.0
"""The window's length in seconds."""
WIDTH = 200
"""Characters kept of one error."""


class OneLine(logging.Handler):
    """Each record as `vkparallax serve: <message>: <error>` on one line, rate-limited."""

    def __init__(self, burst: int = BURST, window_s: float = WINDOW_S) -> None:
        super().__init__(logging.WARNING)
        self.burst, self.window_s = burst, window_s
        self._start = -float("inf")
        self._shown = 0
        self._dropped = 0

    def emit(self, record: logging.LogRecord) -> None:
        now = time.monotonic()
        if now - self._start >= self.window_s:
            if self._dropped:
                self._write(f"{self._dropped} more bad request(s) not shown")
            self._start, self._shown, self._dropped = now, 0, 0
        if self._shown >= self.burst:
            self._dropped += 1
            return
        self._shown += 1
        text = record.getMessage()
        exc = record.exc_info[1] if record.exc_info else None
        if exc is not None:
            text += f": {type(exc).__name__}: {exc}"
        self._write(text)

    def _write(self, text: str) -> None:
        line = " ".join(text.split())
        if len(line) > WIDTH:
            line = line[: WIDTH - 3] + "..."
        try:
            print(f"vkparallax serve: {line}", file=sys.stderr, flush=True)
        except (OSError, ValueError):  # stderr gone: nothing to tell
            pass


def http_logger() -> logging.Logger:
    """The logger the server's HTTP layer writes to (one OneLine handler, no propagation)."""
    log = logging.getLogger("vkparallax.serve.http")
    if not any(isinstance(h, OneLine) for h in log.handlers):
        log.addHandler(OneLine())
    log.propagate = False
    log.setLevel(logging.WARNING)
    return log
