"""Names for the `vulkan` binding's values in signatures. The binding is a cffi module without
type information: handles (VkDevice, VkCommandBuffer, ...), structs and arrays made with
`ffi.new` are all cffi "cdata" objects, so the aliases below are one type, `CData`; their
names say which handle a parameter is. Importing this module does not import `vulkan`."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, TypeAlias

if TYPE_CHECKING:
    import cffi

    CData: TypeAlias = cffi.FFI.CData
else:
    # (at run time cffi.FFI().CData, the same class, without what cffi.FFI() costs: it
    # imports pycparser and builds a C parser, 50-120 ms of every process)
    from _cffi_backend import FFI as _FFI

    CData = _FFI.CData
"""What every handle, struct and `ffi.new` array of the binding is."""

Handle: TypeAlias = CData
"""Any dispatchable or non-dispatchable Vulkan handle."""
CommandBuffer: TypeAlias = CData
Fence: TypeAlias = CData
Pipeline: TypeAlias = CData
DescriptorSet: TypeAlias = CData
QueryPool: TypeAlias = CData
Sampler: TypeAlias = CData
ImageView: TypeAlias = CData
DeviceMemory: TypeAlias = CData
Struct: TypeAlias = CData
"""A Vk* struct (VkImageMemoryBarrier, VkSubmitInfo, ...) or an array of them from `ffi.new`."""

Binding: TypeAlias = Any
"""The `vulkan` module (through `binding.require()`): thousands of generated functions,
structs and constants with no type information, so a checker cannot know its attributes."""
