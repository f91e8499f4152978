"""Prefiltering an equirectangular environment into the stack the shader samples.

Directions and texture coordinates (world +Y up): u = 0.5 + atan2(d.x, -d.z) / 2pi (the
image's centre column looks along -Z, away from the default camera), v = acos(d.y) / pi
(row 0 is the zenith). `--environment-rotation` turns the environment about +Y (applied to
the direction before the lookup, in the shader and the reference alike).

The stack: ENV_LEVELS specular layers for roughness k / (ENV_LEVELS - 1), each the
environment convolved with the GGX lobe around the reflection direction (Karis' n = v = r
assumption: weight D(n.h) * n.l over the source texels' solid angles), then one diffuse layer
(cosine-weighted mean radiance, i.e. irradiance / pi), every layer ENV_W x ENV_H texels, one
above the other in one RGBA32F texture. The sums are exact over the source texels (no
sampling noise); the source is first reduced to SRC_W x SRC_H by box filtering, and the wide
lobes (roughness >= 0.6, diffuse) sum over a further reduced ENV_W x ENV_H copy."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .dfg import alpha_of

ENV_W, ENV_H = 64, 32
SRC_W, SRC_H = 128, 64
ENV_LEVELS = 6
_CHUNK = 256


@dataclass(frozen=True)
class EnvStack:
    """A prefiltered environment: (ENV_LEVELS + 1) * ENV_H rows x ENV_W x 4 float32 (alpha 1),
    the name it came from and the hash it is cached under."""

    texels: np.ndarray
    name: str
    key: str

    def layer(self, k: int) -> np.ndarray:
        return self.texels[k * ENV_H : (k + 1) * ENV_H]


def uv_direction(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(..., 3) unit world directions of equirectangular coordinates."""
    phi = (np.asarray(u) - 0.5) * 2 * np.pi
    theta = np.asarray(v) * np.pi
    s = np.sin(theta)
    return np.stack([s * np.sin(phi), np.cos(theta), -s * np.cos(phi)], axis=-1)


def direction_uv(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Equirectangular (u, v) of unit world directions (..., 3)."""
    u = 0.5 + np.arctan2(d[..., 0], -d[..., 2]) / (2 * np.pi)
    v = np.arccos(np.clip(d[..., 1], -1.0, 1.0)) / np.pi
    return u, v


def texel_directions(w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    """(h*w, 3) texel-centre directions and (h*w,) solid angles of a w x h equirect map."""
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h) + 0.5) / h
    uu, vv = np.meshgrid(u, v)
    d = uv_direction(uu, vv).reshape(-1, 3)
    dw = (2 * np.pi / w) * (
        np.cos(np.pi * np.arange(h) / h) - np.cos(np.pi * np.arange(1, h + 1) / h)
    )
    return d, np.repeat(dw, w)


def reduce(image: np.ndarray, w: int = SRC_W, h: int = SRC_H) -> np.ndarray:
    """(h, w, 3) float64 box-filtered copy of an (H, W, 3) equirect image (nearest rows and
    columns when the size is not a multiple; a smaller image is repeated up)."""
    a = np.asarray(image, np.float64)[..., :3]
    hh, ww = a.shape[:2]
    if hh % h == 0 and ww % w == 0:
        return a.reshape(h, hh // h, w, ww // w, 3).mean(axis=(1, 3))
    rows = np.minimum(((np.arange(h) + 0.5) * hh / h).astype(int), hh - 1)
    cols = np.minimum(((np.arange(w) + 0.5) * ww / w).astype(int), ww - 1)
    return a[rows][:, cols]


def _convolve(src: np.ndarray, weight_of: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    sd, sw = texel_directions(src.shape[1], src.shape[0])
    od, _ = texel_directions(ENV_W, ENV_H)
    sd, sw, od = sd.astype(np.float32), sw.astype(np.float32), od.astype(np.float32)
    radiance = src.reshape(-1, 3).astype(np.float32)
    out = np.empty((len(od), 3))
    for i in range(0, len(od), _CHUNK):
        c = od[i : i + _CHUNK] @ sd.T  # cos between output and source directions
        wgt = weight_of(c) * sw
        out[i : i + _CHUNK] = (wgt @ radiance) / wgt.sum(-1, keepdims=True)
    return out.reshape(ENV_H, ENV_W, 3)


def prefilter(image: np.ndarray) -> np.ndarray:
    """The stack's texels ((ENV_LEVELS + 1) * ENV_H, ENV_W, 4) float32 of an equirect image."""
    src = reduce(image)
    small = reduce(src, ENV_W, ENV_H)  # wide lobes: the layer's own resolution is enough
    layers = [small]
    for k in range(1, ENV_LEVELS):
        a2 = float(alpha_of(k / (ENV_LEVELS - 1))) ** 2

        def ggx(c: np.ndarray, a2: float = a2) -> np.ndarray:
            # n = v = r: h halves r and l, n.h = sqrt((1 + c) / 2); weight D(n.h) n.l
            nh2 = np.clip((1 + c) / 2, 0, 1)
            d = a2 / (np.pi * (nh2 * (a2 - 1) + 1) ** 2)
            return np.where(c > 0, d * c, 0.0)

        layers.append(_convolve(src if k <= 2 else small, ggx))
    layers.append(_convolve(small, lambda c: np.maximum(c, 0.0)))
    out = np.ones(((ENV_LEVELS + 1) * ENV_H, ENV_W, 4), np.float32)
    out[..., :3] = np.concatenate(layers)
    return out
