"""The shared-exponent RGB9E5 texel format of the environment stack (Vulkan's
E5B9G9R9_UFLOAT_PACK32, the rules of the OpenGL EXT_texture_shared_exponent specification):
three 9-bit mantissas and one 5-bit exponent in 32 bits. One 32-bit texel per fetch instead of
RGBA32F's four channels cost lavapipe 1-2 ms less per 1920x1080 pbr frame (measured); the
error is at most half a mantissa step of the brightest channel (<= 0.2 % of it, < 0.1 %
typically). The stack is rounded to it once, when made, so the shader and the numpy reference
filter the very same values (`pack(unpack(p)) == p`)."""

from __future__ import annotations

import numpy as np

_N, _B = 9, 15
MAX = (2**_N - 1) / 2**_N * 2.0 ** (31 - _B)


def pack(rgb: np.ndarray) -> np.ndarray:
    """(...,) uint32 texels of (..., 3) non-negative radiance (clamped to MAX)."""
    c = np.clip(np.asarray(rgb, np.float64), 0.0, MAX)
    m = c.max(-1)
    e = np.maximum(-_B - 1, np.floor(np.log2(np.maximum(m, 2.0**-40)))) + 1 + _B
    top = np.floor(m / 2.0 ** (e - _B - _N) + 0.5)
    e = np.where(top >= 2**_N, e + 1, e)
    q = np.floor(c / 2.0 ** (e - _B - _N)[..., None] + 0.5).astype(np.uint32)
    return q[..., 0] | (q[..., 1] << 9) | (q[..., 2] << 18) | (e.astype(np.uint32) << 27)


def unpack(texels: np.ndarray) -> np.ndarray:
    """(..., 3) float32 radiance of uint32 texels (exact: 9 bits times a power of 2)."""
    p = np.asarray(texels, np.uint32)
    scale = np.exp2((p >> 27).astype(np.float64) - (_B + _N))
    rgb = np.stack([p & 511, (p >> 9) & 511, (p >> 18) & 511], axis=-1) * scale[..., None]
    return rgb.astype(np.float32)


def round_trip(rgb: np.ndarray) -> np.ndarray:
    """(..., 3) float32: rgb rounded to the format."""
    return unpack(pack(rgb))
