"""Vulkan objects live exactly as long as they are used: the context's owner list stays bounded
when images come and go (released objects leave it), memory stays flat over many sizes, a
Renderer dropped without close() frees itself, and every binding failure names its call."""

from __future__ import annotations

import gc
import weakref

import pytest

from vkparallax.errors import VulkanError
from vkparallax.scene import Scene
from vkparallax.soak import rss_mb


def test_owner_list_stays_bounded_over_200_sizes(materials):
    from vkparallax.render import Renderer

    m = materials["bricks"]
    with Renderer() as r:
        counts, rss = [], []
        for k in range(200):
            r.render(Scene(width=16 + k, height=12 + (k * 7) % 50), m)
            counts.append(r.ctx.owned)
            if k in (49, 199):
                gc.collect()
                rss.append(rss_mb())
        assert max(counts[50:]) <= max(counts[:50]) + 2, (max(counts[:50]), max(counts[50:]))
        assert rss[1] - rss[0] < 12, f"RSS grew {rss[1] - rss[0]:.1f} MB over 150 sizes"


def test_a_dropped_renderer_frees_its_device(materials):
    from vkparallax.render import Renderer

    r = Renderer()
    r.render(Scene(width=32, height=24), materials["bricks"])
    ctx = r.ctx
    ref = weakref.ref(r)
    del r
    gc.collect()
    assert ref() is None and ctx.closed  # the finaliser closed the context


def test_close_is_idempotent_and_final(materials):
    from vkparallax.render import Renderer

    r = Renderer()
    r.close()
    r.close()
    assert r.ctx.closed and r.ctx.owned == 0


def test_every_binding_failure_names_its_call():
    """The checking proxy wraps every vk* function: error codes (VkError) and status codes
    (VkException) alike become VulkanError naming the call; structs and constants pass."""
    import vulkan

    from vkparallax.vk.binding import _Checked

    class Fake:
        VK_SUCCESS = 0
        VkExtent2D = vulkan.VkExtent2D

        @staticmethod
        def vkCreateThing(*args):
            raise vulkan.VkErrorOutOfHostMemory()

        @staticmethod
        def vkWaitForThing(*args):
            raise vulkan.VkTimeout()

    vk = _Checked(Fake)
    with pytest.raises(VulkanError, match=r"^vkCreateThing failed: VkErrorOutOfHostMemory$") as e:
        vk.vkCreateThing(1, 2)
    assert e.value.result == "VkErrorOutOfHostMemory"
    with pytest.raises(VulkanError, match="vkWaitForThing failed: VkTimeout"):
        vk.vkWaitForThing()
    assert vk.VK_SUCCESS == 0 and vk.VkExtent2D is vulkan.VkExtent2D
