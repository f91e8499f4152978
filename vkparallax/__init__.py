"""vkparallax: bump and parallax occlusion mapping as a Vulkan compute shader."""

from __future__ import annotations

__version__ = "0.2.0"

from .errors import SceneError, VkParallaxError  # noqa: E402
from .scene import Scene  # noqa: E402

__all__ = ["Renderer", "Scene", "SceneError", "VkParallaxError", "__version__"]


def __getattr__(name: str) -> object:
    # Renderer imports the Vulkan binding; keep `import vkparallax` cheap without it.
    if name == "Renderer":
        from .render import Renderer

        return Renderer
    raise AttributeError(name)
