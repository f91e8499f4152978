"""A material: the colour, normal and height maps a render samples, plus its defaults.

The arrays here are the *source of truth* for both renderers: `texture_levels()` gives the
exact texels (and mip levels) that the Vulkan path uploads and the numpy reference samples.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .bake import encode_normals
from .mips import mip_chain


@dataclass
class TextureData:
    """One texture as uploaded: Vulkan format name and its mip levels (level 0 first).

    Each level is (h, w, channels) of the storage dtype (uint8 or uint16, UNORM)."""

    format: str
    levels: list[np.ndarray]

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of level 0."""
        return self.levels[0].shape[1], self.levels[0].shape[0]

    def as_float(self, level: int) -> np.ndarray:
        """Level `level` as the shader sees it: float32 in [0, 1] (UNORM decode)."""
        a = self.levels[level]
        return a.astype(np.float32) / float(np.iinfo(a.dtype).max)


@dataclass
class Material:
    """Colour + tangent-space normal (DirectX convention, SPEC §1) + height (1 = top).

    color:  (H, W, 4) uint8 RGBA, no gamma.
    normal: (H, W, 3) float32 unit vectors, x along +u, y along +v (image down), z = N.
    height: (H, W) float32 in [0, 1]; `height_bits` (8 or 16) is the precision kept on the GPU.
    Maps may have different sizes.
    """

    name: str
    color: np.ndarray
    normal: np.ndarray
    height: np.ndarray
    height_scale: float = 0.05
    height_bits: int = 8
    description: str = ""
    defaults: dict = field(default_factory=dict)  # scene field -> default (e.g. max_samples)
    _levels: dict | None = field(default=None, repr=False, compare=False)

    def texture_levels(self) -> dict[str, TextureData]:
        """The three textures as uploaded (cached): 'color', 'normal', 'height'."""
        if self._levels is None:
            self._levels = {
                "color": TextureData(
                    "R8G8B8A8_UNORM",
                    _quantise_levels(mip_chain(self.color.astype(np.float32) / 255.0), np.uint8),
                ),
                "normal": TextureData(
                    "R8G8B8A8_UNORM",
                    _quantise_levels(mip_chain(_encode_normal(self.normal)), np.uint8),
                ),
                "height": TextureData(
                    "R16_UNORM" if self.height_bits > 8 else "R8_UNORM",
                    _quantise_levels(
                        mip_chain(self.height.astype(np.float32)[..., None]),
                        np.uint16 if self.height_bits > 8 else np.uint8,
                    ),
                ),
            }
        return self._levels


def _encode_normal(n: np.ndarray) -> np.ndarray:
    """Unit normals -> RGBA in [0,1] (alpha 1); the shader renormalises."""
    out = np.ones(n.shape[:2] + (4,), np.float32)
    out[..., :3] = encode_normals(n)
    return out


def _quantise_levels(levels: list[np.ndarray], dtype: type) -> list[np.ndarray]:
    top = float(np.iinfo(dtype).max)
    return [np.clip(np.rint(lv * top), 0, top).astype(dtype) for lv in levels]
