"""vkparallax: bump and parallax occlusion mapping as a Vulkan compute shader."""

from __future__ import annotations

__version__ = "0.6.0"

from typing import TYPE_CHECKING  # noqa: E402

from .errors import SceneError, VkParallaxError  # noqa: E402

if TYPE_CHECKING:
    from .render import Renderer
    from .scene import Scene

__all__ = ["Renderer", "Scene", "SceneError", "VkParallaxError", "__version__"]


def __getattr__(name: str) -> type[Renderer] | type[Scene]:
    # Renderer imports the Vulkan binding, Scene numpy: `import vkparallax` stays cheap
    # without them, so that the command line can start opening its device first
    # (vk/early.py) and `python -m vkparallax --version` imports neither.
    if name == "Renderer":
        from .render import Renderer

        return Renderer
    if name == "Scene":
        from .scene import Scene

        return Scene
    raise AttributeError(f"module 'vkparallax' has no attribute {name!r}")


def __dir__() -> list[str]:
    # the lazy names too: dir() and tab completion list what __all__ declares
    return sorted(set(globals()) | set(__all__))
