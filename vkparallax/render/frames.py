"""The frames a Renderer records: the quad's (QuadFrame: glsl/classify.comp lists the row
segments, glsl/render.comp shades each list) and a closed shape's (ShapeFrame: glsl/shape.comp
classifies and shades). Each kind owns what differs -- its descriptor sets and pipelines,
what it writes on the host before a submit (`prepare`), its extra parameters (`pack_kind`)
and its dispatches (`_record_work`); the base (PreparedFrame) holds what both do: the common
bindings, the background fill, the host-drawn background, the three command buffers and the
timestamps. Frames take the device kit (kit.py), not the Renderer. `frame_kind` picks the
kind for a scene's shape."""

from __future__ import annotations

import itertools
from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from ..camera import camera, homography
from ..environment.background import background_rgba8
from ..scene import Scene
from ..shapes import BOUNDING_RADIUS, screen_rect
from ..vk.handles import CommandBuffer, DescriptorSet, Pipeline, Struct
from ..vk.resources import Buffer, Image, pipeline_barrier
from .abi import (
    CAT_GENERAL,
    CAT_MAG,
    CLASSIFY_LOCAL,
    F_BAND,
    F_COLOR16,
    F_HEIGHT16,
    F_MAG,
    F_ONE_LIST,
    F_ORM16,
    F_PASSES,
    F_PBR,
    F_RADIANCE,
    F_SHARED_LOD,
    MAX_BANDS,
    N_CATS,
    PASS_COUNT,
    PASS_FINALIZE,
    PASS_SCATTER,
    REC_STRIDE,
    RENDER_LOCAL,
    SEG_WIDTH,
    SHAPE_CLASSIFY,
    SHAPE_RECT_DTYPE,
    SHAPE_SHADE,
    SHAPE_TILES_HEAD_DTYPE,
    SPEC_FLAGS,
    SPEC_LOCAL,
    SPEC_METHOD,
    SPEC_PASS,
    SPEC_PIXELS,
    SPEC_SHAPE,
)
from .gpu_material import GpuMaterial, orm_views
from .kit import DeviceKit
from .params import PARAMS_BINDING, pack_shape
from .stages import Fill, QuadLists, scene_inputs
from .targets import QUERIES, Slot, Target
from .tiles import segments

__all__ = ["FRAME_KINDS", "PreparedFrame", "QuadFrame", "ShapeFrame", "frame_kind"]

SHAPE_SEGMENT = 8
"""glsl/shape.comp's row segment (8 pixels): the unit it classifies and shades."""
_SHAPE_GROUP = 64
"""glsl/shape.comp's work-group size (classification: 64 segments; shading: 8 segments)."""
_SERIALS = itertools.count()
"""Serial numbers of frames (what a slot's block was packed for, a shape's fill's owner: an
id() can be reused)."""


class PreparedFrame(ABC):
    """A frame `Renderer.prepare` made ready to submit or to record (`Renderer.record_compute`,
    for presenters that record their own command buffers). Made by the Renderer only, reused
    for the same (material, size, variant, background, slot) and valid until the Renderer
    drops or closes it; its API is `image`, `width`, `height`, `slot_index`, `fill` and
    `lists`. The quad's (QuadFrame) and a closed shape's (ShapeFrame) are its two kinds."""

    kind: ClassVar[str]
    # Whether the next submission fills the target with the background (`fill`) and makes
    # the dispatch lists (`lists`, only with the fill): prepare() decides both. The lists
    # depend on the view and what the classification reads, the fill also on who drew on
    # the target last, so a frame that follows another scene's on its target with the same
    # view fills it again but keeps its lists.
    fill: bool = True
    lists: bool = True

    def __init__(
        self,
        kit: DeviceKit,
        mat: GpuMaterial,
        tgt: Target,
        slot: Slot,
        spec: tuple[int, int],
        background: tuple[float, float, float],
        env: tuple[Image, int] | None = None,
        host_background: bool = False,
        orm: Image | None = None,
        shape: int = 0,
    ) -> None:
        self.kit, self.mat, self.tgt, self.slot = kit, mat, tgt, slot
        self.shape = shape  # (shapes.SHAPE_IDS: 0 the quad)
        self.serial = next(_SERIALS)
        self.background = background
        # (environment occlusion: `orm`, the ORM texture with the visibility in its alpha)
        self.orm, self.images = orm_views(mat, orm)
        self.orm_size = mat.orm_size if orm is None else (orm.width, orm.height)
        # --background environment: the host writes the pixels off the surface (prepare)
        self.host_background = host_background
        self.env_levels = 0 if env is None else env[1]
        self.drawn: tuple[tuple, np.ndarray] | None = None  # (view, its background pixels)
        self._keys: tuple | None = None  # (the last scene prepared, its stage keys)
        flags = spec[0] | (F_SHARED_LOD if mat.shared_lod else 0)
        flags |= F_RADIANCE if tgt.radiance else 0
        self.flags = flags | (F_PASSES if tgt.passes else 0)
        # the bindings every kernel reads: parameters, maps, outputs, field, pbr tables
        k = kit
        self.common: dict[str, Any] = {
            PARAMS_BINDING: slot.params,
            "color_map": (mat.images["color"], k.sampler),
            "normal_map": (mat.images["normal"], k.sampler),
            "height_map": (mat.images["height"], k.sampler),
            "Pixels": tgt.pixels,
            "Aux": tgt.aux_pixels,
            "HeightCells": mat.field.cells,
            "MaxMip": mat.field.nodes,
            "env_map": (k.blank_float if env is None else env[0], k.sampler),
            "dfg_lut": (k.dfg_image() if spec[0] & F_PBR else k.blank_float, k.sampler),
            "orm_map": (k.white if self.orm is None else self.orm, k.sampler),
            "Radiance": tgt.radiance_pixels,
            "Passes": tgt.pass_pixels,
        }

    # -- what presenters read ------------------------------------------------------------
    @property
    def image(self) -> Image:
        """The RGBA8 image `record_compute(..., to_image=True)` copies the pixels into (made
        on first use; in TRANSFER_DST layout after that copy)."""
        return self.tgt.image

    @property
    def width(self) -> int:
        return self.tgt.w

    @property
    def height(self) -> int:
        return self.tgt.h

    @property
    def slot_index(self) -> int:
        """Which frame-in-flight slot (0 .. SLOTS-1) the frame uses."""
        return self.slot.index

    # -- per kind ------------------------------------------------------------------------
    def pack_kind(self, block: np.ndarray, scene: Scene) -> None:
        """Write this kind's own parameters into the block after params.pack (the quad has
        none: this default)."""
        return None

    @abstractmethod
    def prepare(self, scene: Scene) -> None:
        """Before a submit: decide `fill` and `lists`, write what the host writes."""

    @abstractmethod
    def _record_work(self, cb: CommandBuffer, fill: bool, lists: bool) -> None:
        """Record the fill (if `fill`), the lists (if `lists`), the dispatches; the
        timestamp "dispatch begin" (`_stamp(cb, 1)`) before the shading."""

    @abstractmethod
    def _free_sets(self) -> None:
        """Free the kind's descriptor sets."""

    # -- shared ----------------------------------------------------------------------------
    def _level_views(self, band: int) -> dict:
        """The single-level views of levels `band` and `band + 1` (clamped per map) of every
        map, and white stand-ins for a missing ORM map."""
        sampler, views = self.kit.sampler, {}
        for name, img in self.images.items():
            top = len(img.single) - 1
            views[f"{name}_lo"] = (img.single[min(band, top)], sampler)
            views[f"{name}_hi"] = (img.single[min(band + 1, top)], sampler)
        if self.orm is None:
            views |= {"orm_lo": (self.kit.white, sampler), "orm_hi": (self.kit.white, sampler)}
        return views

    def draw_background(self, scene: Scene) -> None:
        """--background environment: write the environment background into the target's
        pixels before the submit (the shader draws the surface over it); the image is kept
        for the backdrop inputs it was drawn for."""
        view = scene_inputs("backdrop", scene)
        if self.drawn is None or self.drawn[0] != view:
            self.drawn = (view, background_rgba8(scene))
        self.tgt.rgba()[...] = self.drawn[1]

    def _stamp(self, cb: CommandBuffer, i: int) -> None:
        pool = self.kit.query_pool
        if pool is not None:
            vk = self.kit.ctx.vk
            stage = vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT
            vk.vkCmdWriteTimestamp(cb, stage, pool, self.slot.first_query + i)

    def record(
        self, cb: CommandBuffer, *, fill: bool, lists: bool, to_image: bool = False
    ) -> tuple[int, int, int] | None:
        """Record the frame into `cb` with the slot's timestamps (start, dispatch begin,
        dispatch end, end); with `to_image` the copy into `image`, whose (layout, access,
        stage) is returned for the caller's barrier (Renderer.record_compute)."""
        vk, pool, q = self.kit.ctx.vk, self.kit.query_pool, self.slot.first_query
        if pool is not None:
            vk.vkCmdResetQueryPool(cb, pool, q, QUERIES)
            vk.vkCmdWriteTimestamp(cb, vk.VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, pool, q)
        self._record_work(cb, fill, lists)
        self._stamp(cb, 2)
        result = self.tgt.record_copy_to_image(cb) if to_image else None
        if pool is not None:
            vk.vkCmdWriteTimestamp(cb, vk.VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, pool, q + 3)
        return result

    def _record_all(self) -> None:
        """Record the frame's three command buffers, keyed (fill, lists): with the background
        fill and the lists (the first submission, or the view changed), with the fill alone
        (another frame drew on the target since, the lists are still this frame's) and with
        neither."""
        ctx = self.kit.ctx
        vk = ctx.vk
        self.cbs: dict[tuple[bool, bool], CommandBuffer] = {}
        self.submits: dict[tuple[bool, bool], Struct] = {}
        self._keep: list = []
        host = vk.VkMemoryBarrier(
            srcAccessMask=vk.VK_ACCESS_SHADER_WRITE_BIT, dstAccessMask=vk.VK_ACCESS_HOST_READ_BIT
        )
        for key in ((True, True), (True, False), (False, False)):
            cb = self.cbs[key] = ctx.allocate_command_buffer(owned=False)  # see destroy()
            vk.vkBeginCommandBuffer(cb, vk.VkCommandBufferBeginInfo())
            self.record(cb, fill=key[0], lists=key[1])
            pipeline_barrier(
                vk,
                cb,
                vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                vk.VK_PIPELINE_STAGE_HOST_BIT,
                memory=[host],
            )
            vk.vkEndCommandBuffer(cb)
            sub = vk.ffi.new("VkSubmitInfo[1]")
            cbs = vk.ffi.new("VkCommandBuffer[1]", [cb])
            sub[0].sType = vk.VK_STRUCTURE_TYPE_SUBMIT_INFO
            sub[0].commandBufferCount = 1
            sub[0].pCommandBuffers = cbs
            self.submits[key] = sub
            self._keep.append(cbs)

    @property
    def submit(self) -> Struct:
        """The VkSubmitInfo[1] for this frame's next submission (fill and lists as prepared)."""
        return self.submits[(self.fill, self.fill and self.lists)]

    def destroy(self) -> None:
        """Free the command buffers and descriptor sets (the GPU is idle)."""
        ctx = self.kit.ctx
        for cb in self.cbs.values():
            ctx.vk.vkFreeCommandBuffers(ctx.device, ctx.command_pool, 1, [cb])
        self._free_sets()


class QuadFrame(PreparedFrame):
    """The quad's frame: the dispatches (pipeline, category, descriptor set: the general
    mipmapped path, the magnified segments (F_MAG), one per LOD band (F_BAND)) over the
    dispatch lists glsl/classify.comp makes of the target's segment list."""

    kind = "quad"

    def __init__(self, kit: DeviceKit, mat: GpuMaterial, tgt: Target, slot: Slot, **kw) -> None:
        super().__init__(kit, mat, tgt, slot, **kw)
        k, flags = kit.kernel, self.flags
        method = kw["spec"][1]
        # two pixels per invocation without a march (shared quad LOD and fixed cost), one with
        pixels = kit.pixels_per_invocation(flags)

        def pipeline(f: int) -> Pipeline:
            return k.pipeline_for(
                {SPEC_FLAGS: f, SPEC_METHOD: method, SPEC_LOCAL: RENDER_LOCAL // pixels}
                | {SPEC_PIXELS: pixels}
            )

        cats = [(pipeline(flags), CAT_GENERAL), (pipeline(flags | F_MAG), CAT_MAG)]
        if mat.n_bands:
            wide = (F_HEIGHT16 if mat.height16 else 0) | (F_ORM16 if mat.orm16 else 0)
            wide |= F_COLOR16 if mat.color16 else 0
            band = pipeline(flags | F_BAND | wide)
            cats += [(band, b) for b in range(mat.n_bands)]
        common = self.common | {"Lists": tgt.lists}
        self.dispatches: list[tuple[Pipeline, int, DescriptorSet]] = []
        for pipe, cat in cats:
            views = self._level_views(cat if cat < MAX_BANDS else 0)
            dset = k.allocate_set()
            k.write_set(dset, common | views | {"Band": (tgt.records, cat * REC_STRIDE, 32)})
            self.dispatches.append((pipe, cat, dset))
        self.classify_set = kit.classifier.allocate_set()
        kit.classifier.write_set(
            self.classify_set,
            {
                PARAMS_BINDING: slot.params,
                "AllSegments": tgt.seg_in,
                "Lists": tgt.lists,
                "Records": tgt.records,
                "Ranks": tgt.ranks,
            },
        )
        self._record_all()

    def prepare(self, scene: Scene) -> None:
        """The covered row segments into the segment list (when the camera changed), the
        classification's header, and whether to fill and to make the lists."""
        tgt, mat = self.tgt, self.mat
        if self._keys is None or self._keys[0] is not scene:  # (the same scene: its keys)
            self._keys = (scene, *self._stage_keys(scene))
        _, camera_in, split, listed, filled = self._keys
        if camera_in != tgt.segments_for:
            n = 0
            if scene.eye[1] > 0:  # (seen from below the quad shows nothing: background only)
                n = int(
                    segments(
                        homography(scene),
                        scene.width,
                        scene.height,
                        scene.tiling,
                        SEG_WIDTH,
                        1,
                        out=tgt.seg_origins,
                    )
                )  # (with `out`, the count)
            tgt.seg_head["n_all"] = n
            tgt.classify_groups[0] = -(-n // CLASSIFY_LOCAL)
            tgt.segments_for = camera_in
        head = tgt.seg_head
        head["split"], head["n_bands"], head["levels"] = split, max(mat.n_bands, 1), mat.levels
        self.lists = tgt.listed != listed
        self.fill = self.lists or tgt.filled != filled
        tgt.filled, tgt.listed = filled, listed
        # before the submit: the shader draws the quad over it; with --silhouette every frame
        # (a ray that leaves the texture range keeps the pixel, and which rays do depends on
        # more than the view)
        if self.host_background and (self.fill or scene.silhouette):
            self.draw_background(scene)

    def _stage_keys(self, scene: Scene) -> tuple[tuple, int, QuadLists, Fill]:
        """(segment-list inputs, split, lists key, fill key) of a scene for this frame."""
        mat, opt = self.mat, self.kit.options
        split = int(bool(opt.split_magnified)) | (2 if opt.split_bands and mat.n_bands else 0)
        # the lists: what classify.comp reads (the camera, the map sizes, the split and the
        # LOD threshold, which decides whether magnified segments are apart)
        sizes = tuple(mat.sizes.values())
        listed = QuadLists(scene_inputs("lists", scene), sizes, split, mat.n_bands, mat.levels)
        backdrop = scene_inputs("backdrop", scene) if self.host_background else None
        filled = Fill(None, listed, scene_inputs("fill", scene), backdrop)
        return scene_inputs("segments", scene), split, listed, filled

    def _record_work(self, cb: CommandBuffer, fill: bool, lists: bool) -> None:
        kit, tgt = self.kit, self.tgt
        vk = kit.ctx.vk
        compute = vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT
        bind = vk.VK_PIPELINE_BIND_POINT_COMPUTE
        read_write = vk.VK_ACCESS_SHADER_READ_BIT | vk.VK_ACCESS_SHADER_WRITE_BIT
        if fill:
            tgt.record_fill(cb, self.background, pixels=not self.host_background, records=lists)
        if fill and lists:
            # the dispatch lists (glsl/classify.comp): category and rank per segment, each
            # category's start and group count, the segments into their lists
            step = vk.VkMemoryBarrier(
                srcAccessMask=vk.VK_ACCESS_SHADER_WRITE_BIT, dstAccessMask=read_write
            )
            layout, groups = kit.classifier.layout, N_CATS * REC_STRIDE
            vk.vkCmdBindDescriptorSets(cb, bind, layout, 0, 1, [self.classify_set], 0, None)
            vk.vkCmdBindPipeline(cb, bind, kit.classify[PASS_COUNT])
            vk.vkCmdDispatchIndirect(cb, tgt.records.buffer, groups)
            pipeline_barrier(vk, cb, compute, compute, memory=[step])
            vk.vkCmdBindPipeline(cb, bind, kit.classify[PASS_FINALIZE])
            vk.vkCmdDispatch(cb, 1, 1, 1)
            pipeline_barrier(vk, cb, compute, compute, memory=[step])
            vk.vkCmdBindPipeline(cb, bind, kit.classify[PASS_SCATTER])
            vk.vkCmdDispatchIndirect(cb, tgt.records.buffer, groups)
            after_lists = vk.VkMemoryBarrier(
                srcAccessMask=vk.VK_ACCESS_SHADER_WRITE_BIT,
                dstAccessMask=vk.VK_ACCESS_INDIRECT_COMMAND_READ_BIT | read_write,
            )
            indirect = vk.VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT
            pipeline_barrier(vk, cb, compute, indirect | compute, memory=[after_lists])
        self._stamp(cb, 1)
        bound = None
        for pipeline, cat, dset in self.dispatches:  # general, magnified, the bands
            if pipeline is not bound:
                vk.vkCmdBindPipeline(cb, bind, pipeline)
                bound = pipeline
            vk.vkCmdBindDescriptorSets(cb, bind, kit.kernel.layout, 0, 1, [dset], 0, None)
            vk.vkCmdDispatchIndirect(cb, tgt.records.buffer, cat * REC_STRIDE)

    def _free_sets(self) -> None:
        for _, _, dset in self.dispatches:
            self.kit.kernel.free_set(dset)
        self.kit.classifier.free_set(self.classify_set)


class ShapeFrame(PreparedFrame):
    """The dispatches of glsl/shape.comp (a closed shape, spec §6), recorded for one
    (material, target, variant, slot): the buffers are filled with the background; a
    classification pass over the pixels whose rays can meet the shape's bounding sphere
    (`rect`: the group count, the origin and the row segments per row, written by prepare()
    for each camera; lavapipe runs every line of the shader for a pixel that misses, so the
    others are never dispatched) lists the row segments of 8 pixels that show the shape,
    magnified ones apart; each list is shaded by its own indirect dispatch (`tiles`: the
    dispatches with their segment counts, then the lists), the magnified one sampling the
    level-0 views (F_MAG, as the quad's magnified segments)."""

    kind = "shape"

    def __init__(self, kit: DeviceKit, mat: GpuMaterial, tgt: Target, slot: Slot, **kw) -> None:
        super().__init__(kit, mat, tgt, slot, **kw)
        ctx, vk, k = kit.ctx, kit.ctx.vk, kit.shape_kernel
        self.listed: tuple | None = None  # the `lists` inputs its segment lists were made for
        # ShapeRect (abi.SHAPE_RECT_DTYPE): the indirect dispatch and its first pixel
        usage = vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | vk.VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT
        self.rect = Buffer(ctx, SHAPE_RECT_DTYPE.itemsize, usage)
        self.rect_head = self.rect.array[: SHAPE_RECT_DTYPE.itemsize].view(SHAPE_RECT_DTYPE)
        self.rect_head[0] = 0
        flags = self.flags
        base = {SPEC_FLAGS: flags, SPEC_METHOD: kw["spec"][1], SPEC_SHAPE: self.shape}
        # (the pass's own small module: docs/performance.md §7, start-up)
        self.classify = k.pipeline_for(base | {SPEC_PASS: SHAPE_CLASSIFY}, spirv="shape_classify")
        # list 0: magnified tiles (F_MAG), list 1: the others; with split_magnified off every
        # tile is in list 1 (F_ONE_LIST) and the F_MAG variant is never made
        self.split = bool(kit.options.split_magnified)
        mag = base | {SPEC_FLAGS: flags | F_MAG, SPEC_PASS: SHAPE_SHADE}
        self.shade = [
            k.pipeline_for(mag) if self.split else None,
            k.pipeline_for(base | {SPEC_PASS: SHAPE_SHADE}),
        ]
        max_segs = -(-tgt.w // SHAPE_SEGMENT) * tgt.h
        head = SHAPE_TILES_HEAD_DTYPE.itemsize
        self.tiles = Buffer(ctx, head + 2 * 8 * max_segs, usage)
        self.tiles_head = self.tiles.array[:head].view(SHAPE_TILES_HEAD_DTYPE)
        views = self._level_views(0)  # (bound, unread: the kernel uses no band)
        self.dset = k.allocate_set()
        k.write_set(
            self.dset,
            self.common
            | {"ShapeRect": self.rect, "ShapeTiles": self.tiles}
            | {n: v for n, v in views.items() if n in k.binding_of},
        )
        self._record_all()

    def pack_kind(self, block: np.ndarray, scene: Scene) -> None:
        pack_shape(block, scene)
        if not self.split:
            block["flags"] |= F_ONE_LIST

    def prepare(self, scene: Scene) -> None:
        """The segment lists (in the frame's own buffer) are this frame's while the `lists`
        inputs stay the same; the fill while, besides, nothing else drew on the target. With
        both only the shading pass runs."""
        if self._keys is None or self._keys[0] is not scene:  # (the same scene: its keys)
            listed = scene_inputs("lists", scene)
            self._keys = (scene, listed, Fill(self.serial, listed))
        _, listed, filled = self._keys
        self.lists = self.listed != listed
        self.fill = self.lists or self.tgt.filled != filled
        self.tgt.filled = filled  # (a quad frame on this target refills)
        self.listed = listed
        if self.lists:
            self.aim(scene)
        if self.host_background:  # every frame: a ray through the shell keeps the pixel
            self.draw_background(scene)

    def aim(self, scene: Scene) -> None:
        """Point the dispatch at the pixels that can see the shape from this camera."""
        cam = camera(scene)
        x0, y0, x1, y1 = screen_rect(
            scene.eye,
            (cam.forward, cam.right, cam.up),
            cam.tan_half_fov,
            scene.width,
            scene.height,
            BOUNDING_RADIUS[scene.shape],
        )
        per_row, rows = -(-(x1 - x0) // SHAPE_SEGMENT), y1 - y0
        groups = -(-(per_row * rows) // _SHAPE_GROUP)
        self.rect_head["rect_groups"] = (groups, 1, 1, 0)
        self.rect_head["rect_origin"] = (x0, y0, per_row, rows)
        self.tiles_head["seg_dispatch"] = (0, 1, 1, 0)  # each list's dispatch and count

    def _record_work(self, cb: CommandBuffer, fill: bool, lists: bool) -> None:
        kit = self.kit
        vk = kit.ctx.vk
        bind = vk.VK_PIPELINE_BIND_POINT_COMPUTE
        compute = vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT
        if fill:
            self.tgt.record_fill(cb, self.background, pixels=not self.host_background)
        self._stamp(cb, 1)
        layout = kit.shape_kernel.layout
        vk.vkCmdBindDescriptorSets(cb, bind, layout, 0, 1, [self.dset], 0, None)
        if lists:
            vk.vkCmdBindPipeline(cb, bind, self.classify)
            vk.vkCmdDispatchIndirect(cb, self.rect.buffer, 0)
            after_lists = vk.VkMemoryBarrier(
                srcAccessMask=vk.VK_ACCESS_SHADER_WRITE_BIT,
                dstAccessMask=vk.VK_ACCESS_INDIRECT_COMMAND_READ_BIT
                | vk.VK_ACCESS_SHADER_READ_BIT
                | vk.VK_ACCESS_SHADER_WRITE_BIT,
            )
            indirect = vk.VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT
            pipeline_barrier(vk, cb, compute, indirect | compute, memory=[after_lists])
        for i, pipe in enumerate(self.shade):
            if pipe is None:  # (split_magnified off: list 0 stays empty)
                continue
            vk.vkCmdBindPipeline(cb, bind, pipe)
            vk.vkCmdDispatchIndirect(cb, self.tiles.buffer, 16 * i)

    def _free_sets(self) -> None:
        self.kit.shape_kernel.free_set(self.dset)
        self.rect.destroy()
        self.tiles.destroy()


FRAME_KINDS: dict[str, type[PreparedFrame]] = {"quad": QuadFrame}
"""Frame kind by Scene.shape; every shape not named is a closed shape (ShapeFrame)."""


def frame_kind(shape: str) -> type[PreparedFrame]:
    """The frame kind that draws a Scene.shape."""
    return FRAME_KINDS.get(shape, ShapeFrame)
