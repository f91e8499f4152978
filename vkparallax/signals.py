"""Stopping cleanly on a signal (spec §4.5): SIGINT, SIGTERM and SIGHUP -- what Ctrl-C,
`timeout`, `kill`, systemd and `docker stop` send -- all become a KeyboardInterrupt in the main
thread, so every command's existing clean-up runs (temp files removed, bench points and
animate frames kept), and the exit code says which signal it was: 128 + its number (130, 143,
129). A second SIGTERM/SIGHUP while that clean-up runs is ignored so it can finish.

`held()` defers them for a few statements (a temp file's creation and its record for clean-up,
the renames that publish a command's outputs): one arriving meanwhile is raised at the end of
the block. It is a Python-level deferral, not a signal mask: with other threads alive
(lavapipe's, the encoder's) the kernel may deliver a signal to any of them, and CPython then
runs the handler in the main thread at its next bytecode, whatever the main thread masked.

How a stop could be lost, and what prevents it:

- An ignored disposition is inherited across exec, a Python handler is not. So a first stop
  silences the others with a Python handler that does nothing (`_ignore`), never SIG_IGN: a
  process started during the clean-up (or by a test runner that was itself stopped once)
  gets the default SIGTERM, not an ignored one it would keep. For the same reason SIGTERM
  arriving ignored is taken over anyway: no tool ignores it on purpose, and an ignored
  SIGTERM makes a command that `kill`, `timeout` and systemd cannot stop. (SIGHUP and SIGINT
  arriving ignored stay so: `nohup` and a shell's background jobs mean it.)
- The handler's exception lands wherever the main thread is. In a cffi callback, a __del__
  or a weakref callback CPython cannot raise it: it reports it as "unraisable" and goes on,
  and the stop would be lost. `install()` hooks sys.unraisablehook: a stop lost so is kept
  pending and raised by the next `held()` (before any output is written) or by `check()`.
"""

from __future__ import annotations

import signal
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

HANDLED = (signal.SIGTERM, signal.SIGHUP)
_DEFER = 0  # depth of held() blocks in the main thread
_PENDING: int | None = None  # the first stop signal that arrived inside them


class Stopped(KeyboardInterrupt):
    """A stop signal arrived (`signum`); raised where the main thread was."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


_SILENCED: set[int] = set()  # ignored by us after a first stop (install() re-arms them)


def _ignore(signum: int, frame: FrameType | None) -> None:
    """A stop after the first: ignored (a Python handler, so children get the default)."""


def _stop(signum: int) -> None:
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    for s in HANDLED:  # one stop is enough: let the clean-up run to its end
        signal.signal(s, _ignore)
        _SILENCED.add(s)
    raise Stopped(signum)


def _unraisable(info: sys.UnraisableHookArgs) -> None:
    """sys.unraisablehook: a stop raised where CPython could not raise it is kept pending."""
    global _PENDING
    exc = info.exc_value
    if isinstance(exc, KeyboardInterrupt):
        if _PENDING is None:
            _PENDING = int(getattr(exc, "signum", signal.SIGINT))
        return
    _previous_hook(info)


_previous_hook = sys.unraisablehook


def _handler(signum: int, frame: FrameType | None) -> None:
    global _PENDING
    if _DEFER:
        if _PENDING is None:
            _PENDING = signum
        return
    _stop(signum)


def install() -> None:
    """Route SIGTERM and SIGHUP like SIGINT (main thread only; idempotent). A signal the
    parent set to be ignored stays ignored (`nohup` ignores SIGHUP, a background job SIGINT)."""
    if threading.current_thread() is not threading.main_thread():
        return
    sys.unraisablehook = _unraisable
    for s in HANDLED:
        current = signal.getsignal(s)
        if current is not signal.SIG_IGN or s in _SILENCED or s == signal.SIGTERM:
            signal.signal(s, _handler)
            _SILENCED.discard(s)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _handler)  # Ctrl-C as before, but deferrable by held()


def check() -> None:
    """Raise a stop that is pending (one lost in an unraisable context), if any."""
    global _PENDING
    if _DEFER == 0 and _PENDING is not None:
        signum, _PENDING = _PENDING, None
        _stop(signum)


@contextmanager
def held() -> Iterator[None]:
    """Defer SIGINT/SIGTERM/SIGHUP until the block ends (see the module doc)."""
    global _DEFER, _PENDING
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    check()  # a stop lost earlier: before the block writes anything
    _DEFER += 1
    try:
        yield
    finally:
        _DEFER -= 1
        if _DEFER == 0 and _PENDING is not None:
            signum, _PENDING = _PENDING, None
            _stop(signum)


def exit_code(exc: BaseException) -> int:
    """128 + the signal that stopped us (SIGINT for a plain Ctrl-C)."""
    return 128 + int(getattr(exc, "signum", signal.SIGINT))


def name(exc: BaseException) -> str:
    """'interrupted' for Ctrl-C, else 'stopped by SIGTERM' etc."""
    signum = getattr(exc, "signum", None)
    return "interrupted" if signum is None else f"stopped by {signal.Signals(signum).name}"
