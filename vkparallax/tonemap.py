"""The display transform of spec §7, in numpy: linear radiance -> exposure (x 2^EV) -> tone
curve -> sRGB encoding. glsl/pbr.glsl implements the same curves for the 8-bit frame the
shader writes (its sRGB curves polynomial fits: `shader_srgb_encode`, `shader_srgb_decode`);
this module is what the reference, 16-bit PNG output and the tests use.

Curves (published formulas, checked by tests/test_pbr_output.py):
- none: clamp to [0, 1].
- aces: Krzysztof Narkowicz's 2015 fit of the ACES RRT + sRGB ODT,
  x(2.51x + 0.03) / (x(2.43x + 0.59) + 0.14) applied to 0.6 x (his pre-exposure, so that
  radiance 1 maps near where the full RRT+ODT puts it), then clamped.
- neutral: Khronos PBR Neutral (Khronos' reference GLSL, start of compression 0.76,
  desaturation 0.15): colours up to 0.76 pass unchanged (less a small toe offset), brighter
  ones are compressed toward 1 and desaturated."""

from __future__ import annotations

import numpy as np

ACES_PRE_EXPOSURE = 0.6
NEUTRAL_START = 0.8 - 0.04
NEUTRAL_DESATURATION = 0.15


def aces(x: np.ndarray) -> np.ndarray:
    """Narkowicz's ACES fit (with his 0.6 pre-exposure), clamped to [0, 1]."""
    x = np.asarray(x, np.float64) * ACES_PRE_EXPOSURE
    return np.clip((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0)


def neutral(rgb: np.ndarray) -> np.ndarray:
    """Khronos PBR Neutral of (..., 3) linear colours."""
    c = np.asarray(rgb, np.float64)
    x = c.min(axis=-1, keepdims=True)
    offset = np.where(x < 0.08, x - 6.25 * x * x, 0.04)
    c = c - offset
    peak = c.max(axis=-1, keepdims=True)
    d = 1.0 - NEUTRAL_START
    with np.errstate(divide="ignore", invalid="ignore"):
        new_peak = 1.0 - d * d / (peak + d - NEUTRAL_START)
        scaled = c * (new_peak / peak)
        g = 1.0 - 1.0 / (NEUTRAL_DESATURATION * (peak - new_peak) + 1.0)
        compressed = scaled * (1.0 - g) + new_peak * g
    return np.where(peak < NEUTRAL_START, c, compressed)


def srgb_encode(x: np.ndarray) -> np.ndarray:
    """Linear [0, 1] -> sRGB-encoded [0, 1] (IEC 61966-2-1)."""
    x = np.clip(np.asarray(x, np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def srgb_decode(x: np.ndarray) -> np.ndarray:
    """sRGB-encoded [0, 1] -> linear."""
    x = np.asarray(x, np.float64)
    return np.where(x <= 0.04045, x / 12.92, np.power((x + 0.055) / 1.055, 2.4))


# The shader's sRGB curves (glsl/pbr.glsl): polynomial fits, no pow (on lavapipe each pow is a
# log2 and an exp2 per channel, measured 2-3 ms of a 1920x1080 pbr frame each way). Minimax
# fits, float32 coefficients, lowest power first:
DECODE_POLY = (0.000883272442, 0.0339232758, 0.507544816, 0.7104038, -0.369002759, 0.116615877)
"""((c + 0.055) / 1.055)^2.4 on [0.04045, 1] as a polynomial in c: relative error <= 3.7e-4
(an 8-bit step of the colour map is >= 0.9 %)."""
ENCODE_POLY = (-0.0646119863, 0.196138665, 1.12267590, -0.335497111, 0.0813289732)
"""1.055 c^(1/2.4) - 0.055 on [0.0031308, 1] as a polynomial in c^(1/4) (two square roots):
absolute error <= 3.5e-5 (0.009 of an 8-bit step)."""


def _horner(coef: tuple[float, ...], x: np.ndarray) -> np.ndarray:
    out = np.full_like(x, coef[-1])
    for k in coef[-2::-1]:
        out = out * x + k
    return out


def shader_srgb_decode(x: np.ndarray) -> np.ndarray:
    """The shader's sRGB decoding of the base colour (DECODE_POLY above the linear segment)."""
    x = np.asarray(x, np.float64)
    return np.where(x <= 0.04045, x / 12.92, _horner(DECODE_POLY, x))


def shader_srgb_encode(x: np.ndarray) -> np.ndarray:
    """The shader's sRGB encoding of the 8-bit frame (ENCODE_POLY above the linear segment)."""
    x = np.clip(np.asarray(x, np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, _horner(ENCODE_POLY, np.sqrt(np.sqrt(x))))


def display(
    rgb: np.ndarray, exposure: float = 0.0, tonemap: str = "none", *, shader: bool = False
) -> np.ndarray:
    """(..., 3) linear radiance -> (..., 3) sRGB-encoded display values in [0, 1] (`shader`:
    with the shader's sRGB fit, for its 8-bit frame; else the standard curve)."""
    c = np.maximum(np.asarray(rgb, np.float64), 0.0) * 2.0**exposure
    if tonemap == "aces":
        c = aces(c)
    elif tonemap == "neutral":
        c = neutral(c)
    elif tonemap != "none":
        raise ValueError(f"tonemap {tonemap!r}: expected none, aces or neutral")
    return shader_srgb_encode(c) if shader else srgb_encode(c)


def quantise(x: np.ndarray, bits: int = 8) -> np.ndarray:
    """[0, 1] -> UNORM integers rounded half up (uint8 or uint16)."""
    top = (1 << bits) - 1
    q = np.floor(np.clip(np.asarray(x, np.float64), 0.0, 1.0) * top + 0.5)
    return q.astype(np.uint8 if bits == 8 else np.uint16)
