"""Presentation for `vkparallax view`: one module per concern.

- `window`: the GLFW window (no client API), its Vulkan surface, input as plain events.
- `controls`: keys and mouse -> scene changes and actions (no GLFW, no Vulkan: unit-tested).
- `swapchain`: format / present-mode choice, (re)creation, acquire and present.
- `presenter`: per-frame command buffers: the Renderer's dispatch, blit into the swapchain
  image, the 2x2 grid, screenshots of exactly what is shown.
"""
