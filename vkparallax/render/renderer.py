"""The renderer: scene + material -> the compute kernels' dispatches -> pixels. The Renderer
is the cache and the submitter; what a frame records is the frame's own (frames.py).

Per material the three textures are uploaded once (gpu_material.py: with their mip chains,
and on CPU devices single-level copies of every level); per image size a target (targets.py:
pixel buffers the shader writes and the host reads in place, the segment list) is made once;
per (material, size, variant, slot) a frame's descriptor sets and command buffers are
recorded once and then resubmitted, kept under a named key built from the stages' declared
inputs (stages.py). A frame writes the parameter block into mapped memory, submits, waits on
the fence and copies the pixels out (or hands out a view of them): nothing is allocated per
frame."""

from __future__ import annotations

import functools
import threading
import time
import weakref
from collections import OrderedDict
from collections.abc import Callable, Generator, Iterable, Iterator
from typing import Concatenate, ParamSpec, TypeVar

import numpy as np
from numpy.typing import NDArray

from ..environment import ENV_LEVELS, environment_stack, rgb9e5
from ..environment.background import host_background, with_background
from ..environment.light import lit, uses_sun
from ..environment.prefilter import EnvStack
from ..errors import ClosedError, DeviceError, SceneError, UsageError
from ..hits import Hits
from ..passes import pass_layers
from ..scene import Scene, height_scale_of
from ..shading import constant_terms
from ..shapes import SHAPE_IDS, shape_problem
from ..textures import Material
from ..timing import FrameTiming
from ..vk import early
from ..vk.context import Context
from ..vk.handles import CommandBuffer
from ..vk.resources import Image, upload_texture
from ..vk.spirv import load_spirv, reflect
from . import occlusion_cache
from .abi import (
    F_BUMP,
    F_ENV_OCCLUSION,
    F_HOST_BACKGROUND,
    F_PBR,
    FLAGS,
    RENDER_LOCAL,
    SEG_WIDTH,
)
from .frames import PreparedFrame, frame_kind
from .gpu_material import GpuMaterial, field_fits
from .kit import MAX_FRAMES, SLOTS, DeviceKit
from .options import RenderOptions, pairs_pixels
from .params import PARAMS_BINDING, pack, specialization
from .stages import FrameKey, TargetKey, scene_inputs
from .targets import QUERIES, Slot, Target

__all__ = ["SLOTS", "FrameTiming", "Renderer", "pairs_pixels"]

SEGS_PER_GROUP = RENDER_LOCAL // SEG_WIDTH
"""Row segments per work group of glsl/render.comp (docs/performance.md)."""
_POLLS = 200  # fence polls (with a yield between) before a blocking wait (Context.wait)
_MAX_MATERIALS = 8
_MAX_OCCLUSION = 4
"""Height scales whose occlusion ORM texture a material keeps (Renderer._occlusion_orm)."""
_MAX_TARGETS = 4  # image sizes kept: a window being resized makes one per size it passes


def _env_key(scene: Scene) -> str:
    """What the environment texture of a pbr scene is kept under: its name, and whether its
    sun was taken out (`--sun auto`)."""
    return scene.environment + ("\0sun" if uses_sun(scene) else "")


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

    `options` (RenderOptions) sets how the work is split into dispatches, never the image;
    what it leaves None takes the device's default (`options` afterwards: the resolved ones).
    """

    def __init__(
        self,
        device: str = "auto",
        *,
        validate: bool | None = None,
        instance_extensions: tuple[str, ...] = (),
        device_extensions: tuple[str, ...] = (),
        options: RenderOptions | None = None,
    ) -> None:
        # Extra extensions: the window (`vkparallax view`) needs surface + swapchain ones.
        self._lock = threading.RLock()
        # (a command line may have opened it while importing: vk/early.py)
        self.ctx = early.take(
            device, validate, tuple(instance_extensions), tuple(device_extensions)
        ) or Context(
            device,
            validate=validate,
            instance_extensions=tuple(instance_extensions),
            device_extensions=tuple(device_extensions),
        )
        try:
            self._setup(options or RenderOptions())
        except BaseException:
            self.ctx.close()
            raise
        # A Renderer dropped without close() or `with` still frees its device memory.
        self._finalizer = weakref.finalize(self, self.ctx.close)

    def _setup(self, options: RenderOptions) -> None:
        ctx, vk = self.ctx, self.ctx.vk
        self.options = options.for_device(ctx.info.type)
        self.kit = DeviceKit(ctx, self.options)
        self.fields = self.kit.fields
        self.query_pool = self.kit.query_pool
        if self.query_pool is not None:
            self._stamps = vk.ffi.new(f"uint64_t[{QUERIES}]")
        self._slots: list[Slot | None] = [None] * SLOTS
        # The parameter block is a storage buffer (glsl/params.glsl says why: lavapipe's
        # uniform inlining leaks); the buffer's usage follows the reflected binding (of the
        # SPIR-V: the kernels are made when a frame needs them).
        kind = {b.name: b.kind for b in reflect(load_spirv("render")).bindings}[PARAMS_BINDING]
        self._params_usage = (
            vk.VK_BUFFER_USAGE_STORAGE_BUFFER_BIT
            if kind == "storage_buffer"
            else vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT
        )
        # the caches, least recently used first: materials, targets, recorded frames, the
        # environments (texture, specular layers) and their stacks by _env_key
        self._materials: OrderedDict[int, GpuMaterial] = OrderedDict()
        self._targets: dict[TargetKey, Target] = {}
        self._frames: OrderedDict[FrameKey, PreparedFrame] = OrderedDict()
        self.last_timing: FrameTiming | None = None
        self._envs: OrderedDict[str, tuple[Image, int]] = OrderedDict()
        self._env_stacks: dict[str, EnvStack] = {}  # (by the same key as _envs)

    def _occlusion_orm(self, mat: GpuMaterial, height_scale: float) -> Image:
        """The material's ORM texture with the relief's visibility of the environment at
        this height scale in its alpha (textures/occlusion.py; the horizons made on the
        device once per height map), made on first use; a few height scales are kept per
        material, the least recently used dropped with the frames that bind it."""
        hit = mat.occlusion.pop(height_scale, None)
        if hit is None:
            from ..textures.occlusion import orm_with_sky, visibility

            orm = mat.material.orm_texture()
            file = occlusion_cache.entry(self.fields.horizon_file(mat.field), height_scale, orm)
            tex = None if file is None else occlusion_cache.read(file, orm, mat.field.size)
            if tex is None:
                sky = visibility(self.fields.horizon_slopes(mat.field), height_scale)
                tex = orm_with_sky(orm, sky)
                if file is not None:
                    occlusion_cache.write(file, tex)
            img = upload_texture(self.ctx, tex.format, tex.levels)
            hit = img.with_single_levels(copies=bool(self.options.split_bands))
            while len(mat.occlusion) >= _MAX_OCCLUSION:
                old = mat.occlusion.pop(next(iter(mat.occlusion)))
                for k in [k for k, f in self._frames.items() if f.orm is old]:
                    self._frames.pop(k).destroy()
                old.destroy()
        mat.occlusion[height_scale] = hit  # (last: the most recently used)
        return hit

    def _environment(self, scene: Scene) -> tuple[Image, int] | None:
        """(texture, specular layers) of a pbr scene's environment, or None (lab, or none);
        under `--sun auto` the environment without its sun (environment/sun.py)."""
        if not scene.shading_model.lights_with_environment(scene):
            return None
        name = _env_key(scene)
        hit = self._envs.get(name)
        if hit is None:
            stack = environment_stack(scene.environment, sun=uses_sun(scene))
            assert stack is not None  # (lights_with_environment: not `none`)
            texels = rgb9e5.pack(stack.texels[..., :3])  # (exact: the stack is rounded to it)
            img = upload_texture(self.ctx, "E5B9G9R9_UFLOAT_PACK32", [texels])
            hit = self._envs[name] = (img, ENV_LEVELS)
            self._env_stacks[name] = stack
            while len(self._envs) > _MAX_MATERIALS:
                key = next(iter(self._envs))
                for k in [k for k in self._frames if k.environment == key]:
                    self._frames.pop(k).destroy()
                self._envs.pop(key)[0].destroy()
                self._env_stacks.pop(key, None)
        return hit

    def pixels_per_invocation(self, flags: int) -> int:
        """Pixels per render.comp invocation for a variant (measured: docs/performance.md)."""
        return self.kit.pixels_per_invocation(flags)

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
        assert self.last_timing is not None  # (set by _wait)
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
        assert self.last_timing is not None  # (set by _wait)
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
        assert self.last_timing is not None  # (set by _wait)
        self.last_timing.wall_ms = (time.perf_counter() - t0) * 1e3
        return Hits(
            image=image, uv=uv, depth=depth, mask=mask, taps=taps, radiance=rad, passes=layers
        )

    def frames(
        self, scenes: Iterable[Scene], material: Material
    ) -> Generator[NDArray[np.uint8], None, None]:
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

    def _collect(self, frame: PreparedFrame, t0: float) -> NDArray[np.uint8]:
        self._wait(frame)
        image = self._pixels(frame)
        assert self.last_timing is not None  # (set by _wait)
        self.last_timing.wall_ms = (time.perf_counter() - t0) * 1e3
        return image

    def _pixels(
        self, frame: PreparedFrame, out: NDArray[np.uint8] | None = None
    ) -> NDArray[np.uint8]:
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

    def _slot(self, index: int) -> Slot:
        slot = self._slots[index]
        if slot is None:
            slot = self._slots[index] = Slot(self.ctx, index, self.query_pool, self._params_usage)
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
    ) -> PreparedFrame:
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
        if s.pending:
            raise RuntimeError(f"Renderer: slot {slot} still has a frame in flight")
        field = frame.mat.field
        if scene.method == "cone" and scene.parallax:
            self.fields.ensure_cones(field)  # once per height map, on first use
        # A frame repeated with the same scene rewrites nothing (host overhead per frame);
        # the frame stands for material, size, variant, slot
        if s.packed_frame != frame.serial or s.packed_scene != scene:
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
            frame.pack_kind(s.block, shaded)
            if frame.host_background:  # (a miss written by the shader keeps the host's pixel)
                s.block["flags"] |= F_HOST_BACKGROUND
            s.packed_scene, s.packed_frame = scene, frame.serial
        frame.prepare(scene)
        return frame

    @_guarded
    def record_compute(
        self,
        cb: CommandBuffer,
        frame: PreparedFrame,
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
        fill = frame.fill if fill is None else fill
        lists = fill and (frame.lists if lists is None else lists)
        return frame.record(cb, fill=fill, lists=lists, to_image=to_image)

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
            QUERIES * slot,
            QUERIES,
            8 * QUERIES,
            self._stamps,
            8,
            vk.VK_QUERY_RESULT_64_BIT | vk.VK_QUERY_RESULT_WAIT_BIT,
        )
        bits = self.ctx.timestamp_bits
        mask = (1 << bits) - 1 if bits < 64 else (1 << 64) - 1
        scale = self.ctx.info.timestamp_period * 1e-6
        st = self._stamps
        return ((st[3] - st[0]) & mask) * scale, ((st[2] - st[1]) & mask) * scale

    def _submit(self, frame: PreparedFrame) -> None:
        frame.slot.pending = True
        self.ctx.submit(frame.submit, frame.slot.fence, "frame")

    def _wait(self, frame: PreparedFrame) -> None:
        """Wait for the slot's frame; sets last_timing (GPU time, wall from prepare)."""
        s = frame.slot
        if not s.pending:
            return
        # Polls first: lavapipe signals from its queue thread, a small frame is done before
        # a sleeping thread would be woken.
        try:
            self.ctx.wait(s.fences, "frame", polls=_POLLS)
        finally:
            s.pending = False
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
    ) -> PreparedFrame:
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
        slot: Slot,
        radiance: bool = False,
        passes: bool = False,
    ) -> PreparedFrame:
        spec = specialization(scene, aux=aux)
        if getattr(material, "flat_normal", False):  # no normal map: (0, 0, 1) exactly (the
            spec = (spec[0] & ~F_BUMP, spec[1])  # shader's own), not an 8-bit texel's
        if spec[0] & F_PBR:  # the terms the material cannot reach: constants (shading.py)
            spec = (spec[0] | constant_terms(scene, material, FLAGS), spec[1])
        if spec[0] & F_ENV_OCCLUSION and not field_fits(self.ctx, *material.map_sizes()["height"]):
            spec = (spec[0] & ~F_ENV_OCCLUSION, spec[1])  # (no cells on the device: no horizons)
        env = self._environment(scene)
        occluded = bool(spec[0] & F_ENV_OCCLUSION)  # (its ORM texture: per height scale)
        hs = height_scale_of(scene, material) if occluded else None
        key = FrameKey(
            scene=scene_inputs("frame", scene),
            material=id(material),
            aux=aux,
            spec=spec,
            slot=slot.index,
            height_scale=hs,
            radiance=radiance,
            passes=passes,
            environment=_env_key(scene) if env is not None else None,
            host_background=host_background(scene),
        )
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
        if scene.method in ("cone", "exact") and not field_fits(self.ctx, hw, hh):
            raise DeviceError(
                f"--method {scene.method} cannot use the {hw}x{hh} height map of "
                f"{material.name} on {self.device_name}: its cell field ({16 * hw * hh / 1e6:.0f}"
                " MB) is over the device's storage-buffer range (use a smaller height map or "
                "another --method)"
            )
        mat = self._material(material)
        tkey = TargetKey(scene.width, scene.height, aux, slot.index, radiance, passes)
        tgt = self._targets.pop(tkey, None)  # re-inserted last: least recently used first
        if tgt is None:
            tgt = Target(self.ctx, scene.width, scene.height, aux, radiance, passes)
        self._targets[tkey] = tgt
        while len(self._targets) > SLOTS * _MAX_TARGETS:
            self._drop_target(next(iter(self._targets)))
        orm = self._occlusion_orm(mat, hs) if hs is not None else None
        frame = self._frames[key] = frame_kind(scene.shape)(
            self.kit,
            mat,
            tgt,
            slot,
            spec=spec,
            background=scene.background,
            env=env,
            host_background=key.host_background,
            orm=orm,
            shape=SHAPE_IDS[scene.shape],
        )
        while len(self._frames) > MAX_FRAMES:
            self._frames.popitem(last=False)[1].destroy()
        return frame

    def _drop_target(self, tkey: TargetKey) -> None:
        """Free the least recently used size's target and the frames recorded for it (the
        caller has waited for the GPU: frames are synchronous or waited on before prepare)."""
        tgt = self._targets.pop(tkey)
        for k in [k for k, f in self._frames.items() if f.tgt is tgt]:
            self._frames.pop(k).destroy()
        tgt.destroy()

    def _material(self, material: Material) -> GpuMaterial:
        m = self._materials.get(id(material))
        if m is not None and m.source is not material.texture_levels():
            self._drop_material(id(material))  # a map was assigned since the upload
            m = None
        if m is None:
            bands = bool(self.options.split_bands)
            m = self._materials[id(material)] = GpuMaterial(self.ctx, material, self.fields, bands)
            while len(self._materials) > _MAX_MATERIALS:
                self._drop_material(next(iter(self._materials)))
        else:
            self._materials.move_to_end(id(material))
        return m

    def _drop_material(self, mid: int) -> None:
        """Free a material's textures and the frames recorded for it (the GPU is idle)."""
        old = self._materials.pop(mid)
        for k in [k for k in self._frames if k.material == mid]:
            self._frames.pop(k).destroy()
        old.destroy()
