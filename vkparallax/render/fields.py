"""The height field as device buffers for the methods that never skip a hit (`cone`,
`exact`): per bilinear cell its four corner heights, its max (`top`) and its cone ratio, plus
the max-mip pyramid of the tops. glsl/march_cells.glsl documents the layout.

Corners, tops and the pyramid are exact copies of the uploaded texels, built here with numpy
in milliseconds; the cone ratios (the expensive part: a search around every cell) are
computed on the device by glsl/cone.comp, once per height map and only when a cone render
first needs them (`HeightFields.ensure_cones`). The horizons of environment occlusion
(glsl/horizon.comp, read by glsl/occlusion.glsl) are made the same way, on the device, once
per height map, when a pbr frame first needs them (`HeightFields.horizon_slopes`, read back
to the host: textures/occlusion.py turns them into the ORM texture's alpha).
`HeightFields` shares all of it by the height map's content, so materials with the same
height map, and every frame after the first, reuse them. The horizons are kept on disk too
(`horizons/{key}.hzn` in the cache folder, diskcache.py's rules) on a CPU device, where they
pay: lavapipe takes 1-6 s for a 512x512 map, reading its 4 MB back milliseconds; on a GPU
they are a part of a first frame of ~70 ms (docs/performance.md §7), not worth a file. Maps
up to HORIZON_CACHE_MAX texels, the last HORIZON_CACHE_KEEP of them. The key hashes the height
map, the shader's SPIR-V, its parameters and the device (vk/pipeline_cache.device_identity:
driver, and the CPU for a CPU device), so a read entry holds the very bits this device would
compute; a bad one gives one warning line and is computed and written again.
VKPARALLAX_HORIZON_CACHE=0 turns it off."""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import diskcache, status
from ..heightfield import CONE_MAX, HORIZON_STEPS, RING, SAFETY, horizon_distances, max_pyramid
from ..textures.material import TextureData
from ..vk.context import Context
from ..vk.handles import CData, CommandBuffer
from ..vk.kernel import ComputeKernel
from ..vk.pipeline_cache import device_identity
from ..vk.resources import Buffer, DeviceBuffer, pipeline_barrier, submit_once
from ..vk.spirv import load_spirv
from .abi import CELL_DTYPE, CONE_LOCAL, HORIZON_DTYPE
from .abi import CONE_DTYPE as CONE_DTYPE  # (re-exported: the layouts are abi's)

HORIZON_MAGIC = b"VKPHZN1\n"
HORIZON_CACHE_ENV = "VKPARALLAX_HORIZON_CACHE"
HORIZON_CACHE_MAX = 2048 * 2048
"""The largest map whose horizons are kept on disk (16 bytes a texel: 64 MB)."""
HORIZON_CACHE_KEEP = 16
"""Height maps whose horizons the disk cache keeps (the most recently computed)."""


def cell_arrays(texture: TextureData) -> tuple[np.ndarray, np.ndarray, int]:
    """(cells (H*W, 4) uint32, nodes (n,) float32, levels) of a height texture's level 0:
    the cells in abi.CELL_DTYPE's layout (the kernels' CELL_* words; cone ratios left 0)."""
    t = texture.levels[0][..., 0]
    h16 = t.astype(np.uint32) * (257 if t.dtype == np.uint8 else 1)  # k/255 == 257k/65535
    right = np.roll(h16, -1, axis=1)
    down = np.roll(h16, -1, axis=0)
    diag = np.roll(right, -1, axis=0)
    top16 = np.maximum(np.maximum(h16, right), np.maximum(down, diag))
    top = (top16.astype(np.float64) / 65535.0).astype(np.float32)
    cells = np.zeros(t.shape, CELL_DTYPE)
    cells["corners_top"] = h16 | (right << 16)
    cells["corners_bottom"] = down | (diag << 16)
    cells["top"] = top
    levels = max_pyramid(top)
    nodes = np.concatenate([lv.ravel() for lv in levels[1:]] + [np.zeros(4, np.float32)])
    return cells.view(np.uint32).reshape(-1, 4), nodes.astype(np.float32), len(levels)


@dataclass
class HeightField:
    """One height map on the device: `cells` and `nodes` (march_cells.glsl), `levels` of
    max-mip including level 0, whether the cone ratios in `cells` are computed yet, and the
    environment-occlusion horizons (made on demand)."""

    key: str
    size: tuple[int, int]  # (width, height)
    levels: int
    global_top: float
    cells: DeviceBuffer
    nodes: DeviceBuffer
    cones_ready: bool = False
    slopes: np.ndarray | None = None  # (H, W, 8) the horizons, on the host

    def destroy(self) -> None:
        self.cells.destroy()
        self.nodes.destroy()


def height_key(texture: TextureData) -> str:
    """Content hash of a height texture's level 0 (the cache key)."""
    t = np.ascontiguousarray(texture.levels[0])
    return hashlib.sha1(t.tobytes() + str((t.shape, t.dtype)).encode()).hexdigest()


class HeightFields:
    """Per Context: the device height fields, shared by content (reference counted: a field
    lives while a material on the device uses it), and the cone kernel."""

    def __init__(self, ctx: Context) -> None:
        self.ctx = ctx
        self._fields: dict[str, HeightField] = {}
        self._refs: dict[str, int] = {}
        self._kernel: ComputeKernel | None = None
        self._params: Buffer | None = None
        self._dset = None
        self._horizon: tuple[ComputeKernel, Buffer, CData] | None = None

    def acquire(self, texture: TextureData) -> HeightField:
        """The height field of `texture` (cells, tops, max-mip; cones computed on demand by
        `ensure_cones`); call `release` when done with it."""
        key = height_key(texture)
        f = self._fields.get(key)
        if f is None:
            cells, nodes, levels = cell_arrays(texture)
            top = cells.view(CELL_DTYPE)["top"].ravel()
            f = self._fields[key] = HeightField(
                key=key,
                size=texture.size,
                levels=levels,
                global_top=float(top.max()),
                cells=DeviceBuffer(self.ctx, cells),
                nodes=DeviceBuffer(self.ctx, nodes),
            )
        self._refs[key] = self._refs.get(key, 0) + 1
        return f

    def release(self, f: HeightField) -> None:
        """Drop one use of `f`; the last one frees its buffers (the caller waited for the
        device)."""
        n = self._refs.get(f.key, 0) - 1
        if n > 0:
            self._refs[f.key] = n
            return
        self._refs.pop(f.key, None)
        if self._fields.pop(f.key, None) is not None:
            f.destroy()

    def ensure_cones(self, f: HeightField) -> None:
        """Compute `f`'s cone ratios on the device (glsl/cone.comp) unless done already."""
        if f.cones_ready:
            return
        ctx, vk = self.ctx, self.ctx.vk
        if self._kernel is None:
            self._kernel = ComputeKernel(ctx, "cone", max_sets=2, specialization={})
            self._params = Buffer(ctx, CONE_DTYPE.itemsize, vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT)
            self._dset = self._kernel.allocate_set()
        assert self._params is not None  # (made with the kernel)
        w, h = f.size
        p = np.ndarray((), CONE_DTYPE, buffer=self._params.array)
        p["size"], p["levels"], p["ring"] = (w, h), f.levels, RING
        p["cone_max"], p["safety"], p["global_top"], p["pad"] = CONE_MAX, SAFETY, f.global_top, 0
        k = self._kernel
        k.write_set(
            self._dset, {"ConeParams": self._params, "HeightCells": f.cells, "MaxMip": f.nodes}
        )
        after = vk.VkMemoryBarrier(
            srcAccessMask=vk.VK_ACCESS_SHADER_WRITE_BIT, dstAccessMask=vk.VK_ACCESS_SHADER_READ_BIT
        )

        def record(cb: CommandBuffer) -> None:
            vk.vkCmdBindPipeline(cb, vk.VK_PIPELINE_BIND_POINT_COMPUTE, k.pipeline)
            vk.vkCmdBindDescriptorSets(
                cb, vk.VK_PIPELINE_BIND_POINT_COMPUTE, k.layout, 0, 1, [self._dset], 0, None
            )
            vk.vkCmdDispatch(cb, -(-w // CONE_LOCAL), -(-h // CONE_LOCAL), 1)
            pipeline_barrier(
                vk,
                cb,
                vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                memory=[after],
            )

        submit_once(ctx, record, what="cone map (glsl/cone.comp)")
        f.cones_ready = True

    def _horizons(self, f: HeightField) -> DeviceBuffer:
        """A new buffer of `f`'s horizons (glsl/horizon.comp), 16 bytes a texel (the caller
        destroys it)."""
        ctx, vk = self.ctx, self.ctx.vk
        if self._horizon is None:
            kernel = ComputeKernel(ctx, "horizon", max_sets=2, specialization={})
            params = Buffer(ctx, HORIZON_DTYPE.itemsize, vk.VK_BUFFER_USAGE_UNIFORM_BUFFER_BIT)
            self._horizon = (kernel, params, kernel.allocate_set())
        k, params, dset = self._horizon
        w, h = f.size
        out = DeviceBuffer(self.ctx, np.zeros(16 * w * h, np.uint8))
        p = np.ndarray((), HORIZON_DTYPE, buffer=params.array)
        p["size"], p["steps"] = (w, h), HORIZON_STEPS
        p["first"], p["growth"] = horizon_distances((w, h))
        p["pad0"] = p["pad1"] = p["pad2"] = 0
        k.write_set(dset, {"HorizonParams": params, "HeightCells": f.cells, "Horizons": out})
        after = vk.VkMemoryBarrier(
            srcAccessMask=vk.VK_ACCESS_SHADER_WRITE_BIT,
            dstAccessMask=vk.VK_ACCESS_TRANSFER_READ_BIT,  # (read back by a copy)
        )

        def record(cb: CommandBuffer) -> None:
            vk.vkCmdBindPipeline(cb, vk.VK_PIPELINE_BIND_POINT_COMPUTE, k.pipeline)
            vk.vkCmdBindDescriptorSets(
                cb, vk.VK_PIPELINE_BIND_POINT_COMPUTE, k.layout, 0, 1, [dset], 0, None
            )
            vk.vkCmdDispatch(cb, -(-w // CONE_LOCAL), -(-h // CONE_LOCAL), 1)
            pipeline_barrier(
                vk,
                cb,
                vk.VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT,
                vk.VK_PIPELINE_STAGE_TRANSFER_BIT,
                memory=[after],
            )

        try:
            submit_once(ctx, record, what="horizons (glsl/horizon.comp)")
        except BaseException:
            out.destroy()
            raise
        return out

    def horizon_file(self, f: HeightField) -> Path | None:
        """The disk cache file of `f`'s horizons on this device (None: no disk cache)."""
        w, h = f.size
        if os.environ.get(HORIZON_CACHE_ENV, "1") in ("0", "off"):
            return None
        if self.ctx.info.type != "cpu" or w * h > HORIZON_CACHE_MAX:
            return None  # (on a GPU they are part of a ~70 ms first frame: not worth a file)

        key = hashlib.sha256(HORIZON_MAGIC + f.key.encode() + device_identity(self.ctx))
        key.update(load_spirv("horizon") + repr((f.size, HORIZON_STEPS)).encode())
        key.update(repr(horizon_distances(f.size)).encode())
        return diskcache.entry_path("horizons", f"{key.hexdigest()[:40]}.hzn")

    def _cached_horizons(self, f: HeightField, file: Path) -> np.ndarray | None:
        """The (H, W, 4) uint32 horizons in `file`, None when there are none (or a bad entry,
        reported in one line)."""
        w, h = f.size
        try:
            data = diskcache.read(file, len(HORIZON_MAGIC), len(HORIZON_MAGIC) + 128 + 16 * w * h)
            if data is None:
                return None
            raw = diskcache.unpack_arrays(diskcache.unseal(HORIZON_MAGIC, data)).get("raw")
            if raw is None or raw.shape != (h, w, 4) or raw.dtype != np.uint32:
                raise diskcache.Bad("it holds no horizons of this height map")
            return raw
        except diskcache.Bad as e:
            status.status(f"vkparallax: warning: horizon cache entry {file}: {e}; computing again")
            return None

    def horizon_slopes(self, f: HeightField) -> np.ndarray:
        """(H, W, 8) float32: `f`'s horizon slopes (glsl/horizon.comp), computed on the device
        on first use (or read from the disk cache) and kept on the host
        (textures/occlusion.py makes each height scale's visibility from them)."""
        if f.slopes is None:
            w, h = f.size
            file = self.horizon_file(f)
            raw = None if file is None else self._cached_horizons(f, file)
            if raw is None:
                buf = self._horizons(f)
                try:
                    raw = buf.read()[: w * h * 16].view(np.uint32).reshape(h, w, 4)
                finally:
                    buf.destroy()
                if file is not None:
                    diskcache.prune(file.parent, "*.hzn", HORIZON_CACHE_KEEP - 1)
                    diskcache.write(
                        file, diskcache.seal(HORIZON_MAGIC, diskcache.pack_arrays({"raw": raw}))
                    )
            halves = np.stack([raw & 0xFFFF, raw >> 16], -1).reshape(h, w, 8).astype(np.uint16)
            f.slopes = halves.view(np.float16).astype(np.float32)
        return f.slopes

    def cone_map(self, f: HeightField) -> np.ndarray:
        """(H, W, 2) float32 (top, cone ratio) read back from the device, for tests."""
        w, h = f.size
        cells = f.cells.read()[: w * h * CELL_DTYPE.itemsize].view(CELL_DTYPE).reshape(h, w)
        return np.dstack([cells["top"], cells["cone"]])
