"""The one place that imports the `vulkan` binding and turns its failures into our errors."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from ..errors import DeviceError, VulkanError

try:
    import vulkan as vk
except OSError as _e:  # the binding is installed but libvulkan.so.1 is not
    vk = None
    _IMPORT_ERROR: Exception | None = _e
except ImportError as _e:
    vk = None
    _IMPORT_ERROR = _e
else:
    _IMPORT_ERROR = None

NO_DRIVER_HINT = (
    "install a Vulkan driver: on Debian/Ubuntu `apt-get install libvulkan1 mesa-vulkan-drivers` "
    "(lavapipe, CPU) or your GPU vendor's driver"
)


def require() -> object:
    """The `vulkan` module, or DeviceError saying what to install."""
    if vk is None:
        raise DeviceError(f"no Vulkan loader found ({_IMPORT_ERROR}): {NO_DRIVER_HINT}")
    return vk


@contextlib.contextmanager
def calling(what: str) -> Iterator[None]:
    """Turn a binding exception into VulkanError naming the call that failed."""
    try:
        yield
    except Exception as e:
        if vk is not None and isinstance(e, vk.VkException):
            raise VulkanError(f"{what} failed: {type(e).__name__}") from e
        raise
