"""Where a frame's work lands: a Target (the buffers of one image size: pixels, aux,
radiance, passes, the quad's segment list, dispatch lists and records; an RGBA8 image for
presenters) and a Slot (one frame in flight: its parameter block, fence and timestamp
queries). Both are the Renderer's, kept per (size, variant, slot) and per slot."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ..vk.context import Context
from ..vk.handles import CommandBuffer, QueryPool
from ..vk.resources import Buffer, Image, pipeline_barrier
from .abi import N_CATS, REC_STRIDE, RECORD_DTYPE, SEG_WIDTH, SEGMENTS_HEAD_DTYPE
from .params import PARAMS_DTYPE
from .stages import Fill, QuadLists

if TYPE_CHECKING:
    from ..scene import Scene

__all__ = ["QUERIES", "Slot", "Target"]

QUERIES = 4
"""Timestamp queries per slot: start, dispatch begin, dispatch end, end."""


class Target:
    """The pixel buffers the shader writes (host-visible: the host reads them in place) and
    the segment list for one image size; an RGBA8 image for presenters, made on first use."""

    def __init__(
        self, ctx: Context, w: int, h: int, aux: bool, radiance: bool = False, passes: bool = False
    ) -> None:
        vk = ctx.vk
        self.ctx, self.w, self.h, self.aux, self.radiance = ctx, w, h, aux, radiance
        self.passes = passes
        usage = (
            vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT
            | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT
            | vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT
        )
        self.pixels = Buffer(ctx, w * h * 4, usage)
        self.aux_pixels = Buffer(ctx, w * h * 16 if aux else 16, usage)
        # F_RADIANCE: linear RGBA float per pixel (alpha 0: off the surface, filled with 0)
        self.radiance_pixels = Buffer(ctx, w * h * 16 if radiance else 16, usage)
        # F_PASSES: two vec4 per pixel (glsl/passes.glsl), read where aux marks a hit
        self.pass_pixels = Buffer(ctx, w * h * 32 if passes else 32, usage)
        # the host's segment list (header: count, split, bands, levels; glsl/classify.comp),
        # the dispatch lists classify.comp makes of it (one after the other), its category
        # and rank per segment, and one record per category (REC_STRIDE bytes each: the
        # indirect command, band, start, count; written by classify.comp) followed by
        # classify.comp's own indirect command (written here)
        max_segs = h * -(-w // SEG_WIDTH)
        storage = vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT
        head = SEGMENTS_HEAD_DTYPE.itemsize
        self.seg_in = Buffer(ctx, head + max_segs * 8, storage)
        self.seg_head = self.seg_in.array[:head].view(SEGMENTS_HEAD_DTYPE)  # (1,): named
        words = self.seg_in.array[head:].view(np.int32)
        self.seg_origins = words[: 2 * max_segs].reshape(max_segs, 2)
        self.lists = Buffer(ctx, max(16, max_segs * 8), storage)
        self.ranks = Buffer(ctx, max(16, max_segs * 4), storage)
        self.records = Buffer(
            ctx,
            N_CATS * REC_STRIDE + 16,
            vk.VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT | storage | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT,
        )
        self.classify_groups = self.records.array.view(np.uint32)[N_CATS * REC_STRIDE // 4 :]
        self.classify_groups[:] = (0, 1, 1, 0)
        # the `segments` inputs (stages.py) the segment list was made for
        self.segments_for: tuple | None = None
        # what the buffers were last filled for (stages.Fill): the shader writes only pixels
        # on the surface, so the pixels off it are filled only when this changes
        self.filled: Fill | None = None
        # what the quad's dispatch lists (glsl/classify.comp, in this target's buffers) were
        # last made for (stages.QuadLists): another frame's fill (a shape's, another
        # background's) keeps them
        self.listed: QuadLists | None = None
        self._image: Image | None = None

    @property
    def image(self) -> Image:
        """An RGBA8 image of the frame for presenters (`Renderer.record_compute(...,
        to_image=True)` copies the pixels into it)."""
        if self._image is None:
            vk = self.ctx.vk
            usage = (  # (SAMPLED: an image view needs one usage that allows it)
                vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT
                | vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT
                | vk.VK_IMAGE_USAGE_SAMPLED_BIT
            )
            self._image = Image(self.ctx, self.w, self.h, "R8G8B8A8_UNORM", usage)
        return self._image

    def rgba(self) -> NDArray[np.uint8]:
        """The pixel buffer as an (H, W, 4) uint8 view of the mapped memory."""
        return self.pixels.array[: self.w * self.h * 4].reshape(self.h, self.w, 4)

    def record(self, cat: int) -> tuple[int, int, int]:
        """(band, start, count) of a category's dispatch list (glsl/classify.comp), as the
        last classification left it (for tests and measurements)."""
        at = cat * REC_STRIDE
        rec = self.records.array[at : at + RECORD_DTYPE.itemsize].view(RECORD_DTYPE)[0]
        return int(rec["band"]), int(rec["start"]), int(rec["count"])

    def lists_of(self) -> dict[int, NDArray[np.int32]]:
        """Each non-empty category's list of segment origins ((N, 2) int32 copies)."""
        seg = self.lists.array.view(np.int32).reshape(-1, 2)
        out = {}
        for cat in range(N_CATS):
            _, start, count = self.record(cat)
            if count:
                out[cat] = seg[start : start + count].copy()
        return out

    def record_fill(
        self, cb: CommandBuffer, background: tuple, *, pixels: bool = True, records: bool = False
    ) -> None:
        """Record the fill of the pixels with the background colour (unless the host drew
        them: `pixels` False), of aux and radiance with 0, and with `records` of the quad's
        category records (counts 0); then the barrier before the shaders read them."""
        vk = self.ctx.vk
        bg = np.clip(np.rint(np.array([*background, 1.0]) * 255), 0, 255)
        word = int(bg.astype(np.uint8).view("<u4")[0])
        if pixels:
            vk.vkCmdFillBuffer(cb, self.pixels.buffer, 0, self.pixels.size, word)
        if self.aux:  # (0, 0, 0, 0): w = 0 marks "no hit"
            vk.vkCmdFillBuffer(cb, self.aux_pixels.buffer, 0, self.aux_pixels.size, 0)
        if self.radiance:  # alpha 0: off the surface (with_background fills it)
            vk.vkCmdFillBuffer(cb, self.radiance_pixels.buffer, 0, self.radiance_pixels.size, 0)
        if records:
            vk.vkCmdFillBuffer(cb, self.records.buffer, 0, N_CATS * REC_STRIDE, 0)
        after_fill = vk.VkMemoryBarrier(
            srcAccessMask=vk.VK_ACCESS_TRANSFER_WRITE_BIT,
            dstAccessMask=vk.VK_ACCESS_SHADER_READ_BIT | vk.VK_ACCESS_SHADER_WRITE_BIT,
        )
        pipeline_barrier(
            vk,
            cb,
            vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
            vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
            memory=[after_fill],
        )

    def record_copy_to_image(self, cb: CommandBuffer) -> tuple[int, int, int]:
        """Record the copy of the pixels (after the shader's writes) into `image`; returns
        (layout, access, stage) of that copy for the caller's barrier."""
        vk = self.ctx.vk
        compute = vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT
        transfer = vk.VK_PIPELINE_STAGE_TRANSFER_BIT
        img, dst = self.image, vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL
        written = vk.VkMemoryBarrier(
            srcAccessMask=vk.VK_ACCESS_SHADER_WRITE_BIT,
            dstAccessMask=vk.VK_ACCESS_TRANSFER_READ_BIT,
        )
        to_dst = img.barrier(vk.VK_IMAGE_LAYOUT_UNDEFINED, dst, 0, vk.VK_ACCESS_TRANSFER_WRITE_BIT)
        pipeline_barrier(vk, cb, compute, transfer, memory=[written], images=[to_dst])
        region = vk.VkBufferImageCopy(
            bufferOffset=0,
            bufferRowLength=0,
            bufferImageHeight=0,
            imageSubresource=vk.VkImageSubresourceLayers(
                aspectMask=vk.VK_IMAGE_ASPECT_COLOR_BIT,
                mipLevel=0,
                baseArrayLayer=0,
                layerCount=1,
            ),
            imageOffset=vk.VkOffset3D(x=0, y=0, z=0),
            imageExtent=vk.VkExtent3D(width=self.w, height=self.h, depth=1),
        )
        vk.vkCmdCopyBufferToImage(cb, self.pixels.buffer, img.image, dst, 1, [region])
        return (dst, vk.VK_ACCESS_TRANSFER_WRITE_BIT, transfer)

    def destroy(self) -> None:
        """Free the buffers and image (each destroy is idempotent)."""
        for res in (
            self._image,
            self.pixels,
            self.aux_pixels,
            self.radiance_pixels,
            self.pass_pixels,
            self.seg_in,
            self.lists,
            self.ranks,
            self.records,
        ):
            if res is not None:
                res.destroy()


class Slot:
    """One frame in flight: its parameter block, fence and timestamp queries. A frame's
    targets (images, readback, tile list) and recorded command buffers belong to one slot, so
    slot k+1 can render while slot k is read back (`Renderer.frames`)."""

    def __init__(self, ctx: Context, index: int, query_pool: QueryPool | None, usage: int) -> None:
        vk = ctx.vk
        self.index = index
        self.params = Buffer(ctx, PARAMS_DTYPE.itemsize, usage)
        self.block = np.ndarray((), PARAMS_DTYPE, buffer=self.params.array)
        self.fence = ctx.create_fence()
        self.fences = vk.ffi.new("VkFence[1]", [self.fence])
        self.query_pool, self.first_query = query_pool, QUERIES * index
        # the scene and frame whose parameters are in the block
        self.packed_scene: Scene | None = None
        self.packed_frame: int | None = None  # (PreparedFrame.serial: never reused)
        self.pending = False  # a frame submitted, not yet waited for
        self.submitted_at = 0.0
