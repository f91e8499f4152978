"""Stopping cleanly on a signal (SPEC §4): SIGINT, SIGTERM and SIGHUP -- what Ctrl-C,
`timeout`, `kill`, systemd and `docker stop` send -- all become a KeyboardInterrupt in the main
thread, so every command's existing clean-up runs (temp files removed, bench points and
animate frames kept), and the exit code says which signal it was: 128 + its number (130, 143,
129). A second SIGTERM/SIGHUP while that clean-up runs is ignored so it can finish."""

from __future__ import annotations

import signal
import threading
from types import FrameType

HANDLED = (signal.SIGTERM, signal.SIGHUP)


class Stopped(KeyboardInterrupt):
    """A stop signal arrived (`signum`); raised where the main thread was."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_SILENCED: set[int] = set()  # ignored by us after a first stop (install() re-arms them)


def _raise(signum: int, frame: FrameType | None) -> None:
    for s in HANDLED:  # one stop is enough: let the clean-up run to its end
        signal.signal(s, signal.SIG_IGN)
        _SILENCED.add(s)
    raise Stopped(signum)


def install() -> None:
    """Route SIGTERM and SIGHUP like SIGINT (main thread only; idempotent). A signal the
    parent set to be ignored stays ignored (`nohup` ignores SIGHUP, a background job SIGINT)."""
    if threading.current_thread() is not threading.main_thread():
        return
    for s in HANDLED:
        if signal.getsignal(s) is not signal.SIG_IGN or s in _SILENCED:
            signal.signal(s, _raise)
            _SILENCED.discard(s)


def exit_code(exc: BaseException) -> int:
    """128 + the signal that stopped us (SIGINT for a plain Ctrl-C)."""
    return 128 + int(getattr(exc, "signum", signal.SIGINT))


def name(exc: BaseException) -> str:
    """'interrupted' for Ctrl-C, else 'stopped by SIGTERM' etc."""
    signum = getattr(exc, "signum", None)
    return "interrupted" if signum is None else f"stopped by {signal.Signals(signum).name}"
