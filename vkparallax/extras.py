"""Optional dependencies, imported only where a command needs them.

The core install (vulkan, numpy, pillow, fpng, glfw, tqdm) renders, benches and views; video
output, the browser lab, Ray clusters, the GL peer and plots, and OpenEXR files each come with
an extra of the package (pyproject.toml's optional-dependencies). Every import of such a
module goes through `require`, so that a missing one is one line naming the extra to install
(exit 1), never a traceback or an "internal error"."""

from __future__ import annotations

import importlib
from types import ModuleType

from .errors import VkParallaxError

EXTRAS: dict[str, str] = {
    "av": "video",
    "aiohttp": "serve",
    "ray": "cluster",
    "moderngl": "bench",
    "matplotlib": "bench",
    "OpenEXR": "exr",
    "Imath": "exr",
}
"""Top-level module -> the extra of vkparallax that installs it."""


class ExtraMissing(VkParallaxError, ImportError):
    """An optional dependency is not installed (exit code 1). An ImportError too, so that
    code which treats a missing module as "not available" keeps working."""


def hint(module: str, needed_by: str) -> str:
    """The one line saying which extra `needed_by` (a command or a feature) needs."""
    extra = EXTRAS[module.split(".")[0]]
    return f"{needed_by} needs the '{extra}' extra: pip install 'vkparallax[{extra}]'"


def missing(e: ModuleNotFoundError, module: str, needed_by: str) -> ImportError:
    """What to raise for `e`, met importing `module`: ExtraMissing when `module` itself is
    not installed, else `e` (the module is there but broken: no extra would help). For the
    `try: from module import ...` form, which keeps the names' static types."""
    if e.name is not None and e.name.split(".")[0] != module.split(".")[0]:
        return e
    return ExtraMissing(hint(module, needed_by))


def require(module: str, needed_by: str) -> ModuleType:
    """`module`, imported; ExtraMissing naming its extra when it is not installed."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        raise missing(e, module, needed_by) from None
