"""Texture filtering exactly as spec §1 fixes it for the shader: repeat addressing, texel
centres at (i + 0.5)/W, bilinear within a level, trilinear between levels floor(lod) and
floor(lod) + 1 with weight frac(lod), lod clamped to [0, levels - 1].

The texels are the *uploaded* ones (`Material.texture_levels()`, UNORM-decoded), so the
reference filters the same numbers the GPU does; only the filtering arithmetic differs
(float64 here, whatever precision the device's sampler has there) -- or, with
filtering="unorm8", the 8-bit fixed-point arithmetic that lavapipe (llvmpipe) uses for 8-bit
textures, so a step-for-step emulation takes the same decisions as the device."""

from __future__ import annotations

import numpy as np

from ..textures.material import TextureData

FILTERINGS = ("exact", "unorm8")
"""exact: float64 filtering of the UNORM-decoded texels (spec §1.7). unorm8: for 8-bit
textures, filter like llvmpipe: bilinear weights rounded to 1/256, the mip weight truncated to
1/256 (llvmpipe converts it with a float-to-int truncation), every lerp (x, y, then between
mip levels) rounded to 8 bits as floor((a*(256 - w) + b*w + 128)/256). Measured on lavapipe
(Mesa 22.3): it cuts the pixels where pom's step decisions differ from the device ~10x."""


class Sampler:
    """Vectorised sampling of one texture: every level concatenated into one flat array so a
    batch of lookups with *per-lookup* levels is a single gather (no Python loop per level)."""

    def __init__(self, texture: TextureData, filtering: str = "exact") -> None:
        if filtering not in FILTERINGS:
            raise ValueError(f"filtering {filtering!r}: expected one of {FILTERINGS}")
        levels = [texture.as_float(i) for i in range(len(texture.levels))]
        self.fixed = filtering == "unorm8" and texture.levels[0].dtype == np.uint8
        self.channels = levels[0].shape[2]
        self.nlevels = len(levels)
        self.size = texture.size  # (width, height) of level 0
        self.widths = np.array([lv.shape[1] for lv in levels], np.int64)
        self.heights = np.array([lv.shape[0] for lv in levels], np.int64)
        counts = self.widths * self.heights
        self.offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
        self.texels = np.concatenate([lv.reshape(-1, self.channels) for lv in levels])
        if self.fixed:  # 0..255 integers (as float64) for the fixed-point lerps
            self.texels = np.concatenate(
                [lv.reshape(-1, self.channels) for lv in texture.levels]
            ).astype(np.float64)
        self.level0 = levels[0]

    def bilinear(self, uv: np.ndarray, level: np.ndarray | int = 0) -> np.ndarray:
        """(N, C) float64: bilinear lookups at uv (N, 2) in mip level `level` (scalar or (N,))."""
        level = np.broadcast_to(np.asarray(level, np.int64), uv.shape[:1])
        w = self.widths[level]
        h = self.heights[level]
        x = uv[:, 0] * w - 0.5
        y = uv[:, 1] * h - 0.5
        x0 = np.floor(x)
        y0 = np.floor(y)
        fx = (x - x0)[:, None]
        fy = (y - y0)[:, None]
        if self.fixed:
            fx = np.round(fx * 256)
            fy = np.round(fy * 256)
        i0 = np.mod(x0, w).astype(np.int64)
        j0 = np.mod(y0, h).astype(np.int64)
        i1 = i0 + 1
        i1[i1 == w] = 0
        j1 = j0 + 1
        j1[j1 == h] = 0
        base = self.offsets[level]
        t = self.texels
        r0 = base + j0 * w
        r1 = base + j1 * w
        if self.fixed:
            top = _lerp8(t[r0 + i0], t[r0 + i1], fx)
            bottom = _lerp8(t[r1 + i0], t[r1 + i1], fx)
            return _lerp8(top, bottom, fy) / 255.0
        top = t[r0 + i0] * (1.0 - fx) + t[r0 + i1] * fx
        bottom = t[r1 + i0] * (1.0 - fx) + t[r1 + i1] * fx
        return top * (1.0 - fy) + bottom * fy

    def trilinear(self, uv: np.ndarray, lod: np.ndarray) -> np.ndarray:
        """(N, C) float64: trilinear lookups at uv (N, 2) with per-lookup lod (N,)."""
        lod = np.clip(np.nan_to_num(lod, nan=0.0, neginf=0.0), 0.0, self.nlevels - 1)
        lo = np.floor(lod).astype(np.int64)
        frac = lod - lo
        out = self.bilinear(uv, lo)
        blend = frac > 0
        if blend.any():
            hi = np.minimum(lo[blend] + 1, self.nlevels - 1)
            f = frac[blend][:, None]
            upper = self.bilinear(uv[blend], hi)
            if self.fixed:
                out[blend] = _lerp8(out[blend] * 255.0, upper * 255.0, np.floor(f * 256)) / 255.0
            else:
                out[blend] = out[blend] * (1.0 - f) + upper * f
        return out

    def lod(self, duv_dx: np.ndarray, duv_dy: np.ndarray, far: np.ndarray) -> np.ndarray:
        """Per-pixel LOD from the texture-coordinate differentials (N, 2) of the ray of spec §1.5
        differentials: log2 of the longer footprint axis in this texture's texels; the
        maximum level where a neighbour ray does not reach the plane (`far`)."""
        size = np.asarray(self.size, np.float64)
        rho2 = np.maximum(((duv_dx * size) ** 2).sum(-1), ((duv_dy * size) ** 2).sum(-1))
        with np.errstate(divide="ignore"):
            lod = 0.5 * np.log2(rho2)
        return np.where(far, float(self.nlevels - 1), lod)


def _lerp8(a: np.ndarray, b: np.ndarray, w: np.ndarray) -> np.ndarray:
    """8-bit fixed-point lerp of 0..255 values with weight w in 0..256 (rounded)."""
    return np.floor((a * (256.0 - w) + b * w + 128.0) / 256.0)


def samplers(textures: dict[str, TextureData], filtering: str = "exact") -> dict[str, Sampler]:
    """One Sampler per texture name ('color', 'normal', 'height')."""
    return {name: Sampler(tex, filtering) for name, tex in textures.items()}
