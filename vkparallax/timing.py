"""What a renderer measured of its last frame (`last_timing` of every backend): kept apart
from the Vulkan renderer so the numpy reference reports the same record without importing
the Vulkan binding."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["FrameTiming"]


@dataclass
class FrameTiming:
    """GPU time from timestamp queries (None where unsupported, and for the numpy reference):
    the whole command buffer (`gpu_ms`: background fill, dispatch and any copy) and the
    dispatch alone (`dispatch_ms`), and the host wall time of param write -> submit -> fence
    -> readback, all in milliseconds."""

    gpu_ms: float | None
    wall_ms: float
    dispatch_ms: float | None = None
