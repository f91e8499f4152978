"""The two renderers behind one call: `vulkan` (the compute shader, vkparallax.render) and
`reference` (the independent numpy renderer of docs/spec.md, vkparallax.reference). Commands pick
one with --backend; the GPU path itself never imports the reference."""

from __future__ import annotations

from collections.abc import Generator, Iterable, Iterator, Sequence
from typing import TYPE_CHECKING, Protocol, TypeVar, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from .errors import UsageError
from .hits import Hits
from .scene import Scene
from .textures.material import Material
from .timing import FrameTiming

if TYPE_CHECKING:
    from .render.frames import PreparedFrame
    from .vk.context import Context
    from .vk.handles import CommandBuffer

__all__ = [
    "BACKENDS",
    "Backend",
    "BackendT",
    "FrameRenderer",
    "image_of",
    "open_backend",
    "render_scenes",
]

BACKENDS = ("vulkan", "reference")

BackendT = TypeVar("BackendT", bound="Backend")


# What both renderers offer (`render.Renderer`, `reference.ReferenceRenderer`), declared so
# callers that take either are typed against it (docs/api.md).
@runtime_checkable
class Backend(Protocol):
    """A renderer of scenes: the Vulkan `Renderer` or the numpy `ReferenceRenderer`.

    `render` gives the (H, W, 4) uint8 RGBA frame (fresh, or written into `out` and
    returned), `render_hits` the frame with the hit's uv and depth per pixel (and with
    `radiance` the linear radiance, spec §7, with `passes` the render passes, §7.7);
    `frames` a sequence in order (animate); `last_timing` what the last frame took (GPU
    time None where not measured: the reference); `device_name` says what renders; `close`
    (or leaving the `with` block) frees what the renderer holds."""

    @property
    def device_name(self) -> str: ...

    last_timing: FrameTiming | None

    def render(
        self, scene: Scene, material: Material, *, out: NDArray[np.uint8] | None = None
    ) -> NDArray[np.uint8]: ...

    def render_hits(
        self, scene: Scene, material: Material, *, radiance: bool = False, passes: bool = False
    ) -> Hits: ...

    def frames(
        self, scenes: Iterable[Scene], material: Material
    ) -> Generator[NDArray[np.uint8], None, None]: ...

    def close(self) -> None: ...

    def __enter__(self: BackendT) -> BackendT: ...

    def __exit__(self, *exc: object) -> None: ...


@runtime_checkable
class FrameRenderer(Backend, Protocol):
    """The frame-level use of the Vulkan `Renderer` by presenters (view), benchmarks and
    tools, declared: `prepare` makes a frame ready for a slot (`PreparedFrame`),
    `record_compute` records it into the caller's command buffer (with `to_image` the copy
    into the frame's RGBA8 image), `render_view` gives the pixels without a copy,
    `gpu_time_ms` / `gpu_times_ms` the slot's timestamps, `ctx` the device context the
    caller records on (docs/architecture.md)."""

    ctx: Context

    def render_view(self, scene: Scene, material: Material) -> NDArray[np.uint8]: ...

    def prepare(
        self,
        scene: Scene,
        material: Material,
        *,
        aux: bool = False,
        slot: int = 0,
        radiance: bool = False,
        passes: bool = False,
    ) -> PreparedFrame: ...

    def record_compute(
        self,
        cb: CommandBuffer,
        frame: PreparedFrame,
        *,
        fill: bool | None = None,
        lists: bool | None = None,
        to_image: bool = False,
    ) -> tuple[int, int, int] | None: ...

    def gpu_time_ms(self, slot: int = 0) -> float | None: ...

    def gpu_times_ms(self, slot: int = 0) -> tuple[float, float] | None: ...


def open_backend(
    backend: str = "vulkan", *, device: str = "auto", validate: bool | None = None
) -> Backend:
    """A new renderer for a --backend value (the caller closes it)."""
    if backend == "reference":
        from .reference import ReferenceRenderer

        return ReferenceRenderer()
    if backend != "vulkan":
        raise UsageError(f"bad value --backend {backend!r}: expected one of {', '.join(BACKENDS)}")
    from .render import Renderer

    return Renderer(device, validate=validate)


def render_scenes(
    scenes: Sequence[Scene],
    material: Material,
    *,
    backend: str = "vulkan",
    device: str = "auto",
    validate: bool | None = None,
    hits: bool = False,
    renderer: Backend | None = None,
    radiance: bool = False,
    passes: bool = False,
) -> list[NDArray[np.uint8] | Hits]:
    """Render each scene: (H, W, 4) uint8 images, or Hits (image, uv, depth, mask) when
    `hits`, with the linear radiance too when `radiance` (.exr and 16-bit outputs), the
    render passes when `passes` (Hits.passes, vkparallax.passes).
    Vulkan scenes share one Renderer (one device context): `renderer`, an open one to reuse
    (a batch worker keeps one for all its jobs), else a new one for this call."""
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
    if hasattr(material, "for_shadings"):  # (an ORM map no scene samples is not decoded)
        material = material.for_shadings({s.shading for s in scenes})
    if renderer is not None and backend == "vulkan":
        return _render_all(renderer, scenes, material, hits, radiance, passes)
    with open_backend(backend, device=device, validate=validate) as r:
        return _render_all(r, scenes, material, hits, radiance, passes)


def _render_all(
    r: Backend,
    scenes: Sequence[Scene],
    material: Material,
    hits: bool,
    radiance: bool = False,
    passes: bool = False,
) -> list[NDArray[np.uint8] | Hits]:
    return list(each_rendered(r, scenes, material, hits=hits, radiance=radiance, passes=passes))


def each_rendered(
    r: Backend,
    scenes: Sequence[Scene],
    material: Material,
    *,
    hits: bool = False,
    radiance: bool = False,
    passes: bool = False,
) -> Iterator[NDArray[np.uint8] | Hits]:
    """render_scenes' results one by one on an open backend (`r.last_timing`, where it has
    one, is the yielded result's). Several plain images (a --grid's cells, a preview's
    tiles) go through `frames`: cell k+1 renders on the device while cell k is read back
    (the same pixels as one `render` each)."""
    if radiance or passes:
        for s in scenes:
            yield r.render_hits(s, material, radiance=radiance, passes=passes)
    elif hits:
        for s in scenes:
            yield r.render_hits(s, material)
    elif len(scenes) > 1:
        frames = r.frames(scenes, material)
        try:
            yield from frames
        finally:
            frames.close()  # (a consumer that stopped early: the device finishes first)
    else:
        for s in scenes:
            yield r.render(s, material)


def image_of(result: NDArray[np.uint8] | Hits) -> NDArray[np.uint8]:
    """The RGBA image of a render_scenes result."""
    return result.image if isinstance(result, Hits) else result
