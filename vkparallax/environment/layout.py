"""Where the layers of a prefiltered environment stack lie in its one texture (prefilter.py
makes the stack, cache.py stores it, the renderers sample it): their sizes and `Layout`.
Its own module so that the cache can know a stack's shape without the prefilter."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

ENV_N = 64
"""Interior texels per side of a rough layer's (1..) octahedral map."""
ENV_B = ENV_N + 2
"""Texels per side of a rough layer with its border."""
MIRROR_MAX = 2048
"""Most interior texels a side of layer 0: 2050^2 RGB9E5 texels are 16.8 MB on the device
(a 4096x2048 HDRI has 8.4M texels; larger ones are shown at 4.2M)."""
ENV_LEVELS = 6
"""Layers in the stack: the mirror (0) and the rough ones below it."""


@dataclass(frozen=True)
class Layout:
    """Where the layers lie in the stack's texture: layer 0 (`mirror` interior texels a
    side, `b0` with its border) at the top left, layers 1.. (ENV_B a side) side by side in
    the ENV_B rows below it."""

    mirror: int

    @property
    def b0(self) -> int:
        return self.mirror + 2

    @property
    def width(self) -> int:
        return max(self.b0, (ENV_LEVELS - 1) * ENV_B)

    @property
    def height(self) -> int:
        return self.b0 + ENV_B

    @staticmethod
    def of(texels: np.ndarray) -> Layout:
        """The layout of a stack's texels (H, W, C); ValueError if no layout has its shape."""
        lay = Layout(texels.shape[0] - ENV_B - 2)
        if lay.mirror < ENV_N or lay.mirror > MIRROR_MAX or texels.shape[:2] != lay.shape:
            raise ValueError(f"not a stack's shape: {texels.shape}")
        return lay

    @property
    def shape(self) -> tuple[int, int]:
        return self.height, self.width

    def origin(self, k: int) -> tuple[int, int]:
        """(x, y) of layer k's first texel (its border)."""
        return (0, 0) if k == 0 else ((k - 1) * ENV_B, self.b0)

    def side(self, k: int) -> int:
        """Texels a side of layer k with its border."""
        return self.b0 if k == 0 else ENV_B

    def shader_constants(self) -> tuple[np.ndarray, np.ndarray, float]:
        """(env_mirror, env_rough, env_step) of the parameter block: a layer's normalised
        texture coordinate of octahedral p in [-1, 1]^2 is c + p s, (s.x, s.y, c.x, c.y)
        for layer 0 and for layer 1; layer k > 1 is layer 1's moved by (k - 1) env_step in x."""
        size = np.array([self.width, self.height], np.float64)
        out = []
        for k in (0, 1):
            n = self.side(k)
            o = np.array(self.origin(k), np.float64)
            out.append(np.concatenate([0.5 * (n - 2) / size, (o + 0.5 * n) / size]))
        return out[0], out[1], ENV_B / self.width
