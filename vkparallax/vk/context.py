"""The Vulkan context: instance, validation messenger, device choice, one compute queue and a
command pool. It is the single owner of every handle: children register a destroy callback
with `own()` and are destroyed in reverse order on close (closing twice is harmless)."""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

from ..errors import ClosedError, DeviceError, UsageError, ValidationError, VulkanError
from .binding import NO_DRIVER_HINT, calling, check, require
from .handles import Binding, CData, CommandBuffer, Fence, Struct

VALIDATION_LAYER = "VK_LAYER_KHRONOS_validation"

# Every validation message of this process, in order: (severity, text). Tests fail on errors.
VALIDATION_LOG: list[tuple[str, str]] = []

WAIT_TIMEOUT_NS = 120_000_000_000
"""Longest wait for one submit (a 4K frame with shadows on lavapipe stays far below)."""

_TYPE_RANK = {"discrete": 0, "integrated": 1, "virtual": 2, "cpu": 3, "other": 4}


@dataclass(frozen=True)
class DeviceInfo:
    """What `vkparallax devices` shows of one physical device."""

    index: int
    name: str
    type: str  # discrete | integrated | virtual | cpu | other
    api_version: str
    driver_version: int
    vendor_id: int
    device_id: int
    timestamp_period: float
    timestamps: bool  # compute queue supports timestamps
    max_image_dim: int


VALIDATE_ENV = "VKPARALLAX_VALIDATE"


def validation_requested() -> bool:
    """VKPARALLAX_VALIDATE=1 turns validation on everywhere (the test suite uses it)."""
    return os.environ.get(VALIDATE_ENV, "") not in ("", "0")


def _type_name(vk: Binding, t: int) -> str:
    return {
        vk.VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: "discrete",
        vk.VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: "integrated",
        vk.VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: "virtual",
        vk.VK_PHYSICAL_DEVICE_TYPE_CPU: "cpu",
    }.get(t, "other")


def choose_device(infos: list[DeviceInfo], want: str) -> tuple[DeviceInfo, str]:
    """Pick a device for --device auto|cpu|gpu|INDEX; returns it and the reason."""
    if not infos:
        raise DeviceError(f"no Vulkan device found: {NO_DRIVER_HINT}")
    want = str(want).strip().lower()
    if want == "auto":
        best = min(infos, key=lambda d: (_TYPE_RANK[d.type], d.index))
        return best, f"auto prefers discrete > integrated > virtual > CPU; picked a {best.type}"
    if want == "cpu":
        for d in infos:
            if d.type == "cpu":
                return d, "--device cpu: the first CPU device"
        raise DeviceError("--device cpu: no CPU Vulkan device (install mesa-vulkan-drivers)")
    if want == "gpu":
        gpus = [d for d in infos if d.type in ("discrete", "integrated", "virtual")]
        if not gpus:
            raise DeviceError(
                "--device gpu: no GPU Vulkan device found (only: "
                + ", ".join(d.name for d in infos)
                + ")"
            )
        best = min(gpus, key=lambda d: (_TYPE_RANK[d.type], d.index))
        return best, f"--device gpu: the best GPU ({best.type})"
    if want.isdigit():
        i = int(want)
        if i >= len(infos):
            raise UsageError(
                f"bad value --device {i}: expected an index below {len(infos)} "
                "(see `vkparallax devices`)"
            )
        return infos[i], f"--device {i}"
    raise UsageError(f"bad value --device {want!r}: expected auto, cpu, gpu or an index")


class Context:
    """Owner of the instance, device, queue and command pool (a context manager).

    device: auto|cpu|gpu|INDEX. validate: None = from VKPARALLAX_VALIDATE.
    instance_extensions / device_extensions: extra ones (the window needs surface/swapchain).
    """

    def __init__(
        self,
        device: str = "auto",
        *,
        validate: bool | None = None,
        instance_extensions: tuple[str, ...] = (),
        device_extensions: tuple[str, ...] = (),
    ) -> None:
        self.vk = vk = require()
        self._destroyers: dict[int, Callable[[], None]] = {}
        self._next_key = 0
        self._closed = False
        self.validate = validation_requested() if validate is None else validate
        self.messages: list[tuple[str, str]] = []
        try:
            self._create_instance(instance_extensions)
            self.infos = self._enumerate()
            self.info, self.choice_reason = choose_device(self.infos, device)
            self.physical_device = self._physical[self.info.index]
            self._create_device(device_extensions)
        except BaseException:
            self.close()
            raise
        self.properties = vk.vkGetPhysicalDeviceProperties(self.physical_device)
        self.max_image_dim = int(self.properties.limits.maxImageDimension2D)

    # -- ownership -------------------------------------------------------------------------
    def own(self, destroy: Callable[[], None]) -> int:
        """Register a destroy callback, called in reverse registration order on close();
        returns a key for `release`, which destroys the object early."""
        key = self._next_key
        self._next_key += 1
        self._destroyers[key] = destroy
        return key

    def release(self, key: int) -> None:
        """Destroy the object registered under `key` now (a second release is a no-op)."""
        destroy = self._destroyers.pop(key, None)
        if destroy is not None:
            destroy()

    @property
    def owned(self) -> int:
        """How many objects the context currently owns (bounded: released ones leave)."""
        return len(self._destroyers)

    @property
    def closed(self) -> bool:
        return self._closed

    def close(self) -> None:
        """Wait for the device, destroy everything in reverse order. Idempotent."""
        if self._closed:
            return
        self._closed = True
        if getattr(self, "device", None) is not None:
            try:
                self.vk.vkDeviceWaitIdle(self.device)
            except Exception:  # a lost device: destroy what we can anyway
                pass
        while self._destroyers:
            self._destroyers.pop(next(reversed(self._destroyers)))()

    def __enter__(self) -> Context:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- validation --------------------------------------------------------------------------
    def check_validation(self) -> None:
        """Raise ValidationError if the layer reported an error since the last check."""
        errors = [m for s, m in self.messages if s == "error"]
        self.messages.clear()
        if errors:
            raise ValidationError(f"validation layer: {errors[0]}")

    def _on_message(self, severity: int, types: int, data: Struct, user: CData) -> int:
        vk = self.vk
        sev = (
            "error"
            if severity & vk.VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT
            else "warning"
            if severity & vk.VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT
            else "info"
        )
        text = vk.ffi.string(data.pMessage).decode("utf-8", "replace")
        self.messages.append((sev, text))
        VALIDATION_LOG.append((sev, text))
        return 0

    # -- creation ------------------------------------------------------------------------------
    def _create_instance(self, extra_exts: tuple[str, ...]) -> None:
        vk = self.vk
        layers: list[str] = []
        exts = list(extra_exts)
        messenger_info = None
        if self.validate:
            with calling("vkEnumerateInstanceLayerProperties"):
                avail = [p.layerName for p in vk.vkEnumerateInstanceLayerProperties()]
            if VALIDATION_LAYER not in avail:
                raise DeviceError(
                    f"validation requested but {VALIDATION_LAYER} is missing: "
                    "install vulkan-validationlayers"
                )
            layers.append(VALIDATION_LAYER)
            exts.append(vk.VK_EXT_DEBUG_UTILS_EXTENSION_NAME)
            messenger_info = vk.VkDebugUtilsMessengerCreateInfoEXT(
                messageSeverity=vk.VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT
                | vk.VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT,
                messageType=vk.VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT
                | vk.VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT
                | vk.VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT,
                pfnUserCallback=self._on_message,
            )
        app = vk.VkApplicationInfo(
            pApplicationName="vkparallax",
            applicationVersion=1,
            pEngineName="vkparallax",
            engineVersion=1,
            apiVersion=vk.VK_MAKE_VERSION(1, 1, 0),
        )
        info = vk.VkInstanceCreateInfo(
            pNext=messenger_info,
            pApplicationInfo=app,
            enabledLayerCount=len(layers),
            ppEnabledLayerNames=layers or None,
            enabledExtensionCount=len(exts),
            ppEnabledExtensionNames=exts or None,
        )
        try:
            self.instance = vk.vkCreateInstance(info, None)
        except VulkanError as e:
            if e.result == "VkErrorIncompatibleDriver":
                raise DeviceError(f"no Vulkan driver found: {NO_DRIVER_HINT}") from None
            if e.result == "VkErrorExtensionNotPresent":
                raise DeviceError(
                    f"the Vulkan loader lacks instance extensions {', '.join(exts)}"
                ) from None
            raise DeviceError(
                f"the Vulkan driver setup is broken: vkCreateInstance failed ({e.result}); "
                "check VK_DRIVER_FILES / VK_ICD_FILENAMES and the driver's ICD json, or "
                + NO_DRIVER_HINT
            ) from None
        instance = self.instance
        self.own(lambda: vk.vkDestroyInstance(instance, None))
        if messenger_info is not None:
            create = vk.vkGetInstanceProcAddr(instance, "vkCreateDebugUtilsMessengerEXT")
            destroy = vk.vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT")
            with calling("vkCreateDebugUtilsMessengerEXT"):
                messenger = create(instance, messenger_info, None)
            self.own(lambda: destroy(instance, messenger, None))
            self._messenger_info = messenger_info  # keep the callback alive

    def _enumerate(self) -> list[DeviceInfo]:
        vk = self.vk
        try:
            self._physical = list(vk.vkEnumeratePhysicalDevices(self.instance))
        except VulkanError:
            self._physical = []
        infos = []
        for i, pd in enumerate(self._physical):
            p = vk.vkGetPhysicalDeviceProperties(pd)
            fams = vk.vkGetPhysicalDeviceQueueFamilyProperties(pd)
            comp = [f for f in fams if f.queueFlags & vk.VK_QUEUE_COMPUTE_BIT]
            v = p.apiVersion
            infos.append(
                DeviceInfo(
                    index=i,
                    name=vk.ffi.string(p.deviceName).decode()
                    if not isinstance(p.deviceName, str)
                    else p.deviceName,
                    type=_type_name(vk, p.deviceType),
                    api_version=f"{v >> 22}.{(v >> 12) & 0x3FF}.{v & 0xFFF}",
                    driver_version=p.driverVersion,
                    vendor_id=p.vendorID,
                    device_id=p.deviceID,
                    timestamp_period=p.limits.timestampPeriod,
                    timestamps=bool(comp and comp[0].timestampValidBits > 0),
                    max_image_dim=p.limits.maxImageDimension2D,
                )
            )
        return infos

    def _create_device(self, extra_exts: tuple[str, ...]) -> None:
        vk = self.vk
        fams = vk.vkGetPhysicalDeviceQueueFamilyProperties(self.physical_device)
        idx = [i for i, f in enumerate(fams) if f.queueFlags & vk.VK_QUEUE_COMPUTE_BIT]
        if not idx:
            raise DeviceError(f"{self.info.name} has no compute queue")
        # Prefer a family that can also do graphics (present/blit paths live there too).
        gfx = [i for i in idx if fams[i].queueFlags & vk.VK_QUEUE_GRAPHICS_BIT]
        self.queue_family = (gfx or idx)[0]
        self.timestamp_bits = fams[self.queue_family].timestampValidBits
        priorities = [1.0]
        qinfo = vk.VkDeviceQueueCreateInfo(
            queueFamilyIndex=self.queue_family, queueCount=1, pQueuePriorities=priorities
        )
        exts = list(extra_exts)
        info = vk.VkDeviceCreateInfo(
            queueCreateInfoCount=1,
            pQueueCreateInfos=[qinfo],
            enabledExtensionCount=len(exts),
            ppEnabledExtensionNames=exts or None,
        )
        with calling(f"vkCreateDevice on {self.info.name}"):
            self.device = vk.vkCreateDevice(self.physical_device, info, None)
        device = self.device
        self.own(lambda: vk.vkDestroyDevice(device, None))
        self.queue = vk.vkGetDeviceQueue(device, self.queue_family, 0)
        pool_info = vk.VkCommandPoolCreateInfo(
            flags=vk.VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT,
            queueFamilyIndex=self.queue_family,
        )
        self.command_pool = vk.vkCreateCommandPool(device, pool_info, None)
        pool = self.command_pool
        self.own(lambda: vk.vkDestroyCommandPool(device, pool, None))
        self.memory_properties = vk.vkGetPhysicalDeviceMemoryProperties(self.physical_device)

    # -- small shared helpers ----------------------------------------------------------------
    def memory_type(self, type_bits: int, want: int) -> int:
        """Index of a memory type allowed by `type_bits` having all `want` property flags."""
        mp = self.memory_properties
        for i in range(mp.memoryTypeCount):
            if type_bits & (1 << i) and (mp.memoryTypes[i].propertyFlags & want) == want:
                return i
        raise DeviceError(f"{self.info.name}: no memory type with flags {want:#x}")

    def allocate_command_buffer(self, *, owned: bool = True) -> CommandBuffer:
        """A primary command buffer from the context's pool: freed on close when `owned`,
        else by the caller (vkFreeCommandBuffers), e.g. a cache that evicts entries."""
        self.check_open()
        vk = self.vk
        cb = vk.vkAllocateCommandBuffers(
            self.device,
            vk.VkCommandBufferAllocateInfo(
                commandPool=self.command_pool,
                level=vk.VK_COMMAND_BUFFER_LEVEL_PRIMARY,
                commandBufferCount=1,
            ),
        )[0]
        if owned:
            device, pool = self.device, self.command_pool
            self.own(lambda: vk.vkFreeCommandBuffers(device, pool, 1, [cb]))
        return cb

    def check_open(self, what: str = "Vulkan context") -> None:
        """ClosedError once `close()` ran: a call on destroyed handles would abort the process."""
        if self._closed:
            raise ClosedError(f"{what} is closed: make a new one (close() freed its device)")

    def submit(self, submit: Struct, fence: Fence, what: str) -> None:
        """vkQueueSubmit of a prepared `VkSubmitInfo[1]` (cffi) signalling `fence`."""
        self.check_open()
        check(self.vk.lib.vkQueueSubmit(self.queue, 1, submit, fence), f"vkQueueSubmit({what})")

    def wait(self, fences: CData, what: str, *, polls: int = 0) -> None:
        """Wait for a `VkFence[1]` (cffi) and reset it. `polls`: fence polls (each followed by
        a yield) before a blocking wait -- a small frame is done before a sleeping thread
        would be woken, and yielding keeps the poll from starving the driver's threads."""
        self.check_open()
        vk, lib, dev = self.vk, self.vk.lib, self.device
        res = vk.VK_NOT_READY
        for _ in range(polls):
            res = lib.vkGetFenceStatus(dev, fences[0])
            if res != vk.VK_NOT_READY:
                break
            os.sched_yield()
        if res == vk.VK_NOT_READY:
            res = lib.vkWaitForFences(dev, 1, fences, vk.VK_TRUE, WAIT_TIMEOUT_NS)
        check(res, f"vkWaitForFences({what})")
        check(lib.vkResetFences(dev, 1, fences), f"vkResetFences({what})")

    def submit_and_wait(self, submit: Struct, fences: CData, what: str, *, polls: int = 0) -> None:
        """Submit and wait for it: the one synchronous submit of vkparallax."""
        self.submit(submit, fences[0], what)
        self.wait(fences, what, polls=polls)

    def create_fence(self) -> Fence:
        """A fence owned by the context."""
        vk = self.vk
        fence = vk.vkCreateFence(self.device, vk.VkFenceCreateInfo(), None)
        device = self.device
        self.own(lambda: vk.vkDestroyFence(device, fence, None))
        return fence


def list_devices() -> tuple[list[DeviceInfo], DeviceInfo | None, str]:
    """All devices, the one `auto` picks, and why (for `vkparallax devices`)."""
    ctx = Context.__new__(Context)
    ctx.vk = vk = require()
    ctx._destroyers = {}
    ctx._next_key = 0
    ctx._closed = False
    ctx.validate = False
    ctx.device = None
    try:
        ctx._create_instance(())
        infos = ctx._enumerate()
    finally:
        ctx.close()
    if not infos:
        return infos, None, f"no Vulkan device found: {NO_DRIVER_HINT}"
    _ = vk
    best, why = choose_device(infos, "auto")
    return infos, best, why
