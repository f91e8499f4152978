"""vkparallax: bump and parallax occlusion mapping as a Vulkan compute shader."""

from __future__ import annotations

__version__ = "0.5.0"

from typing import TYPE_CHECKING  # noqa: E402

from .errors import SceneError, VkParallaxError  # noqa: E402
from .scene import Scene  # noqa: E402

if TYPE_CHECKING:
    from .render import Renderer

__all__ = ["Renderer", "Scene", "SceneError", "VkParallaxError", "__version__"]


def __getattr__(name: str) -> type[Renderer]:
    # Renderer imports the Vulkan binding; keep `import vkparallax` cheap without it.
    if name == "Renderer":
        from .render import Renderer

        return Renderer
    raise AttributeError(f"module 'vkparallax' has no attribute {name!r}")


def __dir__() -> list[str]:
    # the lazy names too: dir() and tab completion list what __all__ declares
    return sorted(set(globals()) | set(__all__))
