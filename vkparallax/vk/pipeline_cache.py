"""A VkPipelineCache kept on disk between processes, one per device: the
driver's compiled pipelines, so that a second `vkparallax render` skips what the driver can
skip (NVIDIA: the SPIR-V -> machine code compile; lavapipe 22.x keeps no data in it and relies
on Mesa's own shader cache, ~/.cache/mesa_shader_cache, which it does use: docs/performance.md).

The file is `<cache folder>/pipelines/<vendor>-<device>-<pipelineCacheUUID>.bin` (the cache
folder as diskcache.py's: VKPARALLAX_CACHE, else $XDG_CACHE_HOME/vkparallax, else
~/.cache/vkparallax). Its
header (VkPipelineCacheHeaderVersionOne) must name this device -- vendor, device id, cache
UUID -- or it is ignored (a driver update changes the UUID); a short, foreign or unreadable
file is ignored too, never an error. It is read only when it is a regular file of this user's
of at most MAX_BYTES (a link, a FIFO or a device planted there is not followed or waited on),
and written when the context closes, only when it grew, through a random temp name beside it
renamed over it (a crash leaves the old file or none; a planted link is never written
through): diskcache.read and diskcache.write. Without a cache folder
($HOME missing and neither variable set) there is no file: pipelines compile every process.
VKPARALLAX_PIPELINE_CACHE=0 turns it off."""

from __future__ import annotations

import os
import struct
import weakref
from pathlib import Path
from typing import TYPE_CHECKING

from .. import diskcache
from ..diskcache import cache_dir
from ..errors import VulkanError
from .handles import CData

if TYPE_CHECKING:
    from .context import Context

ENV = "VKPARALLAX_PIPELINE_CACHE"
_HEADER = struct.Struct("<IIII16s")  # headerSize, headerVersion, vendorID, deviceID, UUID
_VERSION_ONE = 1
MAX_BYTES = 256 << 20
"""A larger file is ignored (no driver's cache of this program's few pipelines is near it)."""
_MADE: weakref.WeakKeyDictionary[Context, CData | None] = weakref.WeakKeyDictionary()
"""Each context's cache once made (None: turned off), gone with the context."""


def _uuid(ctx: Context) -> bytes:
    return bytes(list(ctx.properties.pipelineCacheUUID)[:16])


def _data(ctx: Context, cache: CData) -> bytes:
    """vkGetPipelineCacheData (the binding has no wrapper for it: its C function, twice)."""
    vk = ctx.vk
    size = vk.ffi.new("size_t*")
    if vk.lib.vkGetPipelineCacheData(ctx.device, cache, size, vk.ffi.NULL) != 0 or not size[0]:
        return b""
    buf = vk.ffi.new("char[]", size[0])
    if vk.lib.vkGetPipelineCacheData(ctx.device, cache, size, buf) != 0:
        return b""
    return bytes(vk.ffi.buffer(buf, size[0]))


def _cpu() -> bytes:
    """The host CPU's model and feature flags (/proc/cpuinfo's first processor; empty where
    there is none): a CPU driver's JIT compiles for them."""
    try:
        with open("/proc/cpuinfo", "rb") as f:
            text = f.read(1 << 16)
    except OSError:
        return b""
    lines = text.split(b"\n\n", 1)[0].splitlines()
    return b"\n".join(ln for ln in lines if ln.startswith((b"model name", b"flags")))


def device_identity(ctx: Context) -> bytes:
    """What a result computed on this device depends on besides its inputs: vendor, device,
    driver version, pipeline cache UUID, name and, for a CPU device, the host CPU -- the part
    of a key for results read back from the device and kept on disk (render/fields.py)."""
    info = ctx.info
    parts = [info.vendor_id, info.device_id, info.driver_version, info.name, _uuid(ctx).hex()]
    cpu = _cpu() if info.type == "cpu" else b""
    return repr(parts).encode() + b"\0" + cpu


def cache_file(ctx: Context) -> Path | None:
    """The cache file of this context's device (None: there is no cache folder)."""

    root = cache_dir()
    if root is None:
        return None
    info = ctx.info
    name = f"{info.vendor_id:04x}-{info.device_id:04x}-{_uuid(ctx).hex()}.bin"
    return root / "pipelines" / name


def valid_header(data: bytes, vendor: int, device: int, uuid: bytes) -> bool:
    """Whether `data` starts with a version-one header naming this device."""
    if len(data) < _HEADER.size:
        return False
    size, version, v, d, u = _HEADER.unpack_from(data)
    return size >= _HEADER.size and version == _VERSION_ONE and (v, d, u) == (vendor, device, uuid)


def _read(path: Path | None, ctx: Context) -> bytes:
    if path is None:
        return b""
    try:
        data = diskcache.read(path, _HEADER.size, MAX_BYTES) or b""
    except diskcache.Bad:
        return b""
    return data if valid_header(data, ctx.info.vendor_id, ctx.info.device_id, _uuid(ctx)) else b""


def pipeline_cache(ctx: Context) -> CData | None:
    """This context's VkPipelineCache (made on first call, seeded from the file; saved and
    destroyed when the context closes), or None when turned off."""
    if ctx in _MADE:
        return _MADE[ctx]
    if os.environ.get(ENV, "1") in ("0", "off", "no", "false"):
        _MADE[ctx] = None
        return None
    vk, dev = ctx.vk, ctx.device
    path = cache_file(ctx)
    seed = _read(path, ctx)
    keep = vk.ffi.from_buffer(seed) if seed else None
    info = vk.VkPipelineCacheCreateInfo(initialDataSize=len(seed), pInitialData=keep)
    try:
        cache = vk.vkCreatePipelineCache(dev, info, None)
    except VulkanError:  # a driver rejecting the seed: start empty
        cache = vk.vkCreatePipelineCache(dev, vk.VkPipelineCacheCreateInfo(), None)
        seed = b""

    def save_and_destroy() -> None:
        try:
            data = _data(ctx, cache)
        except Exception:  # a lost device: nothing worth keeping
            data = b""
        if (
            len(data) > max(len(seed), _HEADER.size)
            and valid_header(data, ctx.info.vendor_id, ctx.info.device_id, _uuid(ctx))
            and path is not None
        ):
            diskcache.write(path, data)
        vk.vkDestroyPipelineCache(dev, cache, None)

    ctx.own(save_and_destroy)
    _MADE[ctx] = cache
    return cache
