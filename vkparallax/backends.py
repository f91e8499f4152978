"""The two renderers behind one call: `vulkan` (the compute shader, vkparallax.render) and
`reference` (the independent numpy renderer of SPEC.md, vkparallax.reference). Commands pick
one with --backend; the GPU path itself never imports the reference."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .errors import UsageError
from .hits import Hits
from .scene import Scene

BACKENDS = ("vulkan", "reference")


def render_scenes(
    scenes: Sequence[Scene],
    material: object,
    *,
    backend: str = "vulkan",
    device: str = "auto",
    validate: bool | None = None,
    hits: bool = False,
    renderer: object | None = None,
) -> list:
    """Render each scene: (H, W, 4) uint8 images, or Hits (image, uv, depth, mask) when
    `hits`. Vulkan scenes share one Renderer (one device context): `renderer`, an open one
    to reuse (a batch worker keeps one for all its jobs), else a new one for this call."""
    if backend == "reference":
        from . import reference

        drawn = getattr(reference, "SHAPES", ("quad",))  # the shapes the reference models
        for s in scenes:
            if s.shape not in drawn:
                raise UsageError(
                    f"--backend reference renders no --shape {s.shape} (it has "
                    + ", ".join(drawn)
                    + "); use --backend vulkan"
                )
        out = [reference.render(s, material, method=s.method, progress=None) for s in scenes]
        return out if hits else [h.image for h in out]
    if backend != "vulkan":
        raise UsageError(f"bad value --backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    if renderer is not None:
        return _render_all(renderer, scenes, material, hits)
    from .render import Renderer

    with Renderer(device, validate=validate) as r:
        return _render_all(r, scenes, material, hits)


def _render_all(r: object, scenes: Sequence[Scene], material: object, hits: bool) -> list:
    if hits:
        return [r.render_hits(s, material) for s in scenes]  # type: ignore[attr-defined]
    return [r.render(s, material) for s in scenes]  # type: ignore[attr-defined]


def image_of(result: np.ndarray | Hits) -> np.ndarray:
    """The RGBA image of a render_scenes result."""
    return result.image if isinstance(result, Hits) else result
