"""What machine a benchmark ran on: device, driver, CPU, threads, versions, the environment
variables that change the figures. Stored in the JSON so a number can be traced to a setup."""

from __future__ import annotations

import datetime
import functools
import os
import platform
import sys
from importlib import metadata
from typing import TYPE_CHECKING

from .. import __version__

if TYPE_CHECKING:
    from ..backends import FrameRenderer

PERF_ENV = (
    "LP_NUM_THREADS",
    "GALLIVM_PERF",
    "LP_DEBUG",
    "VK_DRIVER_FILES",
    "VK_ICD_FILENAMES",
    "VK_INSTANCE_LAYERS",
    "VKPARALLAX_VALIDATE",
    "MESA_SHADER_CACHE_DIR",
    "MESA_SHADER_CACHE_DISABLE",
)
"""Environment variables that change benchmark figures (recorded when set)."""


def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo, else platform)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def cpu_threads() -> dict:
    """Logical CPUs, those this process may use, and the thread count lavapipe/llvmpipe use
    (LP_NUM_THREADS, default: the CPU count)."""
    logical = os.cpu_count() or 1
    try:
        usable = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        usable = logical
    lp = os.environ.get("LP_NUM_THREADS")
    return {
        "logical_cpus": logical,
        "usable_cpus": usable,
        "lp_num_threads": int(lp) if lp and lp.isdigit() else None,
        "threads": int(lp) if lp and lp.isdigit() else usable,
    }


@functools.cache
def _cpu_model_cached() -> str:
    return cpu_model()


def machine(device: str | None = None) -> dict:
    """The facts every benchmark prints beside its figures: the CPU model, the logical CPUs
    and those this process may use, lavapipe's thread count, and the device (when given)."""
    return {"cpu": _cpu_model_cached(), **cpu_threads(), "device": device}


def machine_line(device: str | None = None) -> str:
    """`machine()` as one line, with the reminder that the machine may be shared."""
    m = machine(device)
    dev = f"; device {m['device']}" if m["device"] else ""
    return (
        f"CPU {m['cpu']}, {m['usable_cpus']} of {m['logical_cpus']} CPUs usable, "
        f"{m['threads']} lavapipe threads{dev} (a shared machine: read the ratios)"
    )


def _version(dist: str) -> str | None:
    try:
        return metadata.version(dist)
    except metadata.PackageNotFoundError:
        return None


def decode_driver_version(version: int, vendor_id: int) -> str:
    """driverVersion as a readable string (NVIDIA packs it 10.8.8.6 bits; most others use
    VK_MAKE_VERSION)."""
    v = int(version)
    if vendor_id == 0x10DE:
        return f"{v >> 22}.{(v >> 14) & 0xFF}.{(v >> 6) & 0xFF}.{v & 0x3F}"
    return f"{v >> 22}.{(v >> 12) & 0x3FF}.{v & 0xFFF}"


def vulkan_device(renderer: FrameRenderer) -> dict:
    """Name, type, API and driver of the renderer's device (driverName/driverInfo from
    VkPhysicalDeviceDriverProperties where the device reports them)."""
    ctx = renderer.ctx
    info = ctx.info
    out = {
        "name": info.name,
        "type": info.type,
        "index": info.index,
        "api_version": info.api_version,
        "driver_version": decode_driver_version(info.driver_version, info.vendor_id),
        "driver_version_raw": int(info.driver_version),
        "vendor_id": f"{info.vendor_id:#06x}",
        "device_id": f"{info.device_id:#06x}",
        "timestamps": bool(info.timestamps),
        "timestamp_period_ns": info.timestamp_period,
        "choice": getattr(ctx, "choice_reason", ""),
        "validation": bool(ctx.validate),
        "driver_name": None,
        "driver_info": None,
    }
    vk = ctx.vk
    try:
        drv = vk.VkPhysicalDeviceDriverProperties()
        props = vk.VkPhysicalDeviceProperties2(pNext=drv)
        vk.vkGetPhysicalDeviceProperties2(ctx.physical_device, pProperties=props)
        out["driver_name"] = vk.ffi.string(drv.driverName).decode("utf-8", "replace")
        out["driver_info"] = vk.ffi.string(drv.driverInfo).decode("utf-8", "replace")
    except Exception:  # pre-1.2 device or binding without the struct: leave None
        pass
    return out


def source_state() -> dict:
    """Which code was measured: the SPIR-V kernel's hash, and the git commit (with 'dirty'
    when glsl/, spirv/ or vkparallax/ have uncommitted changes) when run from a checkout."""
    import hashlib
    import subprocess

    out: dict = {"render_spv_sha256": None, "git_commit": None, "git_dirty": None}
    try:
        from ..vk.spirv import load_spirv

        out["render_spv_sha256"] = hashlib.sha256(load_spirv("render")).hexdigest()[:16]
    except Exception:
        pass
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    if os.path.isdir(os.path.join(root, ".git")):
        try:

            def git(*args: str) -> subprocess.CompletedProcess[str]:
                return subprocess.run(
                    ["git", *args], cwd=root, capture_output=True, text=True, timeout=10
                )

            head = git("rev-parse", "--short", "HEAD")
            dirty = git("status", "--porcelain", "--", "glsl", "spirv", "vkparallax")
            if head.returncode == 0:
                out["git_commit"] = head.stdout.strip()
                out["git_dirty"] = bool(dirty.stdout.strip())
        except (OSError, subprocess.SubprocessError):
            pass
    return out


def environment() -> dict:
    """Everything about the host that is not the Vulkan device."""

    return {
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "vkparallax_version": __version__,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "cpu": cpu_model(),
        **cpu_threads(),
        "numpy": _version("numpy"),
        "vulkan_binding": _version("vulkan"),
        "moderngl": _version("moderngl"),
        "env": {k: os.environ[k] for k in PERF_ENV if k in os.environ},
        **source_state(),
    }
