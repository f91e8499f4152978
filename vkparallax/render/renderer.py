"""The renderer: scene + material -> the compute kernel's dispatches -> pixels.

Per material the three textures are uploaded once (with their mip chains, and on CPU devices
single-level copies of every level); per image size a pixel buffer (host-visible: the shader
writes packed RGBA8 straight into the memory the host reads) and a segment list are made
once; per (material, size) descriptor sets (one per dispatch: general, magnified, one per LOD
band; docs/performance.md §4) and command buffers are recorded once and then resubmitted. A
frame writes the parameter block into mapped memory, submits, waits on the fence and copies
the pixels out (or hands out a view of them): nothing is allocated per frame."""

from __future__ import annotations

import functools
import itertools
import threading
import time
import weakref
from collections import OrderedDict
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Concatenate, ParamSpec, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

from ..camera import camera, homography
from ..environment.background import with_background
from ..environment.light import lit, uses_sun
from ..environment.prefilter import EnvStack
from ..errors import ClosedError, DeviceError, SceneError, UsageError
from ..hits import Hits
from ..passes import pass_layers
from ..scene import Scene, height_scale_of
from ..shapes import BOUNDING_RADIUS, SHAPE_IDS, screen_rect, shape_problem
from ..textures import Material, TextureData
from ..vk.context import Context
from ..vk.handles import CommandBuffer, Pipeline, QueryPool, Struct
from ..vk.kernel import ComputeKernel
from ..vk.resources import Buffer, Image, create_sampler, pipeline_barrier, upload_texture
from .abi import (
    CAT_GENERAL,
    CAT_MAG,
    CLASSIFY_LOCAL,
    F_BAND,
    F_BUMP,
    F_COLOR16,
    F_ENV_OCCLUSION,
    F_HEIGHT16,
    F_HOST_BACKGROUND,
    F_MAG,
    F_ORM16,
    F_PARALLAX,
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
    SHAPE_SHADE,
    SPEC_FLAGS,
    SPEC_LOCAL,
    SPEC_METHOD,
    SPEC_PASS,
    SPEC_PIXELS,
    SPEC_SHAPE,
)
from .fields import HeightFields
from .params import PARAMS_BINDING, PARAMS_DTYPE, pack, pack_shape, specialization
from .tiles import segments

SEGS_PER_GROUP = RENDER_LOCAL // SEG_WIDTH
"""Row segments per work group of glsl/render.comp (docs/performance.md)."""
_QUERIES = 4  # per slot: start, dispatch begin, dispatch end, end
_POLLS = 200  # fence polls (with a yield between) before a blocking wait (Context.wait)
_MAX_FRAMES = 24
_MAX_MATERIALS = 8
_MAX_OCCLUSION = 4
"""Height scales whose occlusion ORM texture a material keeps (Renderer._occlusion_orm)."""
_MAX_TARGETS = 4  # image sizes kept: a window being resized makes one per size it passes
SHAPE_SEGMENT = 8
"""glsl/shape.comp's row segment (8 pixels): the unit it classifies and shades."""
_SHAPE_FRAMES = itertools.count()
"""Serial numbers of ShapeFrames."""
_SHAPE_GROUP = 64
"""glsl/shape.comp's work-group size (classification: 64 segments; shading: 8 segments)."""
SLOTS = 2
"""Frames in flight at most (`Renderer.frames`): one renders while the other is read back."""


@dataclass
class FrameTiming:
    """GPU time from timestamp queries (None where unsupported): the whole command buffer
    (`gpu_ms`: background fill, dispatch and any copy) and the dispatch alone
    (`dispatch_ms`), and the host wall time of param write -> submit -> fence -> readback,
    all in milliseconds."""

    gpu_ms: float | None
    wall_ms: float
    dispatch_ms: float | None = None


def pairs_pixels(device_type: str) -> bool:
    """Whether render.comp shades two pixels per invocation where there is no march (the
    `Renderer.pair_pixels` default), by the device's VkPhysicalDeviceType (DeviceInfo.type).

    Only on a CPU device (lavapipe): there an invocation is a SIMD lane of an LLVM loop and a
    pair halves the per-invocation overhead; on a GPU it halves the threads a wave has to hide
    latency with, and on an H100 it made mode 0 and mode 2 dispatch 1.357 ms against 0.083 ms
    unpaired and pom 8..32's 0.084 ms (tools/figures/mode2_probe.py; docs/performance.md)."""
    return device_type == "cpu"


_ONE_CELL = TextureData("R8_UNORM", [np.zeros((1, 1, 1), np.uint8)])


def _env_key(scene: Scene) -> str:
    """What the environment texture of a pbr scene is kept under: its name, and whether its
    sun was taken out (`--sun auto`)."""
    return scene.environment + ("\0sun" if uses_sun(scene) else "")


def _field_fits(ctx: Context, w: int, h: int) -> bool:
    """Whether a w x h height field (16 bytes a cell) fits one storage-buffer binding."""
    return 16 * w * h <= ctx.properties.limits.maxStorageBufferRange


class _GpuMaterial:
    def __init__(self, ctx: Context, material: Material, fields: HeightFields, bands: bool) -> None:
        self.material = material  # keeps id(material) from being reused while cached
        lim = ctx.max_image_dim  # refused before any texel is made
        for k, (w, h) in material.map_sizes().items():
            if max(w, h) > lim:
                raise DeviceError(
                    f"cannot upload material {material.name}: its {k} map is {w}x{h} "
                    f"texels, more than the {lim} a side {ctx.info.name} takes"
                )
        self.source = material.texture_levels()  # (a map assigned later: another)
        levels = dict(self.source)
        # --shading pbr: the ORM map, mipmapped and with single levels as the other maps (a
        # material without one binds the renderer's 1x1 white instead)
        orm = material.orm_texture()
        if orm is not None:
            levels["orm"] = orm
        self.orm16 = orm is not None and orm.format == "R16G16B16A16_UNORM"
        # single-level textures (F_MAG: level 0; with `bands`, F_BAND: every level)
        self.images = {
            k: upload_texture(ctx, t.format, t.levels).with_single_levels(copies=bands)
            for k, t in levels.items()
        }
        self.sizes = {k: t.size for k, t in levels.items()}
        self.shared_lod = len(set(self.sizes.values())) == 1
        self.height16 = levels["height"].format == "R16_UNORM"
        self.color16 = levels["color"].format == "R16G16B16A16_UNORM"
        self.orm = self.images.get("orm")
        self.orm_size = (1, 1) if orm is None else orm.size
        # LOD bands (glsl/classify.comp): one per level of the largest map where the three
        # maps have one size (one LOD for all three), else band 0 only (every map's LOD < 1)
        self.levels = max(len(t.levels) for t in levels.values())
        self.n_bands = (min(self.levels, MAX_BANDS) if self.shared_lod else 1) if bands else 0
        # the height map as bilinear cells + max-mip (cone, exact), shared by content; a
        # field over the device's storage-buffer range (lavapipe: 128 MB = 8 M texels)
        # cannot be bound: a one-cell stand-in is, and cone/exact are refused (_frame)
        self.fields = fields
        # --shading pbr with environment occlusion: the ORM texture with the visibility in
        # its alpha, per height scale (Renderer._occlusion_orm)
        self.occlusion: dict[float, Image] = {}
        fits = _field_fits(ctx, *self.sizes["height"])
        self.field = fields.acquire(levels["height"] if fits else _ONE_CELL)

    def destroy(self) -> None:
        for img in [*self.images.values(), *self.occlusion.values()]:
            img.destroy()
        self.occlusion.clear()
        if self.field is not None:
            self.fields.release(self.field)
            self.field = None


def _orm_views(mat: _GpuMaterial, orm: Image | None) -> tuple[Image | None, dict]:
    """(the ORM texture a frame binds, the material's textures with it): the material's
    own, or `orm` (with environment occlusion: the visibility in its alpha)."""
    if orm is None:
        return mat.orm, mat.images
    return orm, mat.images | {"orm": orm}


class _Target:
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
        self.seg_in = Buffer(ctx, 16 + max_segs * 8, storage)
        words = self.seg_in.array.view(np.int32)
        self.seg_header = words[:4]
        self.seg_origins = words[4 : 4 + 2 * max_segs].reshape(max_segs, 2)
        self.lists = Buffer(ctx, max(16, max_segs * 8), storage)
        self.ranks = Buffer(ctx, max(16, max_segs * 4), storage)
        self.records = Buffer(
            ctx,
            N_CATS * REC_STRIDE + 16,
            vk.VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT | storage | vk.VK_BUFFER_USAGE_TRANSFER_DST_BIT,
        )
        self.classify_groups = self.records.array.view(np.uint32)[N_CATS * REC_STRIDE // 4 :]
        self.classify_groups[:] = (0, 1, 1, 0)
        self.tiles_view: tuple | None = None  # the camera the segment list was made for
        # (view, background, texture sizes) the buffers were last filled for: the shader
        # writes only pixels on the quad, so the pixels off it are filled with the background
        # only when this changes.
        self.filled: tuple | None = None
        # what the quad's dispatch lists (glsl/classify.comp, in this target's buffers) were
        # last made for: another frame's fill (a shape's, another background's) keeps them
        self.listed: tuple | None = None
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
        words = self.records.array.view(np.uint32)[cat * REC_STRIDE // 4 :]
        return int(words[4]), int(words[5]), int(words[6])

    def lists_of(self) -> dict[int, NDArray[np.int32]]:
        """Each non-empty category's list of segment origins ((N, 2) int32 copies)."""
        seg = self.lists.array.view(np.int32).reshape(-1, 2)
        out = {}
        for cat in range(N_CATS):
            _, start, count = self.record(cat)
            if count:
                out[cat] = seg[start : start + count].copy()
        return out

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


class _Slot:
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
        self.query_pool, self.first_query = query_pool, _QUERIES * index
        self.packed: tuple | None = None  # (scene, frame) whose parameters are in the block
        self.pending: AnyFrame | None = None  # submitted, not yet waited for
        self.submitted_at = 0.0


class _FrameViews:
    """What presenters read of a prepared frame, the same for the quad's and a shape's:
    needs `tgt` (the target) and `slot`."""

    tgt: _Target
    slot: _Slot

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

    drawn: tuple[tuple, np.ndarray] | None = None  # (view, its environment background pixels)
    host_background: bool = False
    # Whether the next submission fills the target with the background (`fill`) and makes
    # the dispatch lists (`lists`, only with the fill): prepare() decides both. The lists
    # depend on the view and what the classification reads, the fill also on who drew on
    # the target last, so a frame that follows another scene's on its target with the same
    # view fills it again but keeps its lists.
    fill: bool = True
    lists: bool = True

    def draw_background(self, scene: Scene) -> None:
        """--background environment: write the environment background into the target's
        pixels before the submit (the shader draws the surface over it); the image is kept
        for the view it was drawn for."""
        from ..environment.background import background_rgba8

        view = (scene.eye, scene.target, scene.fov, scene.width, scene.height)
        view += (scene.environment, scene.environment_rotation, scene.environment_intensity)
        view += (scene.exposure, scene.tonemap, scene.transparent)
        if self.drawn is None or self.drawn[0] != view:
            self.drawn = (view, background_rgba8(scene))
        self.tgt.rgba()[...] = self.drawn[1]

    def _record_all(self, r: Renderer) -> None:
        """Record the frame's three command buffers, keyed (fill, lists): with the background
        fill and the classification (the first submission, or the view changed), with the
        fill alone (another frame drew on the target since, the lists are still this
        frame's) and with neither."""
        vk = r.ctx.vk
        self.fill = self.lists = True
        self.cbs: dict[tuple[bool, bool], CommandBuffer] = {}
        self.submits: dict[tuple[bool, bool], Struct] = {}
        self._keep: list = []
        for key in ((True, True), (True, False), (False, False)):
            cb = self.cbs[key] = r.ctx.allocate_command_buffer(owned=False)  # see destroy()
            self._record(r, cb, *key)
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

    def _record(self, r: Renderer, cb: CommandBuffer, fill: bool, lists: bool) -> None:
        vk = r.ctx.vk
        vk.vkBeginCommandBuffer(cb, vk.VkCommandBufferBeginInfo())
        r.record_compute(cb, cast("AnyFrame", self), fill=fill, lists=lists)  # (a subclass)
        host = vk.VkMemoryBarrier(
            srcAccessMask=vk.VK_ACCESS_SHADER_WRITE_BIT, dstAccessMask=vk.VK_ACCESS_HOST_READ_BIT
        )
        pipeline_barrier(
            vk,
            cb,
            vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
            vk.VK_PIPELINE_STAGE_HOST_BIT,
            memory=[host],
        )
        vk.vkEndCommandBuffer(cb)

    def _free_command_buffers(self, r: Renderer) -> None:
        for cb in self.cbs.values():
            r.ctx.vk.vkFreeCommandBuffers(r.ctx.device, r.ctx.command_pool, 1, [cb])


class PreparedFrame(_FrameViews):
    """A frame `Renderer.prepare` made ready to record (`Renderer.record_compute`), for
    presenters that record their own command buffers. Made by the Renderer only, reused for
    the same (material, size, variant, background, slot) and valid until the Renderer drops
    or closes it; its API is `image`, `width`, `height`, `slot_index` and `fill`. Inside: the
    dispatches (pipeline, category, descriptor set) and two command buffers (with and without
    the background fill and classification) recorded for one (material, target, slot)."""

    def __init__(
        self,
        r: Renderer,
        mat: _GpuMaterial,
        tgt: _Target,
        spec: tuple[int, int],
        background: tuple[float, float, float],
        slot: _Slot,
        env: tuple[Image, int] | None = None,
        host_background: bool = False,
        orm: Image | None = None,
    ) -> None:
        k = r.kernel
        self.mat, self.tgt, self.background, self.slot = mat, tgt, background, slot
        # (environment occlusion: `orm`, the ORM texture with the visibility in its alpha)
        self.orm, images = _orm_views(mat, orm)
        self.orm_size = mat.orm_size if orm is None else (orm.width, orm.height)
        # --background environment: the host writes the pixels off the surface (prepare)
        self.host_background = host_background
        self.env_levels = 0 if env is None else env[1]
        flags = spec[0] | (F_SHARED_LOD if mat.shared_lod else 0)
        flags |= F_RADIANCE if tgt.radiance else 0
        flags |= F_PASSES if tgt.passes else 0
        # two pixels per invocation without a march (shared quad LOD and fixed cost), one with
        pixels = r.pixels_per_invocation(flags)

        def pipeline(f: int) -> Pipeline:
            return k.pipeline_for(
                {SPEC_FLAGS: f, SPEC_METHOD: spec[1], SPEC_LOCAL: RENDER_LOCAL // pixels}
                | {SPEC_PIXELS: pixels}
            )

        # (pipeline, category, descriptor set) per dispatch: the general (mipmapped) path,
        # the magnified segments (F_MAG), one per LOD band (F_BAND; only the views differ)
        cats = [(pipeline(flags), CAT_GENERAL), (pipeline(flags | F_MAG), CAT_MAG)]
        if mat.n_bands:
            wide = (F_HEIGHT16 if mat.height16 else 0) | (F_ORM16 if mat.orm16 else 0)
            wide |= F_COLOR16 if mat.color16 else 0
            band = pipeline(flags | F_BAND | wide)
            cats += [(band, b) for b in range(mat.n_bands)]
        common = {
            PARAMS_BINDING: slot.params,
            "color_map": (mat.images["color"], r.sampler),
            "normal_map": (mat.images["normal"], r.sampler),
            "height_map": (mat.images["height"], r.sampler),
            "Pixels": tgt.pixels,
            "Aux": tgt.aux_pixels,
            "Lists": tgt.lists,
            "HeightCells": mat.field.cells,
            "MaxMip": mat.field.nodes,
            "env_map": (r.blank_float if env is None else env[0], r.sampler),
            "dfg_lut": (r.dfg_image() if spec[0] & F_PBR else r.blank_float, r.sampler),
            "orm_map": (r.white if self.orm is None else self.orm, r.sampler),
            "Radiance": tgt.radiance_pixels,
            "Passes": tgt.pass_pixels,
        }
        self.dispatches = []
        for pipe, cat in cats:
            b = cat if cat < MAX_BANDS else 0
            views = {}
            for name, img in images.items():  # levels b and b + 1 (clamped per map)
                top = len(img.single) - 1
                views[f"{name}_lo"] = (img.single[min(b, top)], r.sampler)
                views[f"{name}_hi"] = (img.single[min(b + 1, top)], r.sampler)
            if self.orm is None:
                views |= {"orm_lo": (r.white, r.sampler), "orm_hi": (r.white, r.sampler)}
            dset = k.allocate_set()
            k.write_set(dset, common | views | {"Band": (tgt.records, cat * REC_STRIDE, 32)})
            self.dispatches.append((pipe, cat, dset))
        self.classify_set = r.classifier.allocate_set()
        r.classifier.write_set(
            self.classify_set,
            {
                PARAMS_BINDING: slot.params,
                "AllSegments": tgt.seg_in,
                "Lists": tgt.lists,
                "Records": tgt.records,
                "Ranks": tgt.ranks,
            },
        )
        # this submission fills the background and makes the dispatch lists first (prepare)
        self._record_all(r)

    def destroy(self, r: Renderer) -> None:
        self._free_command_buffers(r)
        for _, _, dset in self.dispatches:
            r.kernel.free_set(dset)
        r.classifier.free_set(self.classify_set)


class ShapeFrame(_FrameViews):
    """The dispatches of glsl/shape.comp (a closed shape, spec §6) and their command buffer,
    recorded for one (material, target, variant, slot): the buffers are filled with the
    background; a classification pass over the pixels whose rays can meet the shape's
    bounding sphere (`rect`: the group count, the origin and the row segments per row,
    written by prepare() for each camera; lavapipe runs every line of the shader for a pixel
    that misses, so the others are never dispatched) lists the row segments of 8 pixels that
    show the shape, magnified ones apart; each list is shaded by its own indirect dispatch
    (`tiles`: the dispatches with their segment counts, then the lists), the magnified one sampling
    the level-0 views (F_MAG, as the quad's magnified segments)."""

    def __init__(
        self,
        r: Renderer,
        mat: _GpuMaterial,
        tgt: _Target,
        spec: tuple[int, int, int],
        background: tuple[float, float, float],
        slot: _Slot,
        env: tuple[Image, int] | None = None,
        host_background: bool = False,
        orm: Image | None = None,
    ) -> None:
        ctx, vk, k = r.ctx, r.ctx.vk, r.shape_kernel
        self.mat, self.tgt, self.slot = mat, tgt, slot
        self.orm, images = _orm_views(mat, orm)  # (as PreparedFrame's)
        self.orm_size = mat.orm_size if orm is None else (orm.width, orm.height)
        self.serial = next(_SHAPE_FRAMES)  # (its fill's key: an id() can be reused)
        self.listed: tuple | None = None  # what its segment lists (`tiles`) were made for
        # --background environment: the host writes every pixel before each submit (prepare)
        self.host_background = host_background
        self.env_levels = 0 if env is None else env[1]  # (pbr: as PreparedFrame's)
        # (gx, gy, 1, 0): the indirect dispatch; (x0, y0, 0, 0): its first pixel
        usage = vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | vk.VK_BUFFER_USAGE_INDIRECT_BUFFER_BIT
        self.rect = Buffer(ctx, 32, usage)
        self.rect_words = self.rect.array.view(np.uint32)
        self.rect_words[:] = 0
        flags = spec[0] | (F_SHARED_LOD if mat.shared_lod else 0)
        flags |= F_RADIANCE if tgt.radiance else 0
        flags |= F_PASSES if tgt.passes else 0
        base = {SPEC_FLAGS: flags, SPEC_METHOD: spec[1], SPEC_SHAPE: spec[2]}
        self.classify = k.pipeline_for(base | {SPEC_PASS: SHAPE_CLASSIFY})
        self.shade = [  # list 0: magnified tiles (F_MAG), list 1: the others
            k.pipeline_for(base | {SPEC_FLAGS: flags | F_MAG, SPEC_PASS: SHAPE_SHADE}),
            k.pipeline_for(base | {SPEC_PASS: SHAPE_SHADE}),
        ]
        max_segs = -(-tgt.w // SHAPE_SEGMENT) * tgt.h
        self.tiles = Buffer(ctx, 32 + 2 * 8 * max_segs, usage)
        self.tile_words = self.tiles.array.view(np.uint32)
        views = {}
        for name, img in images.items():  # (bound, unread: the kernel uses no band)
            views[f"{name}_lo"] = (img.single[0], r.sampler)
            views[f"{name}_hi"] = (img.single[min(1, len(img.single) - 1)], r.sampler)
        if self.orm is None:
            views |= {"orm_lo": (r.white, r.sampler), "orm_hi": (r.white, r.sampler)}
        self.dset = k.allocate_set()
        k.write_set(
            self.dset,
            {
                PARAMS_BINDING: slot.params,
                "color_map": (mat.images["color"], r.sampler),
                "normal_map": (mat.images["normal"], r.sampler),
                "height_map": (mat.images["height"], r.sampler),
                "Pixels": tgt.pixels,
                "Aux": tgt.aux_pixels,
                "HeightCells": mat.field.cells,
                "MaxMip": mat.field.nodes,
                "ShapeRect": self.rect,
                "ShapeTiles": self.tiles,
                "env_map": (r.blank_float if env is None else env[0], r.sampler),
                "dfg_lut": (r.dfg_image() if spec[0] & F_PBR else r.blank_float, r.sampler),
                "orm_map": (r.white if self.orm is None else self.orm, r.sampler),
                "Radiance": tgt.radiance_pixels,
                "Passes": tgt.pass_pixels,
            }
            | {n: v for n, v in views.items() if n in k.binding_of},
        )
        self.background = background
        self._record_all(r)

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
        self.rect_words[:] = (groups, 1, 1, 0, x0, y0, per_row, rows)
        self.tile_words[:8] = (0, 1, 1, 0, 0, 1, 1, 0)  # the lists' dispatches and counts

    def destroy(self, r: Renderer) -> None:
        self._free_command_buffers(r)
        r.shape_kernel.free_set(self.dset)
        self.rect.destroy()
        self.tiles.destroy()


AnyFrame = PreparedFrame | ShapeFrame
"""What prepare() gives: the quad's frame or a closed shape's."""


_P = ParamSpec("_P")
_R = TypeVar("_R")


def _guarded(
    method: Callable[Concatenate[Renderer, _P], _R],
) -> Callable[Concatenate[Renderer, _P], _R]:
    """A public Renderer method: ClosedError after close(), and one call at a time (the
    Renderer's lock: calls from several threads run one after the other)."""

    @functools.wraps(method)
    def call(self: Renderer, /, *args: _P.args, **kwargs: _P.kwargs) -> _R:
        with self._lock:
            self._check_open()
            return method(self, *args, **kwargs)

    return call


class Renderer:
    """Render scenes on one Vulkan device. A context manager; `close()` frees everything.

    >>> with Renderer() as r:
    ...     rgba = r.render(Scene(), load_material("bricks"))   # (H, W, 4) uint8

    After `close()` every method (render, frames, render_hits, prepare, gpu_time_ms...)
    raises ClosedError. Thread-safe by serialising: a lock lets one call at a time use the
    device, so calls from several threads wait for each other (a `frames()` iteration holds
    it until the iteration ends or is closed: another thread's render waits for the whole
    sequence). A Material's arrays are frozen (read-only) once it is made, so what was
    uploaded is what the Material holds; assigning a new map makes the next render upload it.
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
        self._lock = threading.RLock()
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
        # a descriptor set per dispatch of a frame: general, F_MAG, up to MAX_BANDS bands
        sets = SLOTS * _MAX_FRAMES * (MAX_BANDS + 2) + 8
        self.kernel = ComputeKernel(ctx, "render", max_sets=sets)
        self.shape_kernel = ComputeKernel(ctx, "shape", max_sets=SLOTS * _MAX_FRAMES + 8)
        self.classifier = ComputeKernel(ctx, "classify", max_sets=SLOTS * _MAX_FRAMES + 8)
        self._classify = {
            p: self.classifier.pipeline_for({SPEC_PASS: p})
            for p in (PASS_COUNT, PASS_FINALIZE, PASS_SCATTER)
        }
        self.sampler = create_sampler(ctx)
        self.fields = HeightFields(ctx)
        self.query_pool = None
        if ctx.info.timestamps and ctx.timestamp_bits > 0:
            self.query_pool = vk.vkCreateQueryPool(
                ctx.device,
                vk.VkQueryPoolCreateInfo(
                    queryType=vk.VK_QUERY_TYPE_TIMESTAMP, queryCount=_QUERIES * SLOTS
                ),
                None,
            )
            pool, dev = self.query_pool, ctx.device
            ctx.own(lambda: vk.vkDestroyQueryPool(dev, pool, None))
            self._stamps = vk.ffi.new(f"uint64_t[{_QUERIES}]")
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
        self._targets: dict[tuple, _Target] = {}  # (w, h, aux, slot[, "radiance"])
        self._frames: OrderedDict[tuple, PreparedFrame] = OrderedDict()
        self.last_timing: FrameTiming | None = None
        # On a CPU device (lavapipe) the magnified row segments get their own dispatch that
        # samples the level-0 views (F_MAG), and the segments within one LOD band theirs that
        # blend two single-level textures (F_BAND; a copy of every mip level is made for it);
        # a GPU's texture units gain nothing from either.
        self.split_magnified = ctx.info.type == "cpu"
        self.split_bands = ctx.info.type == "cpu"
        self.pair_pixels = pairs_pixels(ctx.info.type)  # pixels_per_invocation
        # --shading pbr: 1x1 stand-ins for lab frames and materials without an ORM map, the
        # split-sum table (made on first use) and the environments' stacks by cache key
        self.white = upload_texture(ctx, "R8G8B8A8_UNORM", [np.full((1, 1, 4), 255, np.uint8)])
        self.blank_float = upload_texture(
            ctx, "R32G32B32A32_SFLOAT", [np.zeros((1, 1, 4), np.float32)]
        )
        self._dfg: Image | None = None
        self._envs: OrderedDict[str, tuple[Image, int]] = OrderedDict()
        self._env_stacks: dict[str, EnvStack] = {}  # (by the same key as _envs)

    def dfg_image(self) -> Image:
        """The split-sum DFG table as a texture (environment/dfg.py), uploaded once."""
        if self._dfg is None:
            from ..environment import dfg_table

            texels = np.rint(dfg_table() * 255).astype(np.uint8)  # (8-bit values: exact)
            self._dfg = upload_texture(self.ctx, "R8G8B8A8_UNORM", [texels])
        return self._dfg

    def _occlusion_orm(self, mat: _GpuMaterial, height_scale: float) -> Image:
        """The material's ORM texture with the relief's visibility of the environment at
        this height scale in its alpha (textures/occlusion.py; the horizons made on the
        device once per height map), made on first use; a few height scales are kept per
        material, the least recently used dropped with the frames that bind it."""
        hit = mat.occlusion.pop(height_scale, None)
        if hit is None:
            from ..textures.occlusion import orm_with_sky, visibility

            sky = visibility(self.fields.horizon_slopes(mat.field), height_scale)
            tex = orm_with_sky(mat.material.orm_texture(), sky)
            img = upload_texture(self.ctx, tex.format, tex.levels)
            hit = img.with_single_levels(copies=self.split_bands)
            while len(mat.occlusion) >= _MAX_OCCLUSION:
                old = mat.occlusion.pop(next(iter(mat.occlusion)))
                for k in [k for k, f in self._frames.items() if f.orm is old]:
                    self._frames.pop(k).destroy(self)
                old.destroy()
        mat.occlusion[height_scale] = hit  # (last: the most recently used)
        return hit

    def _environment(self, scene: Scene) -> tuple[Image, int] | None:
        """(texture, specular layers) of a pbr scene's environment, or None (lab, or none);
        under `--sun auto` the environment without its sun (environment/sun.py)."""
        if not scene.shading_model.lights_with_environment(scene):
            return None
        from ..environment import ENV_LEVELS, environment_stack, rgb9e5

        name = _env_key(scene)
        hit = self._envs.get(name)
        if hit is None:
            stack = environment_stack(scene.environment, sun=uses_sun(scene))
            texels = rgb9e5.pack(stack.texels[..., :3])  # (exact: the stack is rounded to it)
            img = upload_texture(self.ctx, "E5B9G9R9_UFLOAT_PACK32", [texels])
            hit = self._envs[name] = (img, ENV_LEVELS)
            self._env_stacks[name] = stack
            while len(self._envs) > _MAX_MATERIALS:
                key = next(iter(self._envs))
                for k in [k for k in self._frames if k[-2] == key]:  # (its environment)
                    self._frames.pop(k).destroy(self)
                self._envs.pop(key)[0].destroy()
                self._env_stacks.pop(key, None)
        return hit

    def pixels_per_invocation(self, flags: int) -> int:
        """Pixels per render.comp invocation for a variant (measured: docs/performance.md)."""
        return 2 if self.pair_pixels and not flags & F_PARALLAX else 1

    # -- lifetime --------------------------------------------------------------------------
    def close(self) -> None:
        """Wait for the device and destroy every Vulkan object (idempotent)."""
        with self._lock:
            self._finalizer()

    def _check_open(self) -> None:
        if not self._finalizer.alive:
            raise ClosedError("Renderer is closed: make a new one (close() freed its device)")

    def __enter__(self) -> Renderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def device_name(self) -> str:
        return self.ctx.info.name

    # -- rendering ---------------------------------------------------------------------------
    @_guarded
    def render(
        self, scene: Scene, material: Material, *, out: NDArray[np.uint8] | None = None
    ) -> NDArray[np.uint8]:
        """The frame as (H, W, 4) uint8 RGBA: a fresh array, or written into `out` (a
        C-contiguous (H, W, 4) uint8 array the caller keeps, e.g. one per size in a loop),
        which is returned. `last_timing.wall_ms` includes the copy."""
        t0 = time.perf_counter()
        frame = self._run(scene, material, aux=False)
        image = self._pixels(frame, out)
        self.last_timing.wall_ms = (time.perf_counter() - t0) * 1e3
        return image

    @_guarded
    def render_view(self, scene: Scene, material: Material) -> NDArray[np.uint8]:
        """The frame as a read-only (H, W, 4) uint8 view of the mapped pixel buffer: no copy
        at all, valid until the next frame of this size is rendered (copy it to keep it)."""
        t0 = time.perf_counter()
        frame = self._run(scene, material, aux=False)
        view = frame.tgt.rgba().view()
        view.flags.writeable = False
        self.last_timing.wall_ms = (time.perf_counter() - t0) * 1e3
        return view

    @_guarded
    def render_hits(
        self, scene: Scene, material: Material, *, radiance: bool = False, passes: bool = False
    ) -> Hits:
        """The frame plus the hit's texture coordinates and depth per pixel; with `radiance`
        also the linear radiance, with `passes` the render passes (Hits.radiance, Hits.passes:
        see vkparallax.hits)."""
        t0 = time.perf_counter()
        frame = self._run(scene, material, aux=True, radiance=radiance, passes=passes)
        t = frame.tgt
        image = self._pixels(frame)
        aux = t.aux_pixels.array.view(np.float32).reshape(t.h, t.w, 4).copy()
        mask = aux[..., 3] > 0
        uv = np.where(mask[..., None], aux[..., :2], np.nan).astype(np.float32)
        depth = np.where(mask, aux[..., 2], np.nan).astype(np.float32)
        taps = np.where(mask, aux[..., 3] - 1.0, 0.0).astype(np.int32)
        rad = None
        if radiance:
            rad = t.radiance_pixels.array.view(np.float32).reshape(t.h, t.w, 4).copy()
            rad = with_background(rad, scene)
        layers = None
        if passes:
            raw = t.pass_pixels.array.view(np.float32).reshape(t.h, t.w, 8)
            layers = pass_layers(raw, depth, mask)
        self.last_timing.wall_ms = (time.perf_counter() - t0) * 1e3
        return Hits(
            image=image, uv=uv, depth=depth, mask=mask, taps=taps, radiance=rad, passes=layers
        )

    def frames(self, scenes: Iterable[Scene], material: Material) -> Iterator[NDArray[np.uint8]]:
        """Render a sequence (e.g. an animate Timeline): yields each frame as a fresh (H, W, 4)
        uint8 array, in order, with the next frame already rendering on the device while the
        caller handles this one (SLOTS in flight). `last_timing` is the yielded frame's."""
        with self._lock:
            self._check_open()
            yield from self._pipelined(scenes, material)

    def _pipelined(
        self, scenes: Iterable[Scene], material: Material
    ) -> Iterator[NDArray[np.uint8]]:
        pending: list[tuple[PreparedFrame, float]] = []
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
                if self._finalizer.alive:  # (not after close(): nothing is left to wait for)
                    self._wait(frame)

    def _collect(self, frame: AnyFrame, t0: float) -> NDArray[np.uint8]:
        self._wait(frame)
        image = self._pixels(frame)
        self.last_timing.wall_ms = (time.perf_counter() - t0) * 1e3
        return image

    def _pixels(self, frame: AnyFrame, out: NDArray[np.uint8] | None = None) -> NDArray[np.uint8]:
        src = frame.tgt.rgba()
        if out is None:
            return src.copy()
        if not isinstance(out, np.ndarray):
            raise UsageError(
                f"render(out=...): expected a C-contiguous {src.shape} uint8 array, got "
                f"{type(out).__name__}"
            )
        if out.shape != src.shape or out.dtype != np.uint8 or not out.flags.c_contiguous:
            raise UsageError(
                f"render(out=...): expected a C-contiguous {src.shape} uint8 array, got "
                f"{out.shape} {out.dtype}"
            )
        if not out.flags.writeable:
            raise UsageError(
                "render(out=...): the array is read-only (expected a writeable array; "
                "out.flags.writeable is False)"
            )
        np.copyto(out, src)
        return out

    def _slot(self, index: int) -> _Slot:
        slot = self._slots[index]
        if slot is None:
            slot = self._slots[index] = _Slot(self.ctx, index, self.query_pool, self._params_usage)
        return slot

    @_guarded
    def prepare(
        self,
        scene: Scene,
        material: Material,
        *,
        aux: bool = False,
        slot: int = 0,
        radiance: bool = False,
        passes: bool = False,
    ) -> AnyFrame:
        """Get (or build) the frame for this material, size, variant and slot, write the scene
        into the slot's parameter block and the covered row segments into the segment list.
        For presenters that record their own command buffers: see `record_compute`."""
        if not isinstance(scene, Scene):
            raise SceneError(f"bad scene {type(scene).__name__}: expected a vkparallax.Scene")
        if not isinstance(material, Material):
            raise SceneError(
                f"bad material {type(material).__name__}: expected a vkparallax.textures."
                "Material (load_material, material_from_files)"
            )
        hs = height_scale_of(scene, material)
        problem = shape_problem(
            scene.shape, tiling=scene.tiling, silhouette=scene.silhouette, height_scale=hs
        )
        if problem:  # (the material's height scale: the scene's own is checked by Scene)
            raise SceneError(problem)
        frame = self._frame(scene, material, aux, self._slot(slot), radiance, passes)
        s = frame.slot
        if s.pending is not None:
            raise RuntimeError(f"Renderer: slot {slot} still has a frame in flight")
        field = frame.mat.field
        if scene.method == "cone" and scene.parallax:
            self.fields.ensure_cones(field)  # once per height map, on first use
        # A frame repeated with the same scene rewrites nothing (host overhead per frame).
        key = (scene, frame)  # the frame stands for material, size, variant, slot
        if s.packed is None or s.packed[0] != scene or s.packed[1] is not frame:
            shaded = lit(scene)  # (--sun auto: the light is the environment's sun)
            pack(
                s.block,
                shaded,
                height_scale=hs,
                sizes=frame.mat.sizes | {"orm": frame.orm_size},
                max_lod=16.0,
                aux=aux,
                mip_levels=field.levels,
                material=material,
                env=self._env_stacks.get(_env_key(scene)) if frame.env_levels else None,
            )
            if isinstance(frame, ShapeFrame):
                pack_shape(s.block, shaded)
            if frame.host_background:  # (a miss written by the shader keeps the host's pixel)
                s.block["flags"] |= F_HOST_BACKGROUND
            s.packed = key
        if isinstance(frame, ShapeFrame):
            # The segment lists (in the frame's own buffer) are this frame's while the view
            # and what the classification reads stay the same; the fill while, besides,
            # nothing else drew on the target. With both only the shading pass runs.
            listed = (scene.eye, scene.target, scene.fov, scene.tiling, scene.lod_threshold)
            filled = ("shape", frame.serial, listed)
            frame.lists = frame.listed != listed
            frame.fill = frame.lists or frame.tgt.filled != filled
            frame.tgt.filled = filled  # (a quad frame on this target refills)
            frame.listed = listed
            if frame.lists:
                frame.aim(scene)
            if frame.host_background:  # every frame: a ray through the shell keeps the pixel
                frame.draw_background(scene)
            return frame
        tgt = frame.tgt
        view = (scene.eye, scene.target, scene.fov, scene.tiling)
        if view != tgt.tiles_view:
            n = 0
            if scene.eye[1] > 0:  # (seen from below the quad shows nothing: background only)
                m = homography(scene)
                n = segments(
                    m, scene.width, scene.height, scene.tiling, SEG_WIDTH, 1, out=tgt.seg_origins
                )
            tgt.seg_header[0] = n
            tgt.classify_groups[0] = -(-n // CLASSIFY_LOCAL)
            tgt.tiles_view = view
        mat = frame.mat
        split = int(self.split_magnified) | (2 if self.split_bands and mat.n_bands else 0)
        tgt.seg_header[1:] = (split, max(mat.n_bands, 1), mat.levels)
        # the lists: what classify.comp reads (the camera, the map sizes, the split and the
        # LOD threshold, which decides whether magnified segments are apart)
        listed = (view, tuple(mat.sizes.values()), split, mat.n_bands, mat.levels)
        listed += (scene.lod_threshold,)
        filled: tuple = (listed, scene.background)
        if frame.host_background:
            filled += (scene.width, scene.height, scene.environment, scene.environment_rotation)
            filled += (scene.environment_intensity, scene.exposure, scene.tonemap)
            filled += (scene.transparent,)
        frame.lists = tgt.listed != listed
        frame.fill = frame.lists or tgt.filled != filled
        tgt.filled, tgt.listed = filled, listed
        # before the submit: the shader draws the quad over it; with --silhouette every frame
        # (a ray that leaves the texture range keeps the pixel, and which rays do depends on
        # more than the view)
        if frame.host_background and (frame.fill or scene.silhouette):
            frame.draw_background(scene)
        return frame

    @_guarded
    def record_compute(
        self,
        cb: CommandBuffer,
        frame: AnyFrame,
        *,
        fill: bool | None = None,
        lists: bool | None = None,
        to_image: bool = False,
    ) -> tuple[int, int, int] | None:
        """Record the frame into `cb`: fill the pixel buffer(s) with the background (when
        `fill`, default: whether prepare() found it needed), then the indirect dispatch over
        the segment list, with timestamps (the slot's queries: start, dispatch begin, dispatch
        end, end). Afterwards the shader's writes are pending: the caller adds its barrier.
        With `to_image` the pixels are then copied into `frame.image` (for presenters), and
        (layout, access, stage) of that copy is returned for the caller's barrier. The
        background is recorded: frames are keyed by background."""
        vk, tgt = self.ctx.vk, frame.tgt
        fill = frame.fill if fill is None else fill
        lists = fill and (frame.lists if lists is None else lists)
        q, pool = frame.slot.first_query, self.query_pool
        if pool is not None:
            vk.vkCmdResetQueryPool(cb, pool, q, _QUERIES)
            vk.vkCmdWriteTimestamp(cb, vk.VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, pool, q)
        compute = vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT
        transfer = vk.VK_PIPELINE_STAGE_TRANSFER_BIT
        bind = vk.VK_PIPELINE_BIND_POINT_COMPUTE
        read_write = vk.VK_ACCESS_SHADER_READ_BIT | vk.VK_ACCESS_SHADER_WRITE_BIT
        if isinstance(frame, ShapeFrame):  # the background, the shape's segments, the shading
            if fill:
                self._fill(cb, frame.tgt, frame.background, pixels=not frame.host_background)
                barrier = vk.VkMemoryBarrier(
                    srcAccessMask=vk.VK_ACCESS_TRANSFER_WRITE_BIT, dstAccessMask=read_write
                )
                pipeline_barrier(vk, cb, transfer, compute, memory=[barrier])
            if pool is not None:
                vk.vkCmdWriteTimestamp(cb, compute, pool, q + 1)
            layout = self.shape_kernel.layout
            vk.vkCmdBindDescriptorSets(cb, bind, layout, 0, 1, [frame.dset], 0, None)
            if lists:
                vk.vkCmdBindPipeline(cb, bind, frame.classify)
                vk.vkCmdDispatchIndirect(cb, frame.rect.buffer, 0)
                listed = vk.VkMemoryBarrier(
                    srcAccessMask=vk.VK_ACCESS_SHADER_WRITE_BIT,
                    dstAccessMask=vk.VK_ACCESS_INDIRECT_COMMAND_READ_BIT | read_write,
                )
                indirect = vk.VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT
                pipeline_barrier(vk, cb, compute, indirect | compute, memory=[listed])
            for i, pipe in enumerate(frame.shade):
                vk.vkCmdBindPipeline(cb, bind, pipe)
                vk.vkCmdDispatchIndirect(cb, frame.tiles.buffer, 16 * i)
            fill = False
            frame_dispatches: list = []
        else:
            frame_dispatches = frame.dispatches
        if fill:
            bg = np.clip(np.rint(np.array([*frame.background, 1.0]) * 255), 0, 255)
            word = int(bg.astype(np.uint8).view("<u4")[0])
            if not frame.host_background:
                vk.vkCmdFillBuffer(cb, tgt.pixels.buffer, 0, tgt.pixels.size, word)
            if tgt.aux:  # (0, 0, 0, 0): w = 0 marks "no hit"
                vk.vkCmdFillBuffer(cb, tgt.aux_pixels.buffer, 0, tgt.aux_pixels.size, 0)
            if tgt.radiance:  # alpha 0: off the surface (with_background fills it)
                vk.vkCmdFillBuffer(cb, tgt.radiance_pixels.buffer, 0, tgt.radiance_pixels.size, 0)
            if lists:  # the category records (counts 0)
                vk.vkCmdFillBuffer(cb, tgt.records.buffer, 0, N_CATS * REC_STRIDE, 0)
            filled = vk.VkMemoryBarrier(
                srcAccessMask=vk.VK_ACCESS_TRANSFER_WRITE_BIT, dstAccessMask=read_write
            )
            pipeline_barrier(vk, cb, transfer, compute, memory=[filled])
            if lists:
                # the dispatch lists (glsl/classify.comp): category and rank per segment, each
                # category's start and group count, the segments into their lists
                step = vk.VkMemoryBarrier(
                    srcAccessMask=vk.VK_ACCESS_SHADER_WRITE_BIT, dstAccessMask=read_write
                )
                layout, groups = self.classifier.layout, N_CATS * REC_STRIDE
                vk.vkCmdBindDescriptorSets(cb, bind, layout, 0, 1, [frame.classify_set], 0, None)
                vk.vkCmdBindPipeline(cb, bind, self._classify[PASS_COUNT])
                vk.vkCmdDispatchIndirect(cb, tgt.records.buffer, groups)
                pipeline_barrier(vk, cb, compute, compute, memory=[step])
                vk.vkCmdBindPipeline(cb, bind, self._classify[PASS_FINALIZE])
                vk.vkCmdDispatch(cb, 1, 1, 1)
                pipeline_barrier(vk, cb, compute, compute, memory=[step])
                vk.vkCmdBindPipeline(cb, bind, self._classify[PASS_SCATTER])
                vk.vkCmdDispatchIndirect(cb, tgt.records.buffer, groups)
                counted = vk.VkMemoryBarrier(
                    srcAccessMask=vk.VK_ACCESS_SHADER_WRITE_BIT,
                    dstAccessMask=vk.VK_ACCESS_INDIRECT_COMMAND_READ_BIT | read_write,
                )
                indirect = vk.VK_PIPELINE_STAGE_DRAW_INDIRECT_BIT
                pipeline_barrier(vk, cb, compute, indirect | compute, memory=[counted])
        if pool is not None and frame_dispatches:
            vk.vkCmdWriteTimestamp(cb, compute, pool, q + 1)
        bound = None
        for pipeline, cat, dset in frame_dispatches:  # general, magnified, the bands
            if pipeline is not bound:
                vk.vkCmdBindPipeline(cb, bind, pipeline)
                bound = pipeline
            vk.vkCmdBindDescriptorSets(cb, bind, self.kernel.layout, 0, 1, [dset], 0, None)
            vk.vkCmdDispatchIndirect(cb, tgt.records.buffer, cat * REC_STRIDE)
        if pool is not None:
            vk.vkCmdWriteTimestamp(cb, compute, pool, q + 2)
        result = None
        if to_image:
            img, dst = tgt.image, vk.VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL
            written = vk.VkMemoryBarrier(
                srcAccessMask=vk.VK_ACCESS_SHADER_WRITE_BIT,
                dstAccessMask=vk.VK_ACCESS_TRANSFER_READ_BIT,
            )
            to_dst = img.barrier(
                vk.VK_IMAGE_LAYOUT_UNDEFINED, dst, 0, vk.VK_ACCESS_TRANSFER_WRITE_BIT
            )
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
                imageExtent=vk.VkExtent3D(width=tgt.w, height=tgt.h, depth=1),
            )
            vk.vkCmdCopyBufferToImage(cb, tgt.pixels.buffer, img.image, dst, 1, [region])
            result = (dst, vk.VK_ACCESS_TRANSFER_WRITE_BIT, transfer)
        if pool is not None:
            vk.vkCmdWriteTimestamp(cb, vk.VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, pool, q + 3)
        return result

    def _fill(
        self, cb: CommandBuffer, tgt: _Target, background: tuple, *, pixels: bool = True
    ) -> None:
        """Record the fill of a target's pixels with the background (unless the host wrote
        them: `pixels` False), its aux and radiance with 0."""
        vk = self.ctx.vk
        bg = np.clip(np.rint(np.array([*background, 1.0]) * 255), 0, 255)
        word = int(bg.astype(np.uint8).view("<u4")[0])
        if pixels:
            vk.vkCmdFillBuffer(cb, tgt.pixels.buffer, 0, tgt.pixels.size, word)
        if tgt.aux:  # (0, 0, 0, 0): w = 0 marks "no hit"
            vk.vkCmdFillBuffer(cb, tgt.aux_pixels.buffer, 0, tgt.aux_pixels.size, 0)
        if tgt.radiance:  # alpha 0: off the surface (with_background fills it)
            vk.vkCmdFillBuffer(cb, tgt.radiance_pixels.buffer, 0, tgt.radiance_pixels.size, 0)

    def gpu_time_ms(self, slot: int = 0) -> float | None:
        """GPU time of the slot's last completed frame (fill, dispatch and copies) from the
        timestamp queries (or None without timestamps)."""
        times = self.gpu_times_ms(slot)
        return None if times is None else times[0]

    @_guarded
    def gpu_times_ms(self, slot: int = 0) -> tuple[float, float] | None:
        """(whole frame, dispatch alone) GPU milliseconds of the slot's last completed frame,
        or None without timestamps."""
        if self.query_pool is None:
            return None
        vk = self.ctx.vk
        vk.lib.vkGetQueryPoolResults(
            self.ctx.device,
            self.query_pool,
            _QUERIES * slot,
            _QUERIES,
            8 * _QUERIES,
            self._stamps,
            8,
            vk.VK_QUERY_RESULT_64_BIT | vk.VK_QUERY_RESULT_WAIT_BIT,
        )
        bits = self.ctx.timestamp_bits
        mask = (1 << bits) - 1 if bits < 64 else (1 << 64) - 1
        scale = self.ctx.info.timestamp_period * 1e-6
        st = self._stamps
        return ((st[3] - st[0]) & mask) * scale, ((st[2] - st[1]) & mask) * scale

    def _submit(self, frame: AnyFrame) -> None:
        frame.slot.pending = frame
        self.ctx.submit(frame.submit, frame.slot.fence, "frame")

    def _wait(self, frame: AnyFrame) -> None:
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
        times = self.gpu_times_ms(s.index)
        self.last_timing = FrameTiming(
            None if times is None else times[0], 0.0, None if times is None else times[1]
        )
        if self.ctx.validate:
            self.ctx.check_validation()

    def _run(
        self,
        scene: Scene,
        material: Material,
        *,
        aux: bool,
        radiance: bool = False,
        passes: bool = False,
    ) -> AnyFrame:
        """Prepare, submit, wait on slot 0. `last_timing.wall_ms` is set by the caller to
        include the copy of the pixels out of the mapped readback buffer."""
        frame = self.prepare(scene, material, aux=aux, radiance=radiance, passes=passes)
        self._submit(frame)
        self._wait(frame)
        return frame

    def _frame(
        self,
        scene: Scene,
        material: Material,
        aux: bool,
        slot: _Slot,
        radiance: bool = False,
        passes: bool = False,
    ) -> AnyFrame:
        spec = specialization(scene, aux=aux)
        if getattr(material, "flat_normal", False):  # no normal map: (0, 0, 1) exactly (the
            spec = (spec[0] & ~F_BUMP, spec[1])  # shader's own), not an 8-bit texel's
        if spec[0] & F_ENV_OCCLUSION and not _field_fits(self.ctx, *material.map_sizes()["height"]):
            spec = (spec[0] & ~F_ENV_OCCLUSION, spec[1])  # (no cells on the device: no horizons)
        env = self._environment(scene)
        key = (id(material), scene.width, scene.height, aux, spec, scene.background, slot.index)
        from ..environment.background import host_background

        host_bg = host_background(scene)
        shape = SHAPE_IDS[scene.shape]
        occluded = bool(spec[0] & F_ENV_OCCLUSION)  # (its ORM texture: per height scale)
        hs = height_scale_of(scene, material) if occluded else None
        key += (hs,)
        env_name = _env_key(scene) if env is not None else None
        key += (shape, radiance, passes, env_name, (host_bg, scene.transparent))  # (env: k[-2])
        frame = self._frames.get(key)
        if frame is not None and frame.mat.source is material.texture_levels():
            self._frames.move_to_end(key)
            return frame
        lim = self.ctx.max_image_dim
        if scene.width > lim or scene.height > lim:
            raise UsageError(
                f"bad value --size {scene.width}x{scene.height}: expected at most "
                f"{lim}x{lim} on {self.device_name}"
            )
        hw, hh = material.map_sizes()["height"]
        if scene.method in ("cone", "exact") and not _field_fits(self.ctx, hw, hh):
            raise DeviceError(
                f"--method {scene.method} cannot use the {hw}x{hh} height map of "
                f"{material.name} on {self.device_name}: its cell field ({16 * hw * hh / 1e6:.0f}"
                " MB) is over the device's storage-buffer range (use a smaller height map or "
                "another --method)"
            )
        mat = self._material(material)
        tkey: tuple = (scene.width, scene.height, aux, slot.index)
        tkey += ("radiance",) if radiance else ()
        tkey += ("passes",) if passes else ()
        tgt = self._targets.pop(tkey, None)  # re-inserted last: least recently used first
        if tgt is None:
            tgt = _Target(self.ctx, scene.width, scene.height, aux, radiance, passes)
        self._targets[tkey] = tgt
        while len(self._targets) > SLOTS * _MAX_TARGETS:
            self._drop_target(next(iter(self._targets)))
        orm = self._occlusion_orm(mat, hs) if hs is not None else None
        if shape:
            frame = self._frames[key] = ShapeFrame(
                self, mat, tgt, (*spec, shape), scene.background, slot, env, host_bg, orm
            )
        else:
            frame = self._frames[key] = PreparedFrame(
                self, mat, tgt, spec, scene.background, slot, env, host_bg, orm
            )
        while len(self._frames) > _MAX_FRAMES:
            self._frames.popitem(last=False)[1].destroy(self)
        return frame

    def _drop_target(self, tkey: tuple) -> None:
        """Free the least recently used size's target and the frames recorded for it (the
        caller has waited for the GPU: frames are synchronous or waited on before prepare)."""
        tgt = self._targets.pop(tkey)
        for k in [k for k, f in self._frames.items() if f.tgt is tgt]:
            self._frames.pop(k).destroy(self)
        tgt.destroy()

    def _material(self, material: Material) -> _GpuMaterial:
        m = self._materials.get(id(material))
        if m is not None and m.source is not material.texture_levels():
            self._drop_material(id(material))  # a map was assigned since the upload
            m = None
        if m is None:
            m = self._materials[id(material)] = _GpuMaterial(
                self.ctx, material, self.fields, self.split_bands
            )
            while len(self._materials) > _MAX_MATERIALS:
                self._drop_material(next(iter(self._materials)))
        else:
            self._materials.move_to_end(id(material))
        return m

    def _drop_material(self, mid: int) -> None:
        """Free a material's textures and the frames recorded for it (the GPU is idle)."""
        old = self._materials.pop(mid)
        for k in [k for k in self._frames if k[0] == mid]:
            self._frames.pop(k).destroy(self)
        old.destroy()
