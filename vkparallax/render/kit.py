"""The device kit: what frames record with, made once per Renderer -- the three compute
kernels (render, shape, classify) and the classification's pipelines (each on first use), the
sampler, the 1x1 stand-in textures, the split-sum DFG table, the timestamp query pool and the
options. Frames take the kit, not the Renderer, so render/frames.py never imports
renderer.py."""

from __future__ import annotations

import functools

import numpy as np

from ..environment import dfg_table
from ..vk.context import Context
from ..vk.handles import Pipeline, QueryPool, Sampler
from ..vk.kernel import ComputeKernel
from ..vk.resources import Image, create_sampler, upload_texture
from .abi import F_PARALLAX, MAX_BANDS, PASS_COUNT, PASS_FINALIZE, PASS_SCATTER, SPEC_PASS
from .fields import HeightFields
from .options import RenderOptions
from .targets import QUERIES

__all__ = ["MAX_FRAMES", "SLOTS", "DeviceKit"]

MAX_FRAMES = 24
"""Recorded frames the Renderer keeps (each holds descriptor sets from the kernels' pools)."""
SLOTS = 2
"""Frames in flight at most (`Renderer.frames`): one renders while the other is read back."""


class DeviceKit:
    """Kernels, sampler, stand-in textures, DFG table and query pool of one device (the
    Renderer's; freed with its context, which owns every handle)."""

    def __init__(self, ctx: Context, options: RenderOptions) -> None:
        vk = ctx.vk
        self.ctx, self.options = ctx, options
        self.sampler: Sampler = create_sampler(ctx)
        self.fields = HeightFields(ctx)
        self.query_pool: QueryPool | None = None
        if ctx.info.timestamps and ctx.timestamp_bits > 0:
            self.query_pool = vk.vkCreateQueryPool(
                ctx.device,
                vk.VkQueryPoolCreateInfo(
                    queryType=vk.VK_QUERY_TYPE_TIMESTAMP, queryCount=QUERIES * SLOTS
                ),
                None,
            )
            pool, dev = self.query_pool, ctx.device
            ctx.own(lambda: vk.vkDestroyQueryPool(dev, pool, None))
        # --shading pbr: 1x1 stand-ins for lab frames and materials without an ORM map, the
        # split-sum table (made on first use)
        self.white = upload_texture(ctx, "R8G8B8A8_UNORM", [np.full((1, 1, 4), 255, np.uint8)])
        self.blank_float = upload_texture(
            ctx, "R32G32B32A32_SFLOAT", [np.zeros((1, 1, 4), np.float32)]
        )
        self._dfg: Image | None = None

    # The kernels, each made when a frame of its kind first needs it: a closed shape's
    # render makes neither of the quad's (on lavapipe render.spv's, with its pool of
    # descriptor sets, is ~18 ms of a CLI render's start), a quad's not the shape's.
    @functools.cached_property
    def kernel(self) -> ComputeKernel:
        """glsl/render.comp's kernel (the quad's frames): a descriptor set per dispatch of a
        frame -- general, F_MAG, up to MAX_BANDS bands."""
        sets = SLOTS * MAX_FRAMES * (MAX_BANDS + 2) + 8
        return ComputeKernel(self.ctx, "render", max_sets=sets)

    @functools.cached_property
    def shape_kernel(self) -> ComputeKernel:
        """glsl/shape.comp's kernel (a closed shape's frames)."""
        return ComputeKernel(self.ctx, "shape", max_sets=SLOTS * MAX_FRAMES + 8)

    @functools.cached_property
    def classifier(self) -> ComputeKernel:
        """glsl/classify.comp's kernel (the quad's dispatch lists)."""
        return ComputeKernel(self.ctx, "classify", max_sets=SLOTS * MAX_FRAMES + 8)

    @functools.cached_property
    def classify(self) -> dict[int, Pipeline]:
        """The quad's classification pipelines by pass (glsl/classify.comp), made when a quad
        frame first records: a closed shape's frame needs none of them, and on lavapipe each
        pipeline is milliseconds of a CLI render's start."""
        return {
            p: self.classifier.pipeline_for({SPEC_PASS: p})
            for p in (PASS_COUNT, PASS_FINALIZE, PASS_SCATTER)
        }

    def dfg_image(self) -> Image:
        """The split-sum DFG table as a texture (environment/dfg.py), uploaded once."""
        if self._dfg is None:
            texels = np.rint(dfg_table() * 255).astype(np.uint8)  # (8-bit values: exact)
            self._dfg = upload_texture(self.ctx, "R8G8B8A8_UNORM", [texels])
        return self._dfg

    def pixels_per_invocation(self, flags: int) -> int:
        """Pixels per render.comp invocation for a variant (measured: docs/performance.md)."""
        return 2 if self.options.pair_pixels and not flags & F_PARALLAX else 1
