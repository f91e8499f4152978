"""How the Renderer splits its work on a device: the switches that change the dispatches it
records, never the image (every combination draws the same pixels, bit for bit; tests hold
it). Given at construction (`Renderer(options=RenderOptions(...))`); each left None takes
the device's default, measured per device type (docs/performance.md)."""

from __future__ import annotations

from dataclasses import dataclass, replace

__all__ = ["RenderOptions", "pairs_pixels"]


def pairs_pixels(device_type: str) -> bool:
    """Whether render.comp shades two pixels per invocation where there is no march (the
    `RenderOptions.pair_pixels` default), by the device's VkPhysicalDeviceType
    (DeviceInfo.type).

    Only on a CPU device (lavapipe): there an invocation is a SIMD lane of an LLVM loop and a
    pair halves the per-invocation overhead; on a GPU it halves the threads a wave has to hide
    latency with, and on an H100 it made mode 0 and mode 2 dispatch 1.357 ms against 0.083 ms
    unpaired and pom 8..32's 0.084 ms (tools/figures/mode2_probe.py; docs/performance.md)."""
    return device_type == "cpu"


@dataclass(frozen=True)
class RenderOptions:
    """The Renderer's dispatch switches (None: the device's default).

    split_magnified: the quad's magnified row segments get their own dispatch that samples
        the level-0 views (F_MAG). Default: on a CPU device (lavapipe) only.
    split_bands: the quad's segments within one LOD band get theirs, blending two
        single-level textures (F_BAND; a copy of every mip level is made for it). Default:
        on a CPU device only; a GPU's texture units gain nothing from either split.
    pair_pixels: two pixels per render.comp invocation where there is no march
        (`pairs_pixels`). Default: on a CPU device only.
    """

    split_magnified: bool | None = None
    split_bands: bool | None = None
    pair_pixels: bool | None = None

    def for_device(self, device_type: str) -> RenderOptions:
        """These options with every None replaced by the default for a VkPhysicalDeviceType
        ("cpu", "discrete-gpu", ...)."""
        cpu = device_type == "cpu"
        return replace(
            self,
            split_magnified=cpu if self.split_magnified is None else self.split_magnified,
            split_bands=cpu if self.split_bands is None else self.split_bands,
            pair_pixels=pairs_pixels(device_type) if self.pair_pixels is None else self.pair_pixels,
        )
