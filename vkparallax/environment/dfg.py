"""The split-sum DFG table of the glTF BRDF (spec §7), over (n.v, roughness), computed once
per process by quasi-Monte-Carlo integration (Hammersley points, 1024 per cell):

- A, B: the specular directional albedo is F0 * A + B (Karis' split sum: A integrates
  (1 - (1 - v.h)^5) * D * V * n.l, B (1 - v.h)^5 * D * V * n.l, with the height-correlated
  Smith V of the direct light);
- C: the diffuse term's directional albedo over (1 - F0): the cosine-weighted mean of
  1 - (1 - v.h)^5, so a uniform environment of radiance 1 gives exactly
  F0*A + B + (1 - F0)*(1 - metallic)*base*C.

The shader samples the same table (RGBA32F, bilinear, texel i at value i / (DFG_SIZE - 1))
as the reference does. alpha = max(roughness^2, ALPHA_MIN) everywhere.

The integration costs 0.25-0.4 s, and every pbr process needs the table, so the package
ships its result: dfg_data.py holds the 3 KB of 8-bit texels (`computed_table` rounded, the
same bits as the shader's RGBA8 texture), written by `python -m tools.checks.dfg_table` and checked
against a fresh integration by tests/test_startup_caches.py. Shipped rather than cached on disk:
it is small, the same on every machine (no first process pays for it, and no CPU's libm
can round one texel the other way), and a change of the integration that does not update it
fails that test."""

from __future__ import annotations

import base64
import functools

import numpy as np

DFG_SIZE = 32
SAMPLES = 1024
ALPHA_MIN = 0.002


def alpha_of(roughness: np.ndarray | float) -> np.ndarray:
    """GGX alpha from perceptual roughness (glTF: alpha = roughness^2, floored)."""
    return np.maximum(np.asarray(roughness, np.float64) ** 2, ALPHA_MIN)


def hammersley(n: int) -> np.ndarray:
    """(n, 2) Hammersley points in [0, 1)^2."""
    i = np.arange(n, dtype=np.uint32)
    b: np.ndarray = i.copy()
    b = ((b << 16) | (b >> 16)) & 0xFFFFFFFF
    b = ((b & 0x55555555) << 1) | ((b & 0xAAAAAAAA) >> 1)
    b = ((b & 0x33333333) << 2) | ((b & 0xCCCCCCCC) >> 2)
    b = ((b & 0x0F0F0F0F) << 4) | ((b & 0xF0F0F0F0) >> 4)
    b = ((b & 0x00FF00FF) << 8) | ((b & 0xFF00FF00) >> 8)
    return np.stack([(i + 0.5) / n, b.astype(np.float64) / 2.0**32], axis=-1)


def smith_v(nl: np.ndarray, nv: np.ndarray, a: np.ndarray) -> np.ndarray:
    """The height-correlated Smith visibility term V = G / (4 n.l n.v) of glTF Appendix B."""
    a2 = a * a
    gv = nl * np.sqrt(nv * nv * (1 - a2) + a2)
    gl = nv * np.sqrt(nl * nl * (1 - a2) + a2)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(gv + gl > 0, 0.5 / (gv + gl), 0.0)


def integrate(nv: np.ndarray, roughness: np.ndarray, n: int = SAMPLES) -> np.ndarray:
    """(..., 3) A, B, C for arrays of n.v and roughness (the table's cells, or any points)."""
    nv = np.maximum(np.asarray(nv, np.float64), 1e-4)[..., None]
    a = alpha_of(roughness)[..., None]
    u = hammersley(n)
    v = np.stack([np.sqrt(1 - nv * nv), np.zeros_like(nv), nv], axis=-1)  # view in (x, z)
    phi = 2 * np.pi * u[:, 1]
    # GGX half vectors
    cos_t = np.sqrt((1 - u[:, 0]) / (1 + (a * a - 1) * u[:, 0]))
    sin_t = np.sqrt(1 - cos_t * cos_t)
    h = np.stack([sin_t * np.cos(phi), sin_t * np.sin(phi), cos_t + 0 * a], axis=-1)
    vh = (v * h).sum(-1)
    l_vec = 2 * vh[..., None] * h - v
    nl = np.clip(l_vec[..., 2], 0, 1)
    nh = h[..., 2]
    vhc = np.clip(vh, 0, 1)
    g = smith_v(nl, nv, a) * 4 * nl * vhc / np.maximum(nh, 1e-8)
    g = np.where(nl > 0, g, 0.0)
    fc = (1 - vhc) ** 5
    big_a = ((1 - fc) * g).mean(-1)
    big_b = (fc * g).mean(-1)
    # cosine-weighted light directions for the diffuse term
    r = np.sqrt(u[:, 0])
    lc = np.stack([r * np.cos(phi), r * np.sin(phi), np.sqrt(1 - u[:, 0])], axis=-1)
    hc = lc + v
    hc = hc / np.linalg.norm(hc, axis=-1, keepdims=True)
    vhd = np.clip((v * hc).sum(-1), 0, 1)
    big_c = (1 - (1 - vhd) ** 5).mean(-1)
    return np.stack([big_a, big_b, big_c], axis=-1)


def computed_table() -> np.ndarray:
    """(DFG_SIZE, DFG_SIZE, 3) uint8: A, B, C integrated now (rows roughness, columns n.v,
    texel i holding the value at i / (DFG_SIZE - 1)), rounded to 8 bits."""
    c = np.arange(DFG_SIZE) / (DFG_SIZE - 1)
    nv, rough = np.meshgrid(c, c)
    return np.rint(np.clip(integrate(nv, rough), 0, 1) * 255).astype(np.uint8)


@functools.cache
def dfg_table() -> np.ndarray:
    """(DFG_SIZE, DFG_SIZE, 4) float32: rows roughness, columns n.v, texel i holding the
    value at i / (DFG_SIZE - 1) (so 0 and 1 are texel centres, nothing is extrapolated);
    channels A, B, C, 1, each rounded to 8 bits (the shader's RGBA8 texture: a float table
    cost lavapipe 5 % more per pbr frame, measured): `computed_table`, as shipped."""
    from .dfg_data import TEXELS

    u8 = np.frombuffer(base64.b64decode(TEXELS), np.uint8).reshape(DFG_SIZE, DFG_SIZE, 3)
    out = np.ones((DFG_SIZE, DFG_SIZE, 4), np.float32)
    out[..., :3] = u8 / 255.0
    out.setflags(write=False)
    return out


def lookup(nv: np.ndarray, roughness: np.ndarray) -> np.ndarray:
    """(N, 3) bilinear lookups of the table at n.v and roughness in [0, 1] (as glsl/pbr.glsl
    samples it: texel coordinate value * (DFG_SIZE - 1))."""
    t = dfg_table().astype(np.float64)
    x = np.clip(np.asarray(nv, np.float64), 0, 1) * (DFG_SIZE - 1)
    y = np.clip(np.asarray(roughness, np.float64), 0, 1) * (DFG_SIZE - 1)
    x0 = np.minimum(np.floor(x).astype(int), DFG_SIZE - 2)
    y0 = np.minimum(np.floor(y).astype(int), DFG_SIZE - 2)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    top = t[y0, x0, :3] * (1 - fx) + t[y0, x0 + 1, :3] * fx
    bottom = t[y0 + 1, x0, :3] * (1 - fx) + t[y0 + 1, x0 + 1, :3] * fx
    return top * (1 - fy) + bottom * fy
