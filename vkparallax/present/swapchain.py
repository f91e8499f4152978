"""The swapchain of the view window: format and present-mode choice, (re)creation on resize,
and the acquire -> submit -> present synchronisation.

One frame is in flight: the Renderer has one parameter block and one storage image per size,
so the host waits for the previous frame's fence before it writes the next frame's parameters.
Presentation still overlaps the host's work. Semaphores: one `acquired` (safe to reuse once
the fence of the submit that waited on it has signalled) and one `rendered` per swapchain
image (a present may still wait on an image's semaphore when another image is acquired).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from ..errors import DeviceError, VulkanError
from ..vk.binding import calling
from ..vk.context import Context
from ..vk.handles import Binding, Handle

UNORM_FORMATS = ("B8G8R8A8_UNORM", "R8G8B8A8_UNORM")
"""Preferred, in order: the shader's output is 8-bit with no gamma (spec §2), so an sRGB
swapchain would re-encode it; llvmpipe cannot write sRGB storage images anyway."""

SWAPCHAIN_EXTENSION = "VK_KHR_swapchain"


def _result_name(vk: Binding, res: int) -> str:
    """VkResult as its exception class name (VkErrorSurfaceLostKhr, ...)."""
    exc = vk.exception_codes.get(res)
    return exc.__name__ if exc is not None else f"VkResult {res}"


@dataclass
class SurfaceInfo:
    formats: list[tuple[int, int]]  # (VkFormat, VkColorSpaceKHR)
    present_modes: list[int]
    usage: int  # supportedUsageFlags


class Swapchain:
    """A VkSwapchainKHR over `surface` with its images and per-image semaphores.

    `create(width, height)` (re)builds it for a window size; `acquire()` returns an image
    index or None when the swapchain is out of date; `present(index)` returns False when it
    should be rebuilt. `destroy()` is idempotent and owned by the Context."""

    def __init__(self, ctx: Context, surface: Handle, *, vsync: bool) -> None:
        vk = ctx.vk
        self.ctx, self.vk, self.surface, self.vsync = ctx, vk, surface, vsync
        inst, dev = ctx.instance, ctx.device

        def ifn(name: str) -> Callable[..., Any]:  # an extension function of the binding
            return vk.vkGetInstanceProcAddr(inst, name)

        supported = ifn("vkGetPhysicalDeviceSurfaceSupportKHR")(
            ctx.physical_device, ctx.queue_family, surface
        )
        if not supported:
            raise DeviceError(
                f"{ctx.info.name} cannot present to this window from its queue family "
                f"{ctx.queue_family}: try another --device (e.g. --device cpu under Xvfb)"
            )
        self._caps = ifn("vkGetPhysicalDeviceSurfaceCapabilitiesKHR")
        pd = ctx.physical_device
        formats = ifn("vkGetPhysicalDeviceSurfaceFormatsKHR")(pd, surface)
        modes = ifn("vkGetPhysicalDeviceSurfacePresentModesKHR")(pd, surface)
        self.info = SurfaceInfo(
            [(int(f.format), int(f.colorSpace)) for f in formats],
            [int(m) for m in modes],
            int(self._caps(pd, surface).supportedUsageFlags),
        )
        self.format, self.color_space = self._choose_format()
        self.format_name = next(
            (n for n in UNORM_FORMATS if getattr(vk, f"VK_FORMAT_{n}") == self.format),
            f"VkFormat {self.format}",
        )
        self.present_mode = self._choose_present_mode()
        feats = vk.vkGetPhysicalDeviceFormatProperties(pd, self.format).optimalTilingFeatures
        self.can_blit = bool(feats & vk.VK_FORMAT_FEATURE_BLIT_DST_BIT)
        self.can_read = bool(self.info.usage & vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT)
        if not self.can_blit and self.format_name != "R8G8B8A8_UNORM":
            raise DeviceError(
                f"{ctx.info.name}: the swapchain format {self.format_name} supports neither "
                "blits nor a plain copy from the RGBA8 storage image"
            )
        self._create = vk.vkGetDeviceProcAddr(dev, "vkCreateSwapchainKHR")
        self._destroy = vk.vkGetDeviceProcAddr(dev, "vkDestroySwapchainKHR")
        self._images = vk.vkGetDeviceProcAddr(dev, "vkGetSwapchainImagesKHR")
        # Raw entry points for the two per-frame calls: the wrappers raise on
        # VK_SUBOPTIMAL_KHR and lose the acquired image index.
        lib, ffi = vk.lib, vk.ffi
        self._acquire_raw = ffi.cast(
            "PFN_vkAcquireNextImageKHR", lib.vkGetDeviceProcAddr(dev, b"vkAcquireNextImageKHR")
        )
        self._present_raw = ffi.cast(
            "PFN_vkQueuePresentKHR", lib.vkGetDeviceProcAddr(dev, b"vkQueuePresentKHR")
        )
        self._index = ffi.new("uint32_t*")
        self.swapchain = None
        self.images: list[Handle] = []
        self.rendered: list[Handle] = []
        self.extent = (0, 0)
        self.acquired = self._semaphore()
        self.generation = 0  # bumped on every (re)creation
        self._closed = False
        ctx.own(self.destroy)

    # -- choices -------------------------------------------------------------------------------
    def _choose_format(self) -> tuple[int, int]:
        vk = self.vk
        srgb = vk.VK_COLOR_SPACE_SRGB_NONLINEAR_KHR
        for name in UNORM_FORMATS:
            want = getattr(vk, f"VK_FORMAT_{name}")
            for f, cs in self.info.formats:
                if f == want and cs == srgb:
                    return f, cs
        raise DeviceError(
            f"{self.ctx.info.name}: the window offers no 8-bit UNORM swapchain format "
            f"(offered VkFormats {[f for f, _ in self.info.formats]})"
        )

    def _choose_present_mode(self) -> int:
        vk = self.vk
        if self.vsync:
            return vk.VK_PRESENT_MODE_FIFO_KHR  # always supported
        for m in (vk.VK_PRESENT_MODE_MAILBOX_KHR, vk.VK_PRESENT_MODE_IMMEDIATE_KHR):
            if m in self.info.present_modes:
                return m
        return vk.VK_PRESENT_MODE_FIFO_KHR

    @property
    def present_mode_name(self) -> str:
        vk = self.vk
        return {
            vk.VK_PRESENT_MODE_FIFO_KHR: "fifo",
            vk.VK_PRESENT_MODE_MAILBOX_KHR: "mailbox",
            vk.VK_PRESENT_MODE_IMMEDIATE_KHR: "immediate",
        }.get(self.present_mode, str(self.present_mode))

    @property
    def bgra(self) -> bool:
        """True when the images are B8G8R8A8 (a readback needs its R and B swapped)."""
        return self.format_name.startswith("B8G8R8A8")

    # -- creation ------------------------------------------------------------------------------
    def _semaphore(self) -> Handle:
        vk, dev = self.vk, self.ctx.device
        return vk.vkCreateSemaphore(dev, vk.VkSemaphoreCreateInfo(), None)

    def create(self, width: int, height: int) -> bool:
        """(Re)create for a window of width x height pixels. False while minimised (the
        surface reports a zero extent): nothing is created and the caller should wait."""
        vk, ctx = self.vk, self.ctx
        caps = self._caps(ctx.physical_device, self.surface)
        cur = caps.currentExtent
        if cur.width != 0xFFFFFFFF:
            width, height = int(cur.width), int(cur.height)
        else:
            width = max(caps.minImageExtent.width, min(caps.maxImageExtent.width, width))
            height = max(caps.minImageExtent.height, min(caps.maxImageExtent.height, height))
        if width == 0 or height == 0:
            return False
        vk.vkDeviceWaitIdle(ctx.device)
        count = caps.minImageCount + 1
        if caps.maxImageCount:
            count = min(count, caps.maxImageCount)
        usage = vk.VK_IMAGE_USAGE_TRANSFER_DST_BIT
        if self.can_read:
            usage |= vk.VK_IMAGE_USAGE_TRANSFER_SRC_BIT
        alpha = vk.VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR
        if not caps.supportedCompositeAlpha & alpha:
            alpha = caps.supportedCompositeAlpha & -caps.supportedCompositeAlpha  # lowest bit
        old = self.swapchain
        info = vk.VkSwapchainCreateInfoKHR(
            surface=self.surface,
            minImageCount=count,
            imageFormat=self.format,
            imageColorSpace=self.color_space,
            imageExtent=vk.VkExtent2D(width=width, height=height),
            imageArrayLayers=1,
            imageUsage=usage,
            imageSharingMode=vk.VK_SHARING_MODE_EXCLUSIVE,
            preTransform=caps.currentTransform,
            compositeAlpha=alpha,
            presentMode=self.present_mode,
            clipped=vk.VK_TRUE,
            oldSwapchain=old,
        )
        with calling(f"vkCreateSwapchainKHR({width}x{height})"):
            self.swapchain = self._create(ctx.device, info, None)
        if old is not None:
            self._destroy(ctx.device, old, None)
        self._destroy_semaphores(self.rendered)
        self.images = list(self._images(ctx.device, self.swapchain))
        self.rendered = [self._semaphore() for _ in self.images]
        self.extent = (width, height)
        self.generation += 1
        self._build_present()
        return True

    def _build_present(self) -> None:
        """The VkPresentInfoKHR, built once per swapchain; `present` fills in the index."""
        vk, ffi = self.vk, self.vk.ffi
        self._p_swapchain = ffi.new("VkSwapchainKHR[1]", [self.swapchain])
        self._p_index = ffi.new("uint32_t[1]")
        self._p_wait = ffi.new("VkSemaphore[1]")
        self._present_info = ffi.new("VkPresentInfoKHR*")
        pi = self._present_info
        pi.sType = vk.VK_STRUCTURE_TYPE_PRESENT_INFO_KHR
        pi.waitSemaphoreCount = 1
        pi.pWaitSemaphores = self._p_wait
        pi.swapchainCount = 1
        pi.pSwapchains = self._p_swapchain
        pi.pImageIndices = self._p_index

    # -- per frame -----------------------------------------------------------------------------
    def acquire(self) -> tuple[int | None, bool]:
        """(image index, suboptimal): index None means out of date (recreate, then retry)."""
        vk = self.vk
        res = self._acquire_raw(
            self.ctx.device, self.swapchain, 2**64 - 1, self.acquired, vk.ffi.NULL, self._index
        )
        if res == vk.VK_SUCCESS:
            return int(self._index[0]), False
        if res == vk.VK_SUBOPTIMAL_KHR:
            return int(self._index[0]), True
        if res == vk.VK_ERROR_OUT_OF_DATE_KHR:
            return None, True
        raise VulkanError(f"vkAcquireNextImageKHR failed: {_result_name(vk, res)}")

    def present(self, index: int) -> bool:
        """Queue image `index` for display after its `rendered` semaphore; False when the
        swapchain is out of date or suboptimal (recreate before the next frame)."""
        vk = self.vk
        self._p_index[0] = index
        self._p_wait[0] = self.rendered[index]
        res = self._present_raw(self.ctx.queue, self._present_info)
        if res == vk.VK_SUCCESS:
            return True
        if res in (vk.VK_SUBOPTIMAL_KHR, vk.VK_ERROR_OUT_OF_DATE_KHR):
            return False
        raise VulkanError(f"vkQueuePresentKHR failed: {_result_name(vk, res)}")

    # -- lifetime ------------------------------------------------------------------------------
    def _destroy_semaphores(self, sems: list[Handle]) -> None:
        for s in sems:
            self.vk.vkDestroySemaphore(self.ctx.device, s, None)
        sems.clear()

    def destroy(self) -> None:
        """Wait for the queue, destroy swapchain and semaphores (idempotent)."""
        if self._closed:
            return
        self._closed = True
        vk, dev = self.vk, self.ctx.device
        vk.vkQueueWaitIdle(self.ctx.queue)
        if self.swapchain is not None:
            self._destroy(dev, self.swapchain, None)
            self.swapchain = None
        self._destroy_semaphores(self.rendered)
        vk.vkDestroySemaphore(dev, self.acquired, None)
        self.images = []
