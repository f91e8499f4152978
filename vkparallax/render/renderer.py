"""The renderer: scene + material -> one dispatch of the compute kernel -> pixels.

Per material the three textures are uploaded once (with their mip chains); per image size
a storage image and readback buffers are made once; per (material, size) a descriptor set
and a command buffer are recorded once and then resubmitted. A frame writes the parameter
block into mapped memory, submits, waits on the fence and copies the pixels out: nothing is
allocated per frame."""

from __future__ import annotations

import time
import weakref
from collections import OrderedDict
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

import numpy as np

from ..camera import homography
from ..errors import SceneError, UsageError
from ..hits import Hits
from ..scene import Scene, height_scale_of
from ..textures import Material
from ..vk.context import Context
from ..vk.kernel import ComputeKernel
from ..vk.resources import Buffer, Image, create_sampler, pipeline_barrier, upload_texture
from .abi import SPEC_FLAGS, SPEC_METHOD, SPEC_TILE_H, SPEC_TILE_W
from .fields import HeightFields
from .params import PARAMS_BINDING, PARAMS_DTYPE, pack, specialization
from .tiles import tiles

TILE = (16, 4)
"""Work-group tile (local size) of glsl/render.comp, a specialization constant. Measured on
llvmpipe at 1920x1080 (docs/performance.md)."""
_POLLS = 200  # fence polls (with a yield between) before a blocking wait (Context.wait)
_MAX_FRAMES = 24
_MAX_MATERIALS = 8
_MAX_TARGETS = 4  # image sizes kept: a window being resized makes one per size it passes
SLOTS = 2
"""Frames in flight at most (`Renderer.frames`): one renders while the other is read back."""


@dataclass
class FrameTiming:
    """GPU time from timestamp queries (None where unsupported) and the host wall time of
    param write -> submit -> fence -> readback, both in milliseconds."""

    gpu_ms: float | None
    wall_ms: float


class _GpuMaterial:
    def __init__(self, ctx: Context, material: Material, fields: HeightFields) -> None:
        self.material = material  # keeps id(material) from being reused while cached
        levels = material.texture_levels()
        self.images = {k: upload_texture(ctx, t.format, t.levels) for k, t in levels.items()}
        self.sizes = {k: t.size for k, t in levels.items()}
        # the height map as bilinear cells + max-mip (cone, exact), shared by content
        self.fields = fields
        self.field = fields.acquire(levels["height"])

    def destroy(self) -> None:
        for img in self.images.values():
            img.destroy()
        if self.field is not None:
            self.fields.release(self.field)
            self.field = None


class _Target:
    """Storage image(s), readback buffers and the tile list for one image size."""

    def __init__(self, ctx: Context, w: int, h: int, aux: bool) -> None:
        vk = ctx.vk
        usage = (
            vk.VK_IMAGE_USAGE_STORAGE_BIT
            | vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT
            | vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT
        )
        self.w, self.h, self.aux = w, h, aux
        self.image = Image(ctx, w, h, "R8G8B8A8_UNORM", usage)
        self.readback = Buffer(ctx, w * h * 4, vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT)
        aw, ah = (w, h) if aux else (1, 1)
        self.aux_image = Image(ctx, aw, ah, "R32G32B32A32_SFLOAT", usage)
        self.aux_readback = (
            Buffer(ctx, w * h * 16, vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT) if aux else None
        )
        max_tiles = -(-w // TILE[0]) * -(-h // TILE[1])
        self.tile_buffer = Buffer(ctx, max_tiles * 8, vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT)
        self.tile_origins = self.tile_buffer.array.view(np.int32).reshape(max_tiles, 2)
        self.indirect = Buffer(ctx, 16, vk.VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT)
        self.group_count = self.indirect.array.view(np.uint32)
        self.group_count[:] = (0, 1, 1, 0)
        self.tiles_view: tuple | None = None  # the camera the tile list was made for

    def destroy(self) -> None:
        """Free the images and buffers (each destroy is idempotent)."""
        for res in (self.image, self.readback, self.aux_image, self.aux_readback):
            if res is not None:
                res.destroy()
        self.tile_buffer.destroy()
        self.indirect.destroy()


class _Slot:
    """One frame in flight: its parameter block, fence and timestamp queries. A frame's
    targets (images, readback, tile list) and recorded command buffers belong to one slot, so
    slot k+1 can render while slot k is read back (`Renderer.frames`)."""

    def __init__(self, ctx: Context, index: int, query_pool: object | None, usage: int) -> None:
        vk = ctx.vk
        self.index = index
        self.params = Buffer(ctx, PARAMS_DTYPE.itemsize, usage)
        self.block = np.ndarray((), PARAMS_DTYPE, buffer=self.params.array)
        self.fence = ctx.create_fence()
        self.fences = vk.ffi.new("VkFence[1]", [self.fence])
        self.query_pool, self.first_query = query_pool, 2 * index
        self.packed: tuple | None = None  # (scene, frame) whose parameters are in the block
        self.pending: _Frame | None = None  # submitted, not yet waited for
        self.submitted_at = 0.0


class _Frame:
    """A descriptor set and a command buffer recorded for one (material, target, slot)."""

    def __init__(
        self,
        r: Renderer,
        mat: _GpuMaterial,
        tgt: _Target,
        spec: tuple[int, int],
        background: tuple[float, float, float],
        slot: _Slot,
    ) -> None:
        ctx, vk, k = r.ctx, r.ctx.vk, r.kernel
        self.mat, self.tgt, self.background, self.slot = mat, tgt, background, slot
        self.pipeline = k.pipeline_for(
            {SPEC_FLAGS: spec[0], SPEC_METHOD: spec[1], SPEC_TILE_W: TILE[0], SPEC_TILE_H: TILE[1]}
        )
        self.dset = k.allocate_set()
        k.write_set(
            self.dset,
            {
                PARAMS_BINDING: slot.params,
                "color_map": (mat.images["color"], r.sampler),
                "normal_map": (mat.images["normal"], r.sampler),
                "height_map": (mat.images["height"], r.sampler),
                "out_image": tgt.image,
                "aux_image": tgt.aux_image,
                "Tiles": tgt.tile_buffer,
                "HeightCells": mat.field.cells,
                "MaxMip": mat.field.nodes,
            },
        )
        self.cb = ctx.allocate_command_buffer(owned=False)  # freed by destroy()
        self._record(r)
        self.submit = vk.ffi.new("VkSubmitInfo[1]")
        self._cbs = vk.ffi.new("VkCommandBuffer[1]", [self.cb])
        self.submit[0].sType = vk.VK_STRUCTURE_TYPE_SUBMIT_INFO
        self.submit[0].commandBufferCount = 1
        self.submit[0].pCommandBuffers = self._cbs

    def _record(self, r: Renderer) -> None:
        vk, cb, tgt = r.ctx.vk, self.cb, self.tgt
        vk.vkBeginCommandBuffer(cb, vk.VkCommandBufferBeginInfo())
        r.record_compute(cb, self)
        copies = [(tgt.image, tgt.readback)]
        if tgt.aux:
            copies.append((tgt.aux_image, tgt.aux_readback))
        to_src = [
            im.barrier(
                vk.VK_IMAGE_LAYOUT_GENERAL,
                vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL,
                vk.VK_ACCESS_SHADER_WRITE_BIT,
                vk.VK_ACCESS_TRANSFER_READ_BIT,
            )
            for im, _ in copies
        ]
        pipeline_barrier(
            vk,
            cb,
            vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
            vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
            images=to_src,
        )
        for im, buf in copies:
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
                imageExtent=vk.VkExtent3D(width=tgt.w, height=tgt.h, depth=1),
            )
            vk.vkCmdCopyImageToBuffer(
                cb, im.image, vk.VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, buf.buffer, 1, [region]
            )
        host = vk.VkMemoryBarrier(
            srcAccessMask=vk.VK_ACCESS_TRANSFER_WRITE_BIT, dstAccessMask=vk.VK_ACCESS_HOST_READ_BIT
        )
        pipeline_barrier(
            vk, cb, vk.VK_PIPELINE_STAGE_TRANSFER_BIT, vk.VK_PIPELINE_STAGE_HOST_BIT, memory=[host]
        )
        vk.vkEndCommandBuffer(cb)

    def destroy(self, r: Renderer) -> None:
        vk = r.ctx.vk
        vk.vkFreeCommandBuffers(r.ctx.device, r.ctx.command_pool, 1, [self.cb])
        r.kernel.free_set(self.dset)


class Renderer:
    """Render scenes on one Vulkan device. A context manager; `close()` frees everything.

    >>> with Renderer() as r:
    ...     rgba = r.render(Scene(), load_material("bricks"))   # (H, W, 4) uint8
    """

    def __init__(
        self,
        device: str = "auto",
        *,
        validate: bool | None = None,
        instance_extensions: tuple[str, ...] = (),
        device_extensions: tuple[str, ...] = (),
    ) -> None:
        # Extra extensions: the window (`vkparallax view`) needs surface + swapchain ones.
        self.ctx = Context(
            device,
            validate=validate,
            instance_extensions=tuple(instance_extensions),
            device_extensions=tuple(device_extensions),
        )
        try:
            self._setup()
        except BaseException:
            self.ctx.close()
            raise
        # A Renderer dropped without close() or `with` still frees its device memory.
        self._finalizer = weakref.finalize(self, self.ctx.close)

    def _setup(self) -> None:
        ctx, vk = self.ctx, self.ctx.vk
        self.kernel = ComputeKernel(ctx, "render", max_sets=SLOTS * _MAX_FRAMES + 8)
        self.sampler = create_sampler(ctx)
        self.fields = HeightFields(ctx)
        self.query_pool = None
        if ctx.info.timestamps and ctx.timestamp_bits > 0:
            self.query_pool = vk.vkCreateQueryPool(
                ctx.device,
                vk.VkQueryPoolCreateInfo(
                    queryType=vk.VK_QUERY_TYPE_TIMESTAMP, queryCount=2 * SLOTS
                ),
                None,
            )
            pool, dev = self.query_pool, ctx.device
            ctx.own(lambda: vk.vkDestroyQueryPool(dev, pool, None))
            self._stamps = vk.ffi.new("uint64_t[2]")
        self._slots: list[_Slot | None] = [None] * SLOTS
        # The parameter block is a storage buffer (glsl/params.glsl says why: lavapipe's
        # uniform inlining leaks); the buffer's usage follows the reflected binding.
        kind = self.kernel.types[self.kernel.binding_of[PARAMS_BINDING]]
        self._params_usage = (
            vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT
            if kind == vk.VK_DESCRIPTOR_TYPE_STORAGE_BUFFER
            else vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT
        )
        self._materials: OrderedDict[int, _GpuMaterial] = OrderedDict()
        self._targets: dict[tuple[int, int, bool, int], _Target] = {}
        self._frames: OrderedDict[tuple, _Frame] = OrderedDict()
        self.last_timing: FrameTiming | None = None

    # -- lifetime --------------------------------------------------------------------------
    def close(self) -> None:
        """Wait for the device and destroy every Vulkan object (idempotent)."""
        self._finalizer()

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def device_name(self) -> str:
        return self.ctx.info.name

    # -- rendering ---------------------------------------------------------------------------
    def render(self, scene: Scene, material: Material) -> np.ndarray:
        """The frame as (H, W, 4) uint8 RGBA (a fresh array)."""
        t0 = time.perf_counter()
        frame = self._run(scene, material, aux=False)
        image = self._pixels(frame)
        self.last_timing.wall_ms = (time.perf_counter() - t0) * 1e3
        return image

    def render_hits(self, scene: Scene, material: Material) -> Hits:
        """The frame plus the hit's texture coordinates and depth per pixel."""
        t0 = time.perf_counter()
        frame = self._run(scene, material, aux=True)
        t = frame.tgt
        image = self._pixels(frame)
        aux = t.aux_readback.array.view(np.float32).reshape(t.h, t.w, 4).copy()
        mask = aux[..., 3] > 0
        uv = np.where(mask[..., None], aux[..., :2], np.nan).astype(np.float32)
        depth = np.where(mask, aux[..., 2], np.nan).astype(np.float32)
        self.last_timing.wall_ms = (time.perf_counter() - t0) * 1e3
        return Hits(image=image, uv=uv, depth=depth, mask=mask)

    def frames(self, scenes: Iterable[Scene], material: Material) -> Iterator[np.ndarray]:
        """Render a sequence (e.g. an animate Timeline): yields each frame as a fresh (H, W, 4)
        uint8 array, in order, with the next frame already rendering on the device while the
        caller handles this one (SLOTS in flight). `last_timing` is the yielded frame's."""
        pending: list[tuple[_Frame, float]] = []
        try:
            for k, scene in enumerate(scenes):
                slot = k % SLOTS
                if len(pending) == SLOTS:
                    yield self._collect(*pending.pop(0))
                t0 = time.perf_counter()
                frame = self.prepare(scene, material, slot=slot)
                self._submit(frame)
                pending.append((frame, t0))
            while pending:
                yield self._collect(*pending.pop(0))
        finally:
            for frame, _ in pending:  # a consumer that stopped early: let the device finish
                self._wait(frame)

    def _collect(self, frame: _Frame, t0: float) -> np.ndarray:
        self._wait(frame)
        image = self._pixels(frame)
        self.last_timing.wall_ms = (time.perf_counter() - t0) * 1e3
        return image

    def _pixels(self, frame: _Frame) -> np.ndarray:
        t = frame.tgt
        return t.readback.array.reshape(t.h, t.w, 4).copy()

    def _slot(self, index: int) -> _Slot:
        slot = self._slots[index]
        if slot is None:
            slot = self._slots[index] = _Slot(self.ctx, index, self.query_pool, self._params_usage)
        return slot

    def prepare(
        self, scene: Scene, material: Material, *, aux: bool = False, slot: int = 0
    ) -> _Frame:
        """Get (or build) the frame for this material, size, variant and slot, write the scene
        into the slot's parameter block and the covered tiles into the tile list. For
        presenters that record their own command buffers: see `record_compute`; the frame's
        storage image is `frame.tgt.image`."""
        if not isinstance(scene, Scene):
            raise SceneError(f"bad scene {type(scene).__name__}: expected a vkparallax.Scene")
        if not isinstance(material, Material):
            raise SceneError(
                f"bad material {type(material).__name__}: expected a vkparallax.textures."
                "Material (load_material, material_from_files)"
            )
        frame = self._frame(scene, material, aux, self._slot(slot))
        s = frame.slot
        if s.pending is not None:
            raise RuntimeError(f"Renderer: slot {slot} still has a frame in flight")
        field = frame.mat.field
        if scene.method == "cone" and scene.parallax:
            self.fields.ensure_cones(field)  # once per height map, on first use
        # A frame repeated with the same scene rewrites nothing (host overhead per frame).
        key = (scene, frame)  # the frame stands for material, size, variant, slot
        if s.packed is None or s.packed[0] != scene or s.packed[1] is not frame:
            pack(
                s.block,
                scene,
                height_scale=height_scale_of(scene, material),
                sizes=frame.mat.sizes,
                max_lod=16.0,
                aux=aux,
                mip_levels=field.levels,
            )
            s.packed = key
        tgt = frame.tgt
        view = (scene.eye, scene.target, scene.fov, scene.tiling)
        if view != tgt.tiles_view:
            if scene.eye[1] > 0:
                n = tiles(
                    homography(scene),
                    scene.width,
                    scene.height,
                    scene.tiling,
                    TILE,
                    out=tgt.tile_origins,
                )
            else:  # seen from below (or edge-on) the quad shows nothing: background only
                n = 0
            tgt.group_count[0] = n
            tgt.tiles_view = view
        return frame

    def record_compute(self, cb: object, frame: _Frame) -> None:
        """Record the frame into `cb`: clear the storage image(s) to the background, then the
        indirect dispatch over the tile list, with timestamps around both (queries 0 and 1).
        Afterwards the image is in GENERAL layout with shader writes pending: the caller adds
        its own barrier. The clear colour is recorded: frames are keyed by background."""
        vk, tgt = self.ctx.vk, frame.tgt
        q = frame.slot.first_query
        if self.query_pool is not None:
            vk.vkCmdResetQueryPool(cb, self.query_pool, q, 2)
            vk.vkCmdWriteTimestamp(cb, vk.VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, self.query_pool, q)
        images = [tgt.image, tgt.aux_image]
        general = vk.VK_IMAGE_LAYOUT_GENERAL
        to_general = [
            im.barrier(vk.VK_IMAGE_LAYOUT_UNDEFINED, general, 0, vk.VK_ACCESS_TRANSFER_WRITE_BIT)
            for im in images
        ]
        pipeline_barrier(
            vk,
            cb,
            vk.VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT,
            vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
            images=to_general,
        )
        bg = frame.background
        for im, colour in (
            (tgt.image, [bg[0], bg[1], bg[2], 1.0]),
            (tgt.aux_image, [0.0, 0.0, 0.0, -1.0]),
        ):
            vk.vkCmdClearColorImage(
                cb, im.image, general, vk.VkClearColorValue(float32=colour), 1, [im.subresource]
            )
        to_shader = [
            im.barrier(
                general, general, vk.VK_ACCESS_TRANSFER_WRITE_BIT, vk.VK_ACCESS_SHADER_WRITE_BIT
            )
            for im in images
        ]
        pipeline_barrier(
            vk,
            cb,
            vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
            vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
            images=to_shader,
        )
        vk.vkCmdBindPipeline(cb, vk.VK_PIPELINE_BIND_POINT_COMPUTE, frame.pipeline)
        vk.vkCmdBindDescriptorSets(
            cb, vk.VK_PIPELINE_BIND_POINT_COMPUTE, self.kernel.layout, 0, 1, [frame.dset], 0, None
        )
        vk.vkCmdDispatchIndirect(cb, tgt.indirect.buffer, 0)
        if self.query_pool is not None:
            vk.vkCmdWriteTimestamp(
                cb, vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, self.query_pool, q + 1
            )

    def gpu_time_ms(self, slot: int = 0) -> float | None:
        """GPU time of the slot's last completed dispatch from the timestamp queries (or
        None without timestamps)."""
        if self.query_pool is None:
            return None
        vk = self.ctx.vk
        vk.lib.vkGetQueryPoolResults(
            self.ctx.device,
            self.query_pool,
            2 * slot,
            2,
            16,
            self._stamps,
            8,
            vk.VK_QUERY_RESULT_64_BIT | vk.VK_QUERY_RESULT_WAIT_BIT,
        )
        bits = self.ctx.timestamp_bits
        mask = (1 << bits) - 1 if bits < 64 else (1 << 64) - 1
        ticks = (self._stamps[1] - self._stamps[0]) & mask
        return ticks * self.ctx.info.timestamp_period * 1e-6

    def _submit(self, frame: _Frame) -> None:
        frame.slot.pending = frame
        self.ctx.submit(frame.submit, frame.slot.fence, "frame")

    def _wait(self, frame: _Frame) -> None:
        """Wait for the slot's frame; sets last_timing (GPU time, wall from prepare)."""
        s = frame.slot
        if s.pending is None:
            return
        # Polls first: lavapipe signals from its queue thread, a small frame is done before
        # a sleeping thread would be woken.
        try:
            self.ctx.wait(s.fences, "frame", polls=_POLLS)
        finally:
            s.pending = None
        self.last_timing = FrameTiming(self.gpu_time_ms(s.index), 0.0)
        if self.ctx.validate:
            self.ctx.check_validation()

    def _run(self, scene: Scene, material: Material, *, aux: bool) -> _Frame:
        """Prepare, submit, wait on slot 0. `last_timing.wall_ms` is set by the caller to
        include the copy of the pixels out of the mapped readback buffer."""
        frame = self.prepare(scene, material, aux=aux)
        self._submit(frame)
        self._wait(frame)
        return frame

    def _frame(self, scene: Scene, material: Material, aux: bool, slot: _Slot) -> _Frame:
        spec = specialization(scene, aux=aux)
        key = (id(material), scene.width, scene.height, aux, spec, scene.background, slot.index)
        frame = self._frames.get(key)
        if frame is not None:
            self._frames.move_to_end(key)
            return frame
        lim = self.ctx.max_image_dim
        if scene.width > lim or scene.height > lim:
            raise UsageError(
                f"bad value --size {scene.width}x{scene.height}: expected at most "
                f"{lim}x{lim} on {self.device_name}"
            )
        mat = self._material(material)
        tkey = (scene.width, scene.height, aux, slot.index)
        tgt = self._targets.pop(tkey, None)  # re-inserted last: least recently used first
        if tgt is None:
            tgt = _Target(self.ctx, scene.width, scene.height, aux)
        self._targets[tkey] = tgt
        while len(self._targets) > SLOTS * _MAX_TARGETS:
            self._drop_target(next(iter(self._targets)))
        frame = self._frames[key] = _Frame(self, mat, tgt, spec, scene.background, slot)
        while len(self._frames) > _MAX_FRAMES:
            self._frames.popitem(last=False)[1].destroy(self)
        return frame

    def _drop_target(self, tkey: tuple[int, int, bool, int]) -> None:
        """Free the least recently used size's target and the frames recorded for it (the
        caller has waited for the GPU: frames are synchronous or waited on before prepare)."""
        tgt = self._targets.pop(tkey)
        for k in [k for k, f in self._frames.items() if f.tgt is tgt]:
            self._frames.pop(k).destroy(self)
        tgt.destroy()

    def _material(self, material: Material) -> _GpuMaterial:
        m = self._materials.get(id(material))
        if m is None:
            m = self._materials[id(material)] = _GpuMaterial(self.ctx, material, self.fields)
            while len(self._materials) > _MAX_MATERIALS:
                mid, old = self._materials.popitem(last=False)
                for k in [k for k in self._frames if k[0] == mid]:
                    self._frames.pop(k).destroy(self)
                old.destroy()
        else:
            self._materials.move_to_end(id(material))
        return m
