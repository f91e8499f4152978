"""The numpy reference behind the same calls as the Vulkan `Renderer` (`backends.Backend`):
a stateless object, so a command that takes `--backend` holds one renderer of either kind
and calls `render`/`render_hits` without asking which it is."""

from __future__ import annotations

import time
from collections.abc import Generator, Iterable

import numpy as np
from numpy.typing import NDArray

from ..errors import UsageError
from ..hits import Hits
from ..scene import Scene
from ..textures.material import Material
from ..timing import FrameTiming
from .render import render


class ReferenceRenderer:
    """Render scenes on the CPU with `reference.render` (no device, nothing to free).

    method: the marching method to emulate, or 'exact'; default (None) each scene's own.
    progress, filtering: as `reference.render`.
    """

    def __init__(
        self, *, method: str | None = None, progress: bool | None = None, filtering: str = "exact"
    ) -> None:
        self.method, self.progress, self.filtering = method, progress, filtering
        self.last_timing: FrameTiming | None = None  # (the wall time; no GPU time)

    @property
    def device_name(self) -> str:
        return "numpy reference"

    def render(
        self, scene: Scene, material: Material, *, out: NDArray[np.uint8] | None = None
    ) -> NDArray[np.uint8]:
        """The frame as (H, W, 4) uint8 RGBA: a fresh array, or written into `out` (a
        C-contiguous (H, W, 4) uint8 array), which is returned."""
        image = self.render_hits(scene, material).image
        if out is None:
            return image
        if out.shape != image.shape or out.dtype != np.uint8 or not out.flags.c_contiguous:
            raise UsageError(
                f"render(out=...): expected a C-contiguous {image.shape} uint8 array, got "
                f"{out.shape} {out.dtype}"
            )
        np.copyto(out, image)
        return out

    def render_hits(
        self, scene: Scene, material: Material, *, radiance: bool = False, passes: bool = False
    ) -> Hits:
        """The frame plus the hit's texture coordinates and depth per pixel (`radiance`,
        `passes`: the reference's Hits always carry both; the flags are the Backend's)."""
        t0 = time.perf_counter()
        hits = render(
            scene, material, method=self.method, progress=self.progress, filtering=self.filtering
        )
        self.last_timing = FrameTiming(None, (time.perf_counter() - t0) * 1e3)
        return hits

    def frames(
        self, scenes: Iterable[Scene], material: Material
    ) -> Generator[NDArray[np.uint8], None, None]:
        """Render a sequence one frame after the other (`last_timing`: the yielded frame's)."""
        for scene in scenes:
            yield self.render(scene, material)

    def close(self) -> None:
        """Nothing to free (there for the `Backend` protocol)."""

    def __enter__(self) -> ReferenceRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
