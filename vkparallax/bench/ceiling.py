"""The tap ceiling: how close the march runs to what the device can do at all.

A march is a chain of dependent bilinear taps of the height map plus bookkeeping. The
microbenchmark glsl/ceiling.comp does nothing but that chain (each tap's address depends on the
last tap's height), on the same device, with the same texture (format, size, mip levels,
sampler), the same image size and work-group size. Its rate, taps per second, is the ceiling;
the march's rate is the taps its pixels really made (the Vulkan renderer counts them per pixel:
`Hits.taps`) over the march dispatch's time. The ratio says whether more tuning of the march
can pay: at 100% the march would be nothing but its taps.

The ceiling is the slope between two chain lengths (taps_hi - taps_lo over the time difference),
so the per-invocation cost that every pixel pays once (and the march pays too) is not charged
to the taps. Two paths are measured: the level-0 view (what lavapipe inlines, used by the
magnified pixels of the march, docs/performance.md) and the mip chain at LOD 0 (the general
path)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..render.abi import CEILING_DTYPE, RENDER_LOCAL, SPEC_LEVEL0
from ..textures import Material
from ..vk.handles import CommandBuffer
from ..vk.kernel import ComputeKernel
from ..vk.resources import Buffer, create_sampler, submit_once, upload_texture
from .harness import interleaved

if TYPE_CHECKING:
    from ..backends import FrameRenderer

CHAIN = (16, 80)
"""The two chain lengths whose time difference gives the ceiling (taps per invocation)."""


@dataclass
class Ceiling:
    """Taps per second of the two paths (level-0 view, mip chain) at one image size."""

    level0: float
    mipmapped: float
    width: int
    height: int

    def as_dict(self) -> dict:
        return {
            "level0_taps_per_s": self.level0,
            "mipmapped_taps_per_s": self.mipmapped,
            "size": f"{self.width}x{self.height}",
        }


class TapCeiling:
    """The microbenchmark on a renderer's device, for one material's height map."""

    def __init__(self, renderer: FrameRenderer, material: Material) -> None:
        ctx = renderer.ctx  # the renderer owns the context: everything here is owned by it
        vk = ctx.vk
        self.ctx = ctx
        tex = material.texture_levels()["height"]
        self.texels = tex.size
        self.image = upload_texture(ctx, tex.format, tex.levels).with_single_levels()
        self.sampler = create_sampler(ctx)
        self.kernel = ComputeKernel(ctx, "ceiling", max_sets=1, specialization={SPEC_LEVEL0: 1})
        self.pipelines = {
            True: self.kernel.pipeline,
            False: self.kernel.pipeline_for({SPEC_LEVEL0: 0}),
        }
        self.params = Buffer(ctx, CEILING_DTYPE.itemsize, vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT)
        self.dset = self.kernel.allocate_set()
        self.sink: Buffer | None = None
        self.sink_pixels = 0

    def _bind(self, pixels: int) -> None:
        if self.sink is None or self.sink_pixels < pixels:
            if self.sink is not None:
                self.sink.destroy()
            usage = self.ctx.vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT
            self.sink, self.sink_pixels = Buffer(self.ctx, 4 * pixels, usage), pixels
        self.kernel.write_set(
            self.dset,
            {
                "CeilingParams": self.params,
                "height_map": (self.image, self.sampler),
                "height_level0": (self.image.level0, self.sampler),
                "Sink": self.sink,
            },
        )

    def seconds(self, w: int, h: int, taps: int, level0: bool, repeat: int) -> float:
        """Median wall time of one dispatch of w x h invocations, `taps` taps each."""
        vk = self.ctx.vk
        self._bind(w * h)
        p = np.ndarray((), CEILING_DTYPE, buffer=self.params.array)
        p["size"], p["texels"], p["taps"] = (w, h), self.texels, taps
        p["pad0"], p["lod"], p["pad"] = 0, 0.0, 0.0
        k, groups = self.kernel, -(-(w * h) // RENDER_LOCAL)
        pipeline = self.pipelines[level0]

        def record(cb: CommandBuffer) -> None:
            vk.vkCmdBindPipeline(cb, vk.VK_PIPELINE_BIND_POINT_COMPUTE, pipeline)
            vk.vkCmdBindDescriptorSets(
                cb, vk.VK_PIPELINE_BIND_POINT_COMPUTE, k.layout, 0, 1, [self.dset], 0, None
            )
            vk.vkCmdDispatch(cb, groups, 1, 1)

        # one warm-up submit (the JIT), then `repeat` timed ones
        once = {"submit": lambda: submit_once(self.ctx, record, what="tap ceiling")}
        return interleaved(once, 1, repeat).must("submit") / 1e3

    def measure(self, w: int, h: int, repeat: int = 5) -> Ceiling:
        """The ceiling of both paths at w x h (chain lengths interleaved per path)."""
        rates = []
        for level0 in (True, False):
            lo, hi = CHAIN
            t_lo = self.seconds(w, h, lo, level0, repeat)
            t_hi = self.seconds(w, h, hi, level0, repeat)
            rates.append(w * h * (hi - lo) / max(t_hi - t_lo, 1e-9))
        return Ceiling(rates[0], rates[1], w, h)


def march_rate(taps: np.ndarray, dispatch_ms: float) -> float:
    """Taps per second of a march: the taps its pixels made over its dispatch time."""
    return float(np.sum(taps, dtype=np.int64)) / (dispatch_ms * 1e-3)
