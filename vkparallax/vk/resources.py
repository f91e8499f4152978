"""Buffers, images, samplers and uploads. Each resource registers its own idempotent
`destroy` with the Context (the single owner), so closing the context releases it."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .binding import calling
from .context import Context
from .handles import Binding, CommandBuffer, DeviceMemory, Handle, Sampler, Struct


def allocate_memory(ctx: Context, req: Struct, mtype: int) -> DeviceMemory:
    """Device memory for a VkMemoryRequirements `req` from memory type `mtype`."""
    vk = ctx.vk
    with calling(f"vkAllocateMemory({req.size} bytes)"):
        return vk.vkAllocateMemory(
            ctx.device,
            vk.VkMemoryAllocateInfo(allocationSize=req.size, memoryTypeIndex=mtype),
            None,
        )


def vk_format(ctx: Context, name: str) -> int:
    """VK_FORMAT_<name>."""
    return getattr(ctx.vk, f"VK_FORMAT_{name}")


class Buffer:
    """A host-visible, coherent buffer, mapped for its whole life (`array` is a byte view)."""

    def __init__(self, ctx: Context, size: int, usage: int) -> None:
        vk = ctx.vk
        self.ctx, self.size = ctx, int(size)
        self.buffer = vk.vkCreateBuffer(
            ctx.device,
            vk.VkBufferCreateInfo(
                size=self.size, usage=usage, sharingMode=vk.VK_SHARING_MODE_EXCLUSIVE
            ),
            None,
        )
        req = vk.vkGetBufferMemoryRequirements(ctx.device, self.buffer)
        want = vk.VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | vk.VK_MEMORY_PROPERTY_HOST_COHERENT_BIT
        try:  # cached memory reads back much faster on discrete GPUs
            mtype = ctx.memory_type(
                req.memoryTypeBits, want | vk.VK_MEMORY_PROPERTY_HOST_CACHED_BIT
            )
        except Exception:
            mtype = ctx.memory_type(req.memoryTypeBits, want)
        self.memory = allocate_memory(ctx, req, mtype)
        vk.vkBindBufferMemory(ctx.device, self.buffer, self.memory, 0)
        self._map = vk.vkMapMemory(ctx.device, self.memory, 0, self.size, 0)
        self.array = np.frombuffer(self._map, dtype=np.uint8, count=self.size)
        self._key = ctx.own(self._free)

    def destroy(self) -> None:
        """Unmap and free now (idempotent; the context frees it on close otherwise)."""
        self.ctx.release(self._key)

    def _free(self) -> None:
        vk, dev = self.ctx.vk, self.ctx.device
        del self.array
        vk.vkUnmapMemory(dev, self.memory)
        vk.vkDestroyBuffer(dev, self.buffer, None)
        vk.vkFreeMemory(dev, self.memory, None)
        self.buffer = None


class View:
    """A second image view of an Image (what a descriptor write needs of it: `view`)."""

    def __init__(self, view: Handle) -> None:
        self.view = view


class Image:
    """A 2D device image with an image view; `levels` mip levels."""

    def __init__(
        self, ctx: Context, width: int, height: int, fmt: str, usage: int, levels: int = 1
    ) -> None:
        vk = ctx.vk
        self.ctx, self.width, self.height, self.format, self.levels = (
            ctx,
            width,
            height,
            fmt,
            levels,
        )
        info = vk.VkImageCreateInfo(
            imageType=vk.VK_IMAGE_TYPE_2D,
            format=vk_format(ctx, fmt),
            extent=vk.VkExtent3D(width=width, height=height, depth=1),
            mipLevels=levels,
            arrayLayers=1,
            samples=vk.VK_SAMPLE_COUNT_1_BIT,
            tiling=vk.VK_IMAGE_TILING_OPTIMAL,
            usage=usage,
            sharingMode=vk.VK_SHARING_MODE_EXCLUSIVE,
            initialLayout=vk.VK_IMAGE_LAYOUT_UNDEFINED,
        )
        with calling(f"vkCreateImage({width}x{height} {fmt})"):
            self.image = vk.vkCreateImage(ctx.device, info, None)
        req = vk.vkGetImageMemoryRequirements(ctx.device, self.image)
        mtype = ctx.memory_type(req.memoryTypeBits, vk.VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT)
        self.memory = allocate_memory(ctx, req, mtype)
        vk.vkBindImageMemory(ctx.device, self.image, self.memory, 0)
        self.subresource = vk.VkImageSubresourceRange(
            aspectMask=vk.VK_IMAGE_ASPECT_COLOR_BIT,
            baseMipLevel=0,
            levelCount=levels,
            baseArrayLayer=0,
            layerCount=1,
        )
        self.view = self._make_view(self.subresource)
        self.level0: Image | View = self  # see with_single_levels()
        self.single: list[Image | View] = []  # see with_single_levels()
        self._key = ctx.own(self._free)

    def _make_view(self, subresource: Struct) -> Handle:
        vk = self.ctx.vk
        return vk.vkCreateImageView(
            self.ctx.device,
            vk.VkImageViewCreateInfo(
                image=self.image,
                viewType=vk.VK_IMAGE_VIEW_TYPE_2D,
                format=vk_format(self.ctx, self.format),
                subresourceRange=subresource,
            ),
            None,
        )

    def with_single_levels(self, copies: bool = False) -> Image:
        """Give the image single-level textures (`self.single[i].view`; `self.level0` is
        single[0]): lavapipe samples a texture whose view ends at level 0 with inlined code,
        one with mips through a call that selects levels lane by lane (render/renderer.py:
        F_MAG, F_BAND). Level 0 is a second view of this image; with `copies` every further
        level i becomes a one-level image of its own, copied on the device: a view of level
        i alone still ends at level i, which lavapipe samples as a mipmapped texture (Mesa
        22.3.6 lp_bld_sample.c: level_zero_only = !last_level). The copies cost a third of
        level 0 more memory; they are owned and freed by this image. Returns self."""
        ctx, vk = self.ctx, self.ctx.vk
        if not self.single:
            if self.levels > 1:
                self.level0 = View(self._make_view(_levels(vk, 0, 1)))
            self.single = [self.level0]
        if not copies or len(self.single) == self.levels:
            return self
        first = len(self.single)
        usage = vk.VK_IMAGE_USAGE_SAMPLED_BIT | vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT
        new = [
            Image(ctx, max(1, self.width >> i), max(1, self.height >> i), self.format, usage)
            for i in range(first, self.levels)
        ]
        read, src, dst = (
            vk.VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
            vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
            vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
        )
        acc_r, acc_w = vk.VK_ACCESS_TRANSFER_READ_BIT, vk.VK_ACCESS_TRANSFER_WRITE_BIT
        shader = vk.VK_ACCESS_SHADER_READ_BIT
        mips = _levels(vk, first, self.levels - first)
        before = [image_barrier(vk, self.image, mips, read, src, shader, acc_r)]
        before += [img.barrier(vk.VK_IMAGE_LAYOUT_UNDEFINED, dst, 0, acc_w) for img in new]
        after = [image_barrier(vk, self.image, mips, src, read, acc_r, shader)]
        after += [img.barrier(dst, read, acc_w, shader) for img in new]

        def layers(level: int) -> Struct:
            return vk.VkImageSubresourceLayers(
                aspectMask=vk.VK_IMAGE_ASPECT_COLOR_BIT,
                mipLevel=level,
                baseArrayLayer=0,
                layerCount=1,
            )

        def record(cb: CommandBuffer) -> None:
            compute = vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT
            transfer = vk.VK_PIPELINE_STAGE_TRANSFER_BIT
            pipeline_barrier(vk, cb, compute, transfer, images=before)
            for i, img in enumerate(new, start=first):
                zero = vk.VkOffset3D(x=0, y=0, z=0)
                region = vk.VkImageCopy(
                    srcSubresource=layers(i),
                    srcOffset=zero,
                    dstSubresource=layers(0),
                    dstOffset=zero,
                    extent=vk.VkExtent3D(width=img.width, height=img.height, depth=1),
                )
                vk.vkCmdCopyImage(cb, self.image, src, img.image, dst, 1, [region])
            pipeline_barrier(vk, cb, transfer, compute, images=after)

        submit_once(ctx, record)
        self.single += new
        return self

    def barrier(self, old: int, new: int, src_access: int, dst_access: int) -> Struct:
        """A VkImageMemoryBarrier over the whole image (record it with pipeline_barrier)."""
        return image_barrier(
            self.ctx.vk, self.image, self.subresource, old, new, src_access, dst_access
        )

    def destroy(self) -> None:
        """Free now (idempotent; the context frees it on close otherwise)."""
        self.ctx.release(self._key)

    def _free(self) -> None:
        vk, dev = self.ctx.vk, self.ctx.device
        for img in self.single[1:]:
            assert isinstance(img, Image)  # (the copies: single[0] is level0)
            img.destroy()
        if self.level0 is not self:
            vk.vkDestroyImageView(dev, self.level0.view, None)
            self.level0 = self
        self.single = []
        vk.vkDestroyImageView(dev, self.view, None)
        vk.vkDestroyImage(dev, self.image, None)
        vk.vkFreeMemory(dev, self.memory, None)
        self.image = None


class DeviceBuffer:
    """A device-local storage buffer, filled from the host through a staging copy."""

    def __init__(self, ctx: Context, data: np.ndarray) -> None:
        vk = ctx.vk
        self.ctx, self.size = ctx, int(max(16, data.nbytes))
        self.buffer = vk.vkCreateBuffer(
            ctx.device,
            vk.VkBufferCreateInfo(
                size=self.size,
                usage=vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT
                | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT
                | vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT,
                sharingMode=vk.VK_SHARING_MODE_EXCLUSIVE,
            ),
            None,
        )
        req = vk.vkGetBufferMemoryRequirements(ctx.device, self.buffer)
        mtype = ctx.memory_type(req.memoryTypeBits, vk.VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT)
        self.memory = allocate_memory(ctx, req, mtype)
        vk.vkBindBufferMemory(ctx.device, self.buffer, self.memory, 0)
        self._key = ctx.own(self._free)
        self.write(data)

    def write(self, data: np.ndarray) -> None:
        """Replace the contents (waits for the copy)."""
        vk = self.ctx.vk
        staging = Buffer(self.ctx, self.size, vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT)
        raw = np.ascontiguousarray(data).view(np.uint8).ravel()
        staging.array[: raw.size] = raw
        region = vk.VkBufferCopy(srcOffset=0, dstOffset=0, size=self.size)
        submit_once(
            self.ctx, lambda cb: vk.vkCmdCopyBuffer(cb, staging.buffer, self.buffer, 1, [region])
        )
        staging.destroy()

    def read(self) -> np.ndarray:
        """The contents as bytes (uint8 array), for tests."""
        vk = self.ctx.vk
        host = Buffer(self.ctx, self.size, vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT)
        region = vk.VkBufferCopy(srcOffset=0, dstOffset=0, size=self.size)
        submit_once(
            self.ctx, lambda cb: vk.vkCmdCopyBuffer(cb, self.buffer, host.buffer, 1, [region])
        )
        out = host.array.copy()
        host.destroy()
        return out

    def destroy(self) -> None:
        """Free now (idempotent; the context frees it on close otherwise)."""
        self.ctx.release(self._key)

    def _free(self) -> None:
        vk, dev = self.ctx.vk, self.ctx.device
        vk.vkDestroyBuffer(dev, self.buffer, None)
        vk.vkFreeMemory(dev, self.memory, None)
        self.buffer = None


def _levels(vk: Binding, base: int, count: int) -> Struct:
    """The colour subresource range of mip levels base .. base + count - 1."""
    return vk.VkImageSubresourceRange(
        aspectMask=vk.VK_IMAGE_ASPECT_COLOR_BIT,
        baseMipLevel=base,
        levelCount=count,
        baseArrayLayer=0,
        layerCount=1,
    )


def create_sampler(ctx: Context) -> Sampler:
    """Linear, trilinear-mipmapped, repeat addressing (spec §1), no anisotropy."""
    vk = ctx.vk
    s = vk.vkCreateSampler(
        ctx.device,
        vk.VkSamplerCreateInfo(
            magFilter=vk.VK_FILTER_LINEAR,
            minFilter=vk.VK_FILTER_LINEAR,
            mipmapMode=vk.VK_SAMPLER_MIPMAP_MODE_LINEAR,
            addressModeU=vk.VK_SAMPLER_ADDRESS_MODE_REPEAT,
            addressModeV=vk.VK_SAMPLER_ADDRESS_MODE_REPEAT,
            addressModeW=vk.VK_SAMPLER_ADDRESS_MODE_REPEAT,
            mipLodBias=0.0,
            anisotropyEnable=vk.VK_FALSE,
            maxAnisotropy=1.0,
            compareEnable=vk.VK_FALSE,
            minLod=0.0,
            maxLod=1000.0,
            borderColor=vk.VK_BORDER_COLOR_FLOAT_OPAQUE_BLACK,
            unnormalizedCoordinates=vk.VK_FALSE,
        ),
        None,
    )
    dev = ctx.device
    ctx.own(lambda: vk.vkDestroySampler(dev, s, None))
    return s


def image_barrier(
    vk: Binding,
    image: Handle,
    subresource: Struct,
    old: int,
    new: int,
    src_access: int,
    dst_access: int,
) -> Struct:
    """A VkImageMemoryBarrier for a raw VkImage (ours or a swapchain's), no queue transfer."""
    return vk.VkImageMemoryBarrier(
        srcAccessMask=src_access,
        dstAccessMask=dst_access,
        oldLayout=old,
        newLayout=new,
        srcQueueFamilyIndex=vk.VK_QUEUE_FAMILY_IGNORED,
        dstQueueFamilyIndex=vk.VK_QUEUE_FAMILY_IGNORED,
        image=image,
        subresourceRange=subresource,
    )


def pipeline_barrier(
    vk: Binding,
    cb: CommandBuffer,
    src_stage: int,
    dst_stage: int,
    *,
    images: list[Struct] | tuple[()] = (),
    memory: list[Struct] | tuple[()] = (),
) -> None:
    """Record vkCmdPipelineBarrier with image and/or global memory barriers."""
    images, memory = list(images), list(memory)
    vk.vkCmdPipelineBarrier(
        cb,
        src_stage,
        dst_stage,
        0,
        len(memory),
        memory or None,
        0,
        None,
        len(images),
        images or None,
    )


def submit_once(
    ctx: Context, record: Callable[[CommandBuffer], None], *, what: str = "upload"
) -> None:
    """Record a one-shot command buffer with record(cb), submit it and wait."""
    vk = ctx.vk
    cb = ctx.allocate_command_buffer(owned=False)
    fence = vk.vkCreateFence(ctx.device, vk.VkFenceCreateInfo(), None)
    try:
        vk.vkBeginCommandBuffer(
            cb, vk.VkCommandBufferBeginInfo(flags=vk.VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT)
        )
        record(cb)
        vk.vkEndCommandBuffer(cb)
        cbs = vk.ffi.new("VkCommandBuffer[1]", [cb])
        submit = vk.ffi.new("VkSubmitInfo[1]")
        submit[0].sType = vk.VK_STRUCTURE_TYPE_SUBMIT_INFO
        submit[0].commandBufferCount = 1
        submit[0].pCommandBuffers = cbs
        ctx.submit_and_wait(submit, vk.ffi.new("VkFence[1]", [fence]), what)
    finally:
        vk.vkDestroyFence(ctx.device, fence, None)
        vk.vkFreeCommandBuffers(ctx.device, ctx.command_pool, 1, [cb])


def upload_texture(ctx: Context, fmt: str, levels: list[np.ndarray]) -> Image:
    """A sampled image holding `levels` (level 0 first), left in SHADER_READ_ONLY layout."""
    vk = ctx.vk
    h, w = levels[0].shape[:2]
    img = Image(
        ctx,
        w,
        h,
        fmt,
        # (TRANSFER_SRC: Image.with_single_levels copies levels out of it)
        vk.VK_IMAGE_USAGE_SAMPLED_BIT
        | vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT
        | vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT,
        len(levels),
    )
    offsets, total = [], 0
    for lv in levels:
        offsets.append(total)
        total += (lv.nbytes + 15) // 16 * 16
    staging = Buffer(ctx, total, vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT)
    regions = []
    for i, (lv, off) in enumerate(zip(levels, offsets, strict=True)):
        staging.array[off : off + lv.nbytes] = np.ascontiguousarray(lv).view(np.uint8).ravel()
        regions.append(
            vk.VkBufferImageCopy(
                bufferOffset=off,
                bufferRowLength=0,
                bufferImageHeight=0,
                imageSubresource=vk.VkImageSubresourceLayers(
                    aspectMask=vk.VK_IMAGE_ASPECT_COLOR_BIT,
                    mipLevel=i,
                    baseArrayLayer=0,
                    layerCount=1,
                ),
                imageOffset=vk.VkOffset3D(x=0, y=0, z=0),
                imageExtent=vk.VkExtent3D(width=lv.shape[1], height=lv.shape[0], depth=1),
            )
        )
    to_dst = img.barrier(
        vk.VK_IMAGE_LAYOUT_UNDEFINED,
        vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
        0,
        vk.VK_ACCESS_TRANSFER_WRITE_BIT,
    )
    to_read = img.barrier(
        vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
        vk.VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
        vk.VK_ACCESS_TRANSFER_WRITE_BIT,
        vk.VK_ACCESS_SHADER_READ_BIT,
    )

    def record(cb: CommandBuffer) -> None:
        pipeline_barrier(
            vk,
            cb,
            vk.VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT,
            vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
            images=[to_dst],
        )
        vk.vkCmdCopyBufferToImage(
            cb,
            staging.buffer,
            img.image,
            vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
            len(regions),
            regions,
        )
        pipeline_barrier(
            vk,
            cb,
            vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
            vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
            images=[to_read],
        )

    submit_once(ctx, record)
    staging.destroy()
    return img
