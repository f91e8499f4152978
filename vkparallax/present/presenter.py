"""Putting the Renderer's storage image on the swapchain: the per-frame command buffers.

A frame is one submit per scene: the single view (one scene at the window size) or the 2x2
grid (the four modes at half size, each blitted into its quadrant, then the mode labels of
`output.grid` copied on top, so a grid frame equals `vkparallax render --grid`). Each submit
records the Renderer's own dispatch (`record_compute`) followed by a blit into the acquired
swapchain image; the first waits on the `acquired` semaphore, the last signals the image's
`rendered` semaphore for the present. The Renderer has a single parameter block, so the host
waits on the fence before preparing the next scene: one frame in flight.

A render pass (`view --pass`, the A key) is drawn from the host instead (`draw_image`): the
app renders the frame's passes, vkparallax.passes turns them into the image `render
--passes` writes, and that RGBA is copied from a staging buffer into the swapchain image.
Frames of the image never take that path.

Screenshots read back what is shown: the swapchain image after the blits (and labels), or
where the surface does not allow TRANSFER_SRC, the storage image(s) that were blitted into it
(the same bytes) composed on the host the same way.
"""

from __future__ import annotations

import time

import numpy as np

from ..backends import FrameRenderer
from ..output import grid as grid_image
from ..scene import Scene
from ..textures.material import Material
from ..vk.handles import CommandBuffer, Handle, Struct
from ..vk.resources import Buffer, image_barrier, pipeline_barrier
from .swapchain import Swapchain


def label_patches(cell_w: int, cell_h: int) -> list[tuple[int, int, np.ndarray]]:
    """The opaque label boxes `output.grid` draws on each cell: (x, y, RGBA patch) in grid
    pixels. Found by drawing the grid over black and over white cells: the box covers what is
    under it, so its pixels are the same in both."""
    black = np.zeros((cell_h, cell_w, 4), np.uint8)
    black[..., 3] = 255
    white = np.full((cell_h, cell_w, 4), 255, np.uint8)
    g0 = grid_image({k: black for k in range(4)})
    g1 = grid_image({k: white for k in range(4)})
    same = np.all(g0 == g1, axis=-1)
    out = []
    for k in range(4):
        x0, y0 = (k % 2) * cell_w, (k // 2) * cell_h
        cell = same[y0 : y0 + cell_h, x0 : x0 + cell_w]
        ys, xs = np.nonzero(cell)
        if len(ys) == 0:
            continue
        ya, yb, xa, xb = ys.min(), ys.max() + 1, xs.min(), xs.max() + 1
        patch = g0[y0 + ya : y0 + yb, x0 + xa : x0 + xb].copy()
        out.append((int(x0 + xa), int(y0 + ya), patch))
    return out


def grid_origins(width: int, height: int) -> list[tuple[int, int]]:
    """Top-left corner of each mode's cell (mode 0 top left, 3 bottom right)."""
    cw, ch = width // 2, height // 2
    return [(0, 0), (cw, 0), (0, ch), (cw, ch)]


class Presenter:
    """Records and submits frames of a Renderer into a Swapchain (see the module doc).

    read_from: "swapchain" (default where allowed) or "storage" for screenshots."""

    def __init__(
        self, renderer: FrameRenderer, swapchain: Swapchain, *, read_from: str = ""
    ) -> None:
        self.r, self.sc = renderer, swapchain
        self.ctx = ctx = renderer.ctx
        self.vk = vk = ctx.vk
        self.read_from = read_from or ("swapchain" if swapchain.can_read else "storage")
        self.cbs = [ctx.allocate_command_buffer() for _ in range(4)]
        self.fence = ctx.create_fence()
        self._fences = vk.ffi.new("VkFence[1]", [self.fence])
        self._submit = vk.ffi.new("VkSubmitInfo[1]")
        self._p_cb = vk.ffi.new("VkCommandBuffer[1]")
        self._p_wait = vk.ffi.new("VkSemaphore[1]", [swapchain.acquired])
        self._p_stage = vk.ffi.new("VkPipelineStageFlags[1]", [vk.VK_PIPELINE_STAGE_TRANSFER_BIT])
        self._p_signal = vk.ffi.new("VkSemaphore[1]")
        self.in_flight = False
        self._gpu_ms: float | None = 0.0
        self._readback: Buffer | None = None
        self._readback_size = (0, 0)
        self._upload: Buffer | None = None  # draw_image's staging buffer
        self._labels: tuple[tuple[int, int], Buffer | None, list] | None = None
        self._pending: dict | None = None  # what the in-flight frame will hand back
        self.record_ms = 0.0  # host time spent recording the last frame

    # -- helpers -------------------------------------------------------------------------------
    def _color_range(self) -> Struct:
        vk = self.vk
        return vk.VkImageSubresourceRange(
            aspectMask=vk.VK_IMAGE_ASPECT_COLOR_BIT,
            baseMipLevel=0,
            levelCount=1,
            baseArrayLayer=0,
            layerCount=1,
        )

    def _layers(self) -> Struct:
        vk = self.vk
        return vk.VkImageSubresourceLayers(
            aspectMask=vk.VK_IMAGE_ASPECT_COLOR_BIT, mipLevel=0, baseArrayLayer=0, layerCount=1
        )

    def _region(
        self, w: int, h: int, *, offset: int = 0, row_length: int = 0, at: tuple[int, int] = (0, 0)
    ) -> Struct:
        """A copy of w x h texels between a buffer (from byte `offset`, rows `row_length`
        texels apart, 0: tightly packed) and the colour image at `at`."""
        vk = self.vk
        return vk.VkBufferImageCopy(
            bufferOffset=offset,
            bufferRowLength=row_length,
            bufferImageHeight=0,
            imageSubresource=self._layers(),
            imageOffset=vk.VkOffset3D(x=at[0], y=at[1], z=0),
            imageExtent=vk.VkExtent3D(width=w, height=h, depth=1),
        )

    def _barrier(self, image: Handle, old: int, new: int, src: int, dst: int) -> Struct:
        return image_barrier(self.vk, image, self._color_range(), old, new, src, dst)

    def _pipeline_barrier(
        self, cb: CommandBuffer, src_stage: int, dst_stage: int, images: list[Struct]
    ) -> None:
        pipeline_barrier(self.vk, cb, src_stage, dst_stage, images=images)

    def _buffer(self, size: tuple[int, int]) -> Buffer:
        if self._readback is None or self._readback_size != size:
            if self._readback is not None:
                self._readback.destroy()
            vk = self.vk
            self._readback = Buffer(
                self.ctx, size[0] * size[1] * 4, vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT
            )
            self._readback_size = size
        return self._readback

    def _staging(self, nbytes: int) -> Buffer:
        if self._upload is None or self._upload.size < nbytes:
            if self._upload is not None:
                self._upload.destroy()
            self._upload = Buffer(self.ctx, nbytes, self.vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT)
        return self._upload

    def _label_upload(self, width: int, height: int) -> tuple[Buffer | None, list]:
        """Staging buffer + copy regions of the grid labels, in the swapchain's byte order."""
        if self._labels is not None and self._labels[0] == (width, height):
            return self._labels[1], self._labels[2]
        if self._labels is not None and self._labels[1] is not None:
            self._labels[1].destroy()
        vk = self.vk
        patches = label_patches(width // 2, height // 2) if width >= 2 and height >= 2 else []
        buf, regions, host = None, [], []
        if patches:
            total = sum(p.nbytes for _, _, p in patches)
            buf = Buffer(self.ctx, total, vk.VK_BUFFER_USAGE_TRANSFER_SRC_BIT)
            off = 0
            for x, y, p in patches:
                q = p[..., [2, 1, 0, 3]] if self.sc.bgra else p
                buf.array[off : off + p.nbytes] = np.ascontiguousarray(q).ravel()
                regions.append(self._region(p.shape[1], p.shape[0], offset=off, at=(x, y)))
                host.append((x, y, p))
                off += p.nbytes
        self._labels = ((width, height), buf, regions)
        self._label_host = host
        return buf, regions

    # -- frames --------------------------------------------------------------------------------
    def wait(self) -> None:
        """Wait for the submit in flight (if any) and add its GPU time to the frame's."""
        if not self.in_flight:
            return
        self.ctx.wait(self._fences, "view frame")
        self.in_flight = False
        g = self.r.gpu_time_ms()
        self._gpu_ms = None if g is None or self._gpu_ms is None else self._gpu_ms + g

    def finish(self) -> tuple[float | None, np.ndarray | None]:
        """Wait for the frame in flight; its GPU time (all dispatches) and, if it was asked
        for, the RGBA image that was presented."""
        self.wait()
        p, self._pending = self._pending, None
        gpu, self._gpu_ms = self._gpu_ms, 0.0
        if p is None or not p["readback"]:
            return gpu, None
        if p["source"] == "host":  # (draw_image: what it copied into the image)
            return gpu, p["rgba"]
        w, h = p["size"]
        assert self._readback is not None  # (draw made it for the readback)
        raw = self._readback.array[: w * h * 4].reshape(h, w, 4)
        if p["source"] == "swapchain":
            img = raw[..., [2, 1, 0, 3]] if self.sc.bgra else raw.copy()
        else:
            img = self._compose_host(raw, p)
        return gpu, np.ascontiguousarray(img)

    def _compose_host(self, raw: np.ndarray, p: dict) -> np.ndarray:
        """The storage-image readback composed like the swapchain image (grid labels, the
        background in the odd column/row the cells leave)."""
        img = raw.copy()
        if p["grid"]:
            w, h = p["size"]
            bg = np.round(np.clip(np.asarray(p["background"]), 0, 1) * 255).astype(np.uint8)
            cw, ch = w // 2, h // 2
            img[2 * ch :, :, :3] = bg
            img[:, 2 * cw :, :3] = bg
            img[2 * ch :, :, 3] = 255
            img[:, 2 * cw :, 3] = 255
            for x, y, patch in self._label_host:
                img[y : y + patch.shape[0], x : x + patch.shape[1]] = patch
        return img

    def draw(
        self, index: int, scenes: list[Scene], material: Material, *, readback: bool = False
    ) -> None:
        """Record and submit the frame for swapchain image `index`: one scene at the swapchain
        size, or four half-size scenes (the grid). Returns once the last submit is queued; call
        `finish()` before the next frame (it is called by `draw` itself when needed)."""
        vk = self.vk
        if self._pending is not None:
            raise RuntimeError("Presenter.draw: finish() the previous frame first")
        w, h = self.sc.extent
        image = self.sc.images[index]
        is_grid = len(scenes) > 1
        origins = grid_origins(w, h) if is_grid else [(0, 0)]
        source = self.read_from
        buf = self._buffer((w, h)) if readback else None
        labels, label_regions = self._label_upload(w, h) if is_grid else (None, [])
        TRANSFER = vk.VK_PIPELINE_STAGE_TRANSFER_BIT
        W = vk.VK_ACCESS_TRANSFER_WRITE_BIT
        DST = vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL
        record_s = 0.0
        for k, scene in enumerate(scenes):
            self.wait()
            tk = time.perf_counter()
            first, last = k == 0, k == len(scenes) - 1
            frame = self.r.prepare(scene, material)
            src = frame.image
            cb = self.cbs[k]
            vk.vkBeginCommandBuffer(
                cb,
                vk.VkCommandBufferBeginInfo(flags=vk.VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT),
            )
            # the dispatch, then its pixel buffer copied into the frame's RGBA8 image
            copied = self.r.record_compute(cb, frame, to_image=True)
            assert copied is not None  # (to_image: the copy's layout, access, stage)
            layout, access, stage = copied
            to_src = src.barrier(
                layout,
                vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                access,
                vk.VK_ACCESS_TRANSFER_READ_BIT,
            )
            self._pipeline_barrier(cb, stage, TRANSFER, [to_src])
            if first:
                # The semaphore wait is at the transfer stage: the layout change follows it.
                old = vk.VK_IMAGE_LAYOUT_UNDEFINED
                self._pipeline_barrier(
                    cb, TRANSFER, TRANSFER, [self._barrier(image, old, DST, 0, W)]
                )
                if is_grid:
                    bg = scene.background
                    clear = vk.VkClearColorValue(float32=[bg[0], bg[1], bg[2], 1.0])
                    vk.vkCmdClearColorImage(cb, image, DST, clear, 1, [self._color_range()])
            if is_grid or not first:  # order this blit after the earlier writes to the image
                self._pipeline_barrier(
                    cb, TRANSFER, TRANSFER, [self._barrier(image, DST, DST, W, W)]
                )
            x0, y0 = origins[k]
            self._blit(cb, src.image, image, scene.width, scene.height, x0, y0)
            if readback and source == "storage":
                region = self._region(
                    scene.width, scene.height, offset=(y0 * w + x0) * 4, row_length=w
                )
                assert buf is not None  # (readback)
                vk.vkCmdCopyImageToBuffer(
                    cb, src.image, vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, buf.buffer, 1, [region]
                )
            if last:
                if label_regions:
                    self._pipeline_barrier(
                        cb, TRANSFER, TRANSFER, [self._barrier(image, DST, DST, W, W)]
                    )
                    assert labels is not None  # (label_regions come with it)
                    vk.vkCmdCopyBufferToImage(
                        cb, labels.buffer, image, DST, len(label_regions), label_regions
                    )
                present = vk.VK_IMAGE_LAYOUT_PRESENT_SRC_KHR
                if readback and source == "swapchain":
                    read = vk.VK_ACCESS_TRANSFER_READ_BIT
                    src_l = vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL
                    self._pipeline_barrier(
                        cb, TRANSFER, TRANSFER, [self._barrier(image, DST, src_l, W, read)]
                    )
                    region = self._region(w, h)
                    assert buf is not None  # (readback)
                    vk.vkCmdCopyImageToBuffer(cb, image, src_l, buf.buffer, 1, [region])
                    to_present = self._barrier(image, src_l, present, read, 0)
                else:
                    to_present = self._barrier(image, DST, present, W, 0)
                self._pipeline_barrier(
                    cb, TRANSFER, vk.VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, [to_present]
                )
            if readback and (last or source == "storage"):
                host = vk.VkMemoryBarrier(srcAccessMask=W, dstAccessMask=vk.VK_ACCESS_HOST_READ_BIT)
                pipeline_barrier(vk, cb, TRANSFER, vk.VK_PIPELINE_STAGE_HOST_BIT, memory=[host])
            vk.vkEndCommandBuffer(cb)
            record_s += time.perf_counter() - tk
            self._queue(cb, wait=first, signal=self.sc.rendered[index] if last else None)
        self._pending = {
            "readback": readback,
            "source": source,
            "size": (w, h),
            "grid": is_grid,
            "background": scenes[0].background,
        }
        self.record_ms = record_s * 1e3

    def draw_image(self, index: int, rgba: np.ndarray, *, readback: bool = False) -> None:
        """Show (H, W, 4) uint8 `rgba`, at the swapchain's size, in swapchain image `index`
        (a render pass: the module doc); `finish()` as after `draw`. Its screenshot is read
        back from the swapchain image, or where that is not allowed, is `rgba` itself."""
        vk = self.vk
        if self._pending is not None:
            raise RuntimeError("Presenter.draw_image: finish() the previous frame first")
        w, h = self.sc.extent
        if rgba.shape != (h, w, 4) or rgba.dtype != np.uint8:
            raise ValueError(f"draw_image: expected ({h}, {w}, 4) uint8, got {rgba.shape}")
        self.wait()
        tk = time.perf_counter()
        image = self.sc.images[index]
        source = "swapchain" if self.read_from == "swapchain" else "host"
        staging = self._staging(w * h * 4)
        q = rgba[..., [2, 1, 0, 3]] if self.sc.bgra else rgba
        staging.array[: w * h * 4] = np.ascontiguousarray(q).reshape(-1)
        buf = self._buffer((w, h)) if readback and source == "swapchain" else None
        TRANSFER = vk.VK_PIPELINE_STAGE_TRANSFER_BIT
        W, R = vk.VK_ACCESS_TRANSFER_WRITE_BIT, vk.VK_ACCESS_TRANSFER_READ_BIT
        DST = vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL
        SRC = vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL
        present = vk.VK_IMAGE_LAYOUT_PRESENT_SRC_KHR
        cb = self.cbs[0]
        vk.vkBeginCommandBuffer(
            cb, vk.VkCommandBufferBeginInfo(flags=vk.VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT)
        )
        old = vk.VK_IMAGE_LAYOUT_UNDEFINED
        self._pipeline_barrier(cb, TRANSFER, TRANSFER, [self._barrier(image, old, DST, 0, W)])
        region = self._region(w, h)
        vk.vkCmdCopyBufferToImage(cb, staging.buffer, image, DST, 1, [region])
        if buf is not None:
            self._pipeline_barrier(cb, TRANSFER, TRANSFER, [self._barrier(image, DST, SRC, W, R)])
            vk.vkCmdCopyImageToBuffer(cb, image, SRC, buf.buffer, 1, [region])
            to_present = self._barrier(image, SRC, present, R, 0)
        else:
            to_present = self._barrier(image, DST, present, W, 0)
        self._pipeline_barrier(cb, TRANSFER, vk.VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, [to_present])
        if buf is not None:
            host = vk.VkMemoryBarrier(srcAccessMask=W, dstAccessMask=vk.VK_ACCESS_HOST_READ_BIT)
            pipeline_barrier(vk, cb, TRANSFER, vk.VK_PIPELINE_STAGE_HOST_BIT, memory=[host])
        vk.vkEndCommandBuffer(cb)
        self.record_ms = (time.perf_counter() - tk) * 1e3
        self._queue(cb, wait=True, signal=self.sc.rendered[index])
        self._pending = {"readback": readback, "source": source, "size": (w, h), "rgba": rgba}

    def _blit(
        self, cb: CommandBuffer, src: Handle, dst: Handle, w: int, h: int, x: int, y: int
    ) -> None:
        vk = self.vk
        if self.sc.can_blit:
            region = vk.VkImageBlit(
                srcSubresource=self._layers(),
                srcOffsets=[vk.VkOffset3D(x=0, y=0, z=0), vk.VkOffset3D(x=w, y=h, z=1)],
                dstSubresource=self._layers(),
                dstOffsets=[vk.VkOffset3D(x=x, y=y, z=0), vk.VkOffset3D(x=x + w, y=y + h, z=1)],
            )
            vk.vkCmdBlitImage(
                cb,
                src,
                vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                dst,
                vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                1,
                [region],
                vk.VK_FILTER_NEAREST,
            )
            return
        region = vk.VkImageCopy(  # same format (RGBA8 swapchain): a plain copy
            srcSubresource=self._layers(),
            srcOffset=vk.VkOffset3D(x=0, y=0, z=0),
            dstSubresource=self._layers(),
            dstOffset=vk.VkOffset3D(x=x, y=y, z=0),
            extent=vk.VkExtent3D(width=w, height=h, depth=1),
        )
        vk.vkCmdCopyImage(
            cb,
            src,
            vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
            dst,
            vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
            1,
            [region],
        )

    def _queue(self, cb: CommandBuffer, *, wait: bool, signal: Handle | None) -> None:
        vk, s = self.vk, self._submit[0]
        self._p_cb[0] = cb
        s.sType = vk.VK_STRUCTURE_TYPE_SUBMIT_INFO
        s.commandBufferCount = 1
        s.pCommandBuffers = self._p_cb
        if wait:
            self._p_wait[0] = self.sc.acquired
            s.waitSemaphoreCount, s.pWaitSemaphores = 1, self._p_wait
            s.pWaitDstStageMask = self._p_stage
        else:
            s.waitSemaphoreCount, s.pWaitSemaphores = 0, vk.ffi.NULL
            s.pWaitDstStageMask = vk.ffi.NULL
        if signal is not None:
            self._p_signal[0] = signal
            s.signalSemaphoreCount, s.pSignalSemaphores = 1, self._p_signal
        else:
            s.signalSemaphoreCount, s.pSignalSemaphores = 0, vk.ffi.NULL
        self.ctx.submit(self._submit, self.fence, "view frame")
        self.in_flight = True
