"""The exception tree. Every message is for a person: what was given, what was expected,
and what to do. The CLI turns these into one line on stderr and an exit code."""

from __future__ import annotations


class VkParallaxError(Exception):
    """Base of every error vkparallax raises on purpose. Exit code 1 by default."""

    exit_code = 1


class UsageError(VkParallaxError):
    """A bad flag or value given by the user (exit code 2)."""

    exit_code = 2


class InputError(VkParallaxError):
    """An input file that is missing, unreadable or not what was expected (exit code 1)."""


class DeviceError(VkParallaxError):
    """No usable Vulkan driver or device, or a device that cannot do what was asked."""


class VulkanError(VkParallaxError):
    """A Vulkan call failed; the message names the call. `result` is the VkResult's name
    (e.g. "VkErrorOutOfDateKhr") where the failure came from the driver."""

    result: str | None = None
    named: bool = False


class ClosedError(VkParallaxError):
    """A Renderer (or its Vulkan context) used after `close()`: nothing of it is left to use."""


class ValidationError(VulkanError):
    """The Khronos validation layer reported an error."""


class SceneError(UsageError, ValueError):
    """A Scene (or material default) value out of range, of the wrong type or not finite.
    Raised by `Scene(...)`, `Scene.replace` and `scene.resolve`; one line naming the field,
    its command-line flag and what it accepts. A ValueError too, for API users."""


def one_line(e: BaseException) -> str:
    """An error as the one line a person reads (whitespace collapsed, no doubled prefix):
    what the CLI prints, and what a batch summary records per job."""
    text = " ".join(str(e).split()) or type(e).__name__
    for prefix in ("vkparallax: error: ", "vkparallax: "):
        text = text.removeprefix(prefix)
    if not isinstance(e, VkParallaxError):
        text = f"internal error: {type(e).__name__}: {text}"
    return text
