"""A compute kernel: shader module, descriptor-set layout derived from the SPIR-V, pipeline
layout, pipeline, and a descriptor pool to allocate its sets from. Pipelines are made through
the device's on-disk VkPipelineCache (pipeline_cache.py)."""

from __future__ import annotations

from typing import TYPE_CHECKING, TypeAlias

import numpy as np

from ..errors import VulkanError
from .binding import calling
from .context import Context
from .handles import CData, DescriptorSet, Pipeline
from .pipeline_cache import pipeline_cache
from .resources import Buffer, DeviceBuffer, Image, View
from .spirv import Reflection, load_spirv, reflect

if TYPE_CHECKING:
    from .handles import Sampler

    Bound: TypeAlias = (
        "Buffer | DeviceBuffer | tuple[Buffer | DeviceBuffer, int, int] | Image | View"
        " | tuple[Image | View, Sampler]"
    )
    """What `write_set` points a binding at."""


class ComputeKernel:
    """One compute pipeline built from spirv/<name>.spv (entry point `main`).

    specialization: {constant_id: int32 value}: build that pipeline now (`self.pipeline`);
    other variants come from `pipeline_for`, which also builds pipelines of another SPIR-V
    whose bindings are a subset of this one's (one pass of the kernel compiled on its own,
    with this kernel's layout and descriptor sets).
    """

    def __init__(
        self,
        ctx: Context,
        name: str,
        *,
        max_sets: int = 64,
        specialization: dict[int, int] | None = None,
    ) -> None:
        vk = ctx.vk
        self.ctx, self.name = ctx, name
        code = load_spirv(name)
        self.reflection: Reflection = reflect(code)
        dev = ctx.device
        module = vk.vkCreateShaderModule(
            dev, vk.VkShaderModuleCreateInfo(codeSize=len(code), pCode=code), None
        )
        ctx.own(lambda: vk.vkDestroyShaderModule(dev, module, None))
        kinds = {
            "uniform_buffer": vk.VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER,
            "storage_buffer": vk.VK_DESCRIPTOR_TYPE_STORAGE_BUFFER,
            "combined_image_sampler": vk.VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER,
            "storage_image": vk.VK_DESCRIPTOR_TYPE_STORAGE_IMAGE,
            "sampled_image": vk.VK_DESCRIPTOR_TYPE_SAMPLED_IMAGE,
            "sampler": vk.VK_DESCRIPTOR_TYPE_SAMPLER,
        }
        self._kinds = kinds
        self.types = {b.binding: kinds[b.kind] for b in self.reflection.bindings}
        self.binding_of = {b.name: b.binding for b in self.reflection.bindings}
        """Reflected name -> binding number (write_set binds by name)."""
        layout_bindings = [
            vk.VkDescriptorSetLayoutBinding(
                binding=b,
                descriptorType=t,
                descriptorCount=1,
                stageFlags=vk.VK_SHADER_STAGE_COMPUTE_BIT,
            )
            for b, t in self.types.items()
        ]
        self.set_layout = vk.vkCreateDescriptorSetLayout(
            dev,
            vk.VkDescriptorSetLayoutCreateInfo(
                bindingCount=len(layout_bindings), pBindings=layout_bindings
            ),
            None,
        )
        set_layout = self.set_layout
        ctx.own(lambda: vk.vkDestroyDescriptorSetLayout(dev, set_layout, None))
        layouts = [self.set_layout]
        self.layout = vk.vkCreatePipelineLayout(
            dev, vk.VkPipelineLayoutCreateInfo(setLayoutCount=1, pSetLayouts=layouts), None
        )
        layout = self.layout
        ctx.own(lambda: vk.vkDestroyPipelineLayout(dev, layout, None))

        self._modules: dict[str, CData] = {name: module}
        self._pipelines: dict[tuple, Pipeline] = {}
        if specialization is not None:
            self.pipeline = self.pipeline_for(specialization)

        counts: dict[int, int] = {}
        for t in self.types.values():
            counts[t] = counts.get(t, 0) + max_sets
        sizes = [vk.VkDescriptorPoolSize(type=t, descriptorCount=c) for t, c in counts.items()]
        self.pool = vk.vkCreateDescriptorPool(
            dev,
            vk.VkDescriptorPoolCreateInfo(
                flags=vk.VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT,
                maxSets=max_sets,
                poolSizeCount=len(sizes),
                pPoolSizes=sizes,
            ),
            None,
        )
        pool = self.pool
        ctx.own(lambda: vk.vkDestroyDescriptorPool(dev, pool, None))

    def _module(self, spirv: str) -> CData:
        """The shader module of spirv/<spirv>.spv, made on first use; its bindings must be
        ones of this kernel's layout, of the same kind (or the pipeline would not fit)."""
        module = self._modules.get(spirv)
        if module is not None:
            return module
        code = load_spirv(spirv)
        for b in reflect(code).bindings:
            same = self.types.get(b.binding) == self._kinds[b.kind]
            if self.binding_of.get(b.name) != b.binding or not same:
                raise VulkanError(
                    f"{spirv}.spv binds {b.name!r} at {b.binding}: not a binding of "
                    f"{self.name}.spv's layout"
                )
        vk, dev = self.ctx.vk, self.ctx.device
        module = vk.vkCreateShaderModule(
            dev, vk.VkShaderModuleCreateInfo(codeSize=len(code), pCode=code), None
        )
        self.ctx.own(lambda: vk.vkDestroyShaderModule(dev, module, None))
        self._modules[spirv] = module
        return module

    def pipeline_for(self, specialization: dict[int, int], *, spirv: str | None = None) -> Pipeline:
        """The pipeline for these int32 specialization constants {constant_id: value},
        created on first use and cached (lavapipe JIT-compiles it at its first dispatch).
        `spirv`: of that SPIR-V (spirv/<spirv>.spv) instead of this kernel's, with this
        kernel's layout; constants it does not declare are ignored (Vulkan's rule)."""
        name = spirv or self.name
        key_items = sorted(specialization.items())
        key = (name, *key_items)
        pipe = self._pipelines.get(key)
        if pipe is not None:
            return pipe
        module = self._module(name)
        vk, dev = self.ctx.vk, self.ctx.device
        data = np.array([v for _, v in key_items], dtype=np.int32)
        entries = [
            vk.VkSpecializationMapEntry(constantID=cid, offset=4 * i, size=4)
            for i, (cid, _) in enumerate(key_items)
        ]
        spec_info = (
            vk.VkSpecializationInfo(
                mapEntryCount=len(entries),
                pMapEntries=entries,
                dataSize=data.nbytes,
                pData=vk.ffi.from_buffer(data),
            )
            if key_items
            else None
        )
        stage = vk.VkPipelineShaderStageCreateInfo(
            stage=vk.VK_SHADER_STAGE_COMPUTE_BIT,
            module=module,
            pName="main",
            pSpecializationInfo=spec_info,
        )
        info = vk.VkComputePipelineCreateInfo(stage=stage, layout=self.layout)
        with calling(f"vkCreateComputePipelines({name}, {dict(key_items)})"):
            pipe = vk.vkCreateComputePipelines(dev, pipeline_cache(self.ctx), 1, [info], None)[0]
        self.ctx.own(lambda: vk.vkDestroyPipeline(dev, pipe, None))
        self._pipelines[key] = pipe
        return pipe

    def allocate_set(self) -> DescriptorSet:
        """A descriptor set of this kernel's layout (freed with the pool)."""
        vk = self.ctx.vk
        layouts = [self.set_layout]
        with calling("vkAllocateDescriptorSets"):
            return vk.vkAllocateDescriptorSets(
                self.ctx.device,
                vk.VkDescriptorSetAllocateInfo(
                    descriptorPool=self.pool, descriptorSetCount=1, pSetLayouts=layouts
                ),
            )[0]

    def free_set(self, dset: DescriptorSet) -> None:
        """Return a set to the pool."""
        self.ctx.vk.vkFreeDescriptorSets(self.ctx.device, self.pool, 1, [dset])

    def write_set(self, dset: DescriptorSet, resources: dict[str, Bound]) -> None:
        """Point bindings, by their reflected names (see vk/spirv.py), at resources: a Buffer
        (whole) or (Buffer, offset, size) (a range of it), an Image (storage, GENERAL
        layout), or (Image, sampler) for a combined image sampler (SHADER_READ_ONLY
        layout)."""
        vk = self.ctx.vk
        keep, writes = [], []
        for name, res in resources.items():
            binding = self.binding_of.get(name)
            if binding is None:
                raise VulkanError(
                    f"{self.name}.spv has no binding named {name!r} (it has "
                    + ", ".join(sorted(self.binding_of))
                    + ")"
                )
            t = self.types[binding]
            w = {"dstSet": dset, "dstBinding": binding, "descriptorCount": 1, "descriptorType": t}
            if t in (vk.VK_DESCRIPTOR_TYPE_UNIFORM_BUFFER, vk.VK_DESCRIPTOR_TYPE_STORAGE_BUFFER):
                if isinstance(res, tuple):
                    assert len(res) == 3, f"{name}: a buffer binding takes (buffer, offset, size)"
                    buf, offset, size = res
                else:
                    assert isinstance(res, (Buffer, DeviceBuffer)), f"{name}: not a buffer"
                    buf, offset, size = res, 0, res.size
                info = [vk.VkDescriptorBufferInfo(buffer=buf.buffer, offset=offset, range=size)]
                w["pBufferInfo"] = info
            elif t == vk.VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER:
                assert isinstance(res, tuple) and len(res) == 2, f"{name}: (image, sampler)"
                img, sampler = res
                info = [
                    vk.VkDescriptorImageInfo(
                        sampler=sampler,
                        imageView=img.view,
                        imageLayout=vk.VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                    )
                ]
                w["pImageInfo"] = info
            else:
                assert isinstance(res, (Image, View)), f"{name}: not an image"
                info = [
                    vk.VkDescriptorImageInfo(
                        imageView=res.view, imageLayout=vk.VK_IMAGE_LAYOUT_GENERAL
                    )
                ]
                w["pImageInfo"] = info
            keep.append(info)
            writes.append(vk.VkWriteDescriptorSet(**w))
        vk.vkUpdateDescriptorSets(self.ctx.device, len(writes), writes, 0, None)
