"""The GPU render wing: scene + material -> the compute kernels' dispatches -> pixels.

`renderer.py` (the Renderer: the caches and the submitter), `frames.py` (the quad's frame and
a shape's, each recording its own dispatches), `targets.py` (the buffers of one image size,
the frame-in-flight slots), `gpu_material.py` (a material's textures on the device), `kit.py`
(kernels, sampler, stand-ins, DFG table), `options.py` (the dispatch switches), `stages.py`
(what each cached stage depends on), `params.py` (the parameter block), `tiles.py` (the row
segments the quad covers), `fields.py` (the height field on the device for `cone`/`exact`),
`abi.py` (constants shared with the GLSL). docs/architecture.md draws the whole."""

from __future__ import annotations

from ..timing import FrameTiming
from .frames import PreparedFrame, QuadFrame, ShapeFrame
from .options import RenderOptions
from .renderer import Renderer

__all__ = ["FrameTiming", "PreparedFrame", "QuadFrame", "RenderOptions", "Renderer", "ShapeFrame"]
