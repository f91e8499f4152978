"""The GPU render wing: scene + material -> the compute kernel's dispatch -> pixels.

`renderer.py` (the Renderer: uploads, targets, recorded frames), `params.py` (the parameter
block), `tiles.py` (the row segments the quad covers), `fields.py` (the height field on the
device for `cone`/`exact`), `abi.py` (constants shared with the GLSL)."""

from __future__ import annotations

from .renderer import FrameTiming, PreparedFrame, Renderer, ShapeFrame

__all__ = ["FrameTiming", "PreparedFrame", "Renderer", "ShapeFrame"]
