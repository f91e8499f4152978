"""The one place that imports the `vulkan` binding and turns its failures into our errors.

`require()` returns the binding behind a checking proxy: every `vk*` function (and every
function got through vkGetInstanceProcAddr / vkGetDeviceProcAddr) raises `VulkanError`
naming the call when it fails, so no failure surfaces as a bare binding exception. Structs,
constants, `ffi` and `lib` pass through unchanged; hot paths that call `lib` directly check
the VkResult themselves (`check`)."""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator
from types import ModuleType
from typing import Any

from ..errors import DeviceError, VulkanError
from .handles import Binding

try:
    import vulkan as _vk
except OSError as _e:  # the binding is installed but libvulkan.so.1 is not
    _vk = None
    _IMPORT_ERROR: Exception | None = _e
except ImportError as _e:
    _vk = None
    _IMPORT_ERROR = _e
else:
    _IMPORT_ERROR = None

NO_DRIVER_HINT = (
    "install a Vulkan driver: on Debian/Ubuntu `apt-get install libvulkan1 mesa-vulkan-drivers` "
    "(lavapipe, CPU) or your GPU vendor's driver"
)

_PROC_ADDR = ("vkGetInstanceProcAddr", "vkGetDeviceProcAddr")


def _failure(call: str, exc: BaseException) -> VulkanError:
    name = type(exc).__name__
    err = VulkanError(f"{call} failed: {name}")
    err.result = name
    return err


def _checked(name: str, fn: Callable) -> Callable:
    exc_type = (_vk.VkException, _vk.VkError)  # status codes and error codes alike

    @functools.wraps(fn)
    def call(*args: Any, **kwargs: Any) -> Any:  # a C function of the binding: untyped
        try:
            out = fn(*args, **kwargs)
        except exc_type as e:
            raise _failure(name, e) from e
        if name in _PROC_ADDR and callable(out):
            proc = args[1] if len(args) > 1 else kwargs.get("pName", "extension function")
            return _checked(str(proc), out)
        return out

    return call


class _Checked:
    """Attribute access to the binding with every vk* function wrapped (cached on first use)."""

    def __init__(self, module: ModuleType) -> None:
        self._module = module

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self._module, name)
        if name.startswith("vk") and callable(attr):
            attr = _checked(name, attr)
        setattr(self, name, attr)
        return attr


_CHECKED = _Checked(_vk) if _vk is not None else None


def require() -> Binding:
    """The checked `vulkan` binding, or DeviceError saying what to install."""
    if _CHECKED is None:
        raise DeviceError(f"no Vulkan loader found ({_IMPORT_ERROR}): {NO_DRIVER_HINT}")
    return _CHECKED


def check(res: int, call: str) -> None:
    """Raise VulkanError naming `call` unless the raw VkResult `res` is VK_SUCCESS."""
    if res != 0:
        exc = _vk.exception_codes.get(res)
        name = exc.__name__ if exc is not None else f"VkResult {res}"
        err = VulkanError(f"{call} failed: {name}")
        err.result = name
        raise err


@contextlib.contextmanager
def calling(what: str) -> Iterator[None]:
    """Name a group of calls in the error: a failure inside becomes '<what> failed: ...'."""
    try:
        yield
    except VulkanError as e:
        if getattr(e, "named", False):
            raise
        err = VulkanError(f"{what} failed: {getattr(e, 'result', e)}")
        err.result = getattr(e, "result", None)
        err.named = True
        raise err from e
