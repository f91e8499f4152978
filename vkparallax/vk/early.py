"""A Vulkan context opened on a thread while the process is still importing, for a command
line that will open one: the instance and the device are driver work in C (the binding
releases the GIL), numpy's and the package's imports are Python, so on two cores or more the
one hides behind the other (NVIDIA: vkCreateInstance + vkCreateDevice ~0.16 s; lavapipe
~0.03 s; docs/performance.md §7).

`start(device, validate)` begins it (once per process); `take(device, validate, ...)` hands
it over -- waiting for it -- when the arguments are the ones it was started with, else
closes it and gives None (the caller opens its own); an error of the early open is raised
by `take`, as the caller's own open would have raised it. One never taken is closed at exit
(`close_untaken`).
"""

from __future__ import annotations

import atexit
import threading

from .context import Context, validation_requested

_lock = threading.Lock()
_early: _Early | None = None


class _Early:
    def __init__(self, key: tuple) -> None:
        self.key = key
        self.ctx: Context | None = None
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._open, name="vkparallax-early-device")
        self.thread.daemon = True

    def _open(self) -> None:
        device, validate = self.key
        try:
            self.ctx = Context(device, validate=validate)
        except BaseException as e:  # raised again by take(), in the caller's thread
            self.error = e


def start(device: str, validate: bool | None) -> None:
    """Open Context(device, validate=validate) on a thread (nothing if one was started;
    validate None: as VKPARALLAX_VALIDATE says)."""
    global _early
    with _lock:
        if _early is not None:
            return
        _early = _Early((device, validation_requested() if validate is None else bool(validate)))
        _early.thread.start()
    atexit.register(close_untaken)


def take(
    device: str,
    validate: bool | None,
    instance_extensions: tuple[str, ...] = (),
    device_extensions: tuple[str, ...] = (),
) -> Context | None:
    """The early context when it was started with these arguments (and no extensions are
    asked for), waited for; None otherwise (an early one of other arguments is closed)."""
    global _early
    with _lock:
        early, _early = _early, None
    if early is None:
        return None
    early.thread.join()
    wanted = (device, validation_requested() if validate is None else bool(validate))
    if early.key != wanted or instance_extensions or device_extensions:
        if early.ctx is not None:
            early.ctx.close()
        return None
    if early.error is not None:
        raise early.error
    return early.ctx


def close_untaken() -> None:
    """Close an early context nobody took (at exit; cli.entry calls it before os._exit)."""
    global _early
    with _lock:
        early, _early = _early, None
    if early is not None:
        early.thread.join()
        if early.ctx is not None:
            early.ctx.close()
