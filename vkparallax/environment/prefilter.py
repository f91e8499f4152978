"""Prefiltering an equirectangular environment into the stack the shader samples.

Equirectangular directions (environment/equirect.py: the input files, the built-ins and
`--background environment`; world +Y up): u = 0.5 + atan2(d.x, -d.z) / 2pi (the image's
centre column looks along -Z, away from the default camera), v = acos(d.y) / pi (row 0 is
the zenith). `--environment-rotation`
turns the environment about +Y (applied to the direction before the lookup, in the shader and
the reference alike).

The stack: ENV_LEVELS specular layers for roughness k / (ENV_LEVELS - 1), each the
environment convolved with the GGX lobe around the reflection direction (Karis' n = v = r
assumption: weight D(n.h) * n.l over the source texels' solid angles), each an octahedral
map (`direction_octa`: +Y at the centre of the square, -Y at its corners; no trigonometry to
look up) with a one-texel border copied from across the square's edges (so bilinear
filtering is seamless), in one texture (RGB9E5 shared-exponent texels: environment/rgb9e5.py;
`texels` holds their float values, alpha 1; `Layout` says where each layer is). Layer 0 (a
mirror) is the source itself sampled bilinearly at `mirror_size` texels a side (about as
many texels as the source, at most MIRROR_MAX), so a mirror shows the environment at its
resolution; layers 1.. are ENV_N x ENV_N (ENV_B with the border) side by side below it. The
sums are exact over the source texels (no sampling noise); the rough layers' source is the
environment reduced to SRC_W x SRC_H by box filtering, the wide lobes (roughness >= 0.6) a
further reduced 64 x 32 copy. The diffuse term is not a layer: a low-degree polynomial in
the normal (environment/irradiance.py: spherical harmonics), fitted to the same source."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from . import rgb9e5
from .dfg import alpha_of
from .equirect import bilinear
from .equirect import direction_uv as direction_uv
from .equirect import texel_directions as texel_directions
from .equirect import uv_direction as uv_direction
from .irradiance import fit
from .layout import ENV_B as ENV_B
from .layout import ENV_LEVELS, ENV_N, MIRROR_MAX, Layout

if TYPE_CHECKING:
    from .sun import Sun

SRC_W, SRC_H = 128, 64
_CHUNK = 256


def mirror_size(w: int, h: int) -> int:
    """Interior texels a side of layer 0 for a w x h equirect source: about as many texels
    as it has (sqrt(w h) rounded up), between ENV_N and MIRROR_MAX."""
    return int(min(max(math.ceil(math.sqrt(w * h)), ENV_N), MIRROR_MAX))


@dataclass(frozen=True)
class EnvStack:
    """A prefiltered environment: its texels (Layout.shape x 4 float32, alpha 1), the
    (N_TERMS, 3) coefficients of its irradiance / pi (environment/irradiance.py), the name
    it came from, the hash it is cached under, and under `--sun auto` the sun taken out of
    it (environment/sun.py; None: none found, or not asked)."""

    texels: np.ndarray
    irradiance: np.ndarray
    name: str
    key: str
    sun: Sun | None = None

    @property
    def layout(self) -> Layout:
        return Layout.of(self.texels)

    def layer(self, k: int) -> np.ndarray:
        """Layer k with its border (side x side x 4)."""
        lay = self.layout
        x, y = lay.origin(k)
        n = lay.side(k)
        return self.texels[y : y + n, x : x + n]


def _sign(x: np.ndarray) -> np.ndarray:
    return np.where(x >= 0, 1.0, -1.0)  # (+1 at 0, as the shader's step)


def direction_octa(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Octahedral (u, v) in [0, 1] of unit world directions (..., 3): (x, z) / (|x|+|y|+|z|),
    the lower hemisphere folded out over the square's corners (glsl/pbr.glsl's octa)."""
    d = np.asarray(d, np.float64)
    l1 = np.abs(d).sum(-1)
    p, q = d[..., 0] / l1, d[..., 2] / l1
    fp, fq = (1 - np.abs(q)) * _sign(p), (1 - np.abs(p)) * _sign(q)
    low = d[..., 1] < 0
    return 0.5 + 0.5 * np.where(low, fp, p), 0.5 + 0.5 * np.where(low, fq, q)


def octa_direction(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(..., 3) unit world directions of octahedral coordinates (the inverse)."""
    p, q = 2 * np.asarray(u, np.float64) - 1, 2 * np.asarray(v, np.float64) - 1
    y = 1 - np.abs(p) - np.abs(q)
    low = y < 0
    x = np.where(low, (1 - np.abs(q)) * _sign(p), p)
    z = np.where(low, (1 - np.abs(p)) * _sign(q), q)
    d = np.stack([x, y, z], axis=-1)
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def octa_texel_directions(n: int = ENV_N) -> np.ndarray:
    """(n * n, 3) directions of an n x n layer's interior texel centres, row-major."""
    c = (np.arange(n) + 0.5) / n
    uu, vv = np.meshgrid(c, c)
    return octa_direction(uu, vv).reshape(-1, 3)


def with_border(layer: np.ndarray) -> np.ndarray:
    """(ENV_B, ENV_B, C) of an (ENV_N, ENV_N, C) octahedral map: across each edge of the
    square the map continues mirrored (the texel beside (0, j) outside is (0, N-1-j)), and a
    corner's neighbour is the opposite corner."""
    n = layer.shape[0]
    idx = np.arange(-1, n + 1)
    flip = np.where((idx < 0) | (idx >= n), True, False)
    i = np.clip(idx, 0, n - 1)
    rows, cols = np.meshgrid(i, i, indexing="ij")
    out_r, out_c = np.meshgrid(flip, flip, indexing="ij")
    # outside in rows: mirror the column; outside in columns: mirror the row
    cols = np.where(out_r, n - 1 - cols, cols)
    rows = np.where(out_c, n - 1 - rows, rows)
    return layer[rows, cols]


def sample_equirect(img: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(N, 3) bilinear samples of an equirect image at unit directions (N, 3) (columns wrap,
    rows clamp)."""
    return bilinear(img, *direction_uv(d))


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
    od = octa_texel_directions()
    sd, sw, od = sd.astype(np.float32), sw.astype(np.float32), od.astype(np.float32)
    radiance = src.reshape(-1, 3).astype(np.float32)
    out = np.empty((len(od), 3))
    for i in range(0, len(od), _CHUNK):
        c = od[i : i + _CHUNK] @ sd.T  # cos between output and source directions
        wgt = weight_of(c) * sw
        out[i : i + _CHUNK] = (wgt @ radiance) / wgt.sum(-1, keepdims=True)
    return out.reshape(ENV_N, ENV_N, 3)


def mirror_layer(image: np.ndarray, n: int) -> np.ndarray:
    """(n, n, 3) layer 0: the full-resolution equirect image sampled bilinearly at the
    texel centres of an n x n octahedral map (in bands of rows: bounded memory)."""
    c = (np.arange(n) + 0.5) / n
    out = np.empty((n, n, 3))
    for i in range(0, n, 128):
        uu, vv = np.meshgrid(c, c[i : i + 128])
        d = octa_direction(uu, vv).reshape(-1, 3)
        out[i : i + 128] = sample_equirect(image, d).reshape(-1, n, 3)
    return out


def prefilter(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The stack's texels (Layout.shape x 4) float32 and the (N_TERMS, 3) irradiance
    coefficients of an equirect image."""
    src = reduce(image)
    small = reduce(src, 64, 32)  # wide lobes: a coarser source is enough
    lay = Layout(mirror_size(image.shape[1], image.shape[0]))
    layers = [mirror_layer(np.asarray(image)[..., :3], lay.mirror)]
    for k in range(1, ENV_LEVELS):
        a2 = float(alpha_of(k / (ENV_LEVELS - 1))) ** 2

        def ggx(c: np.ndarray, a2: float = a2) -> np.ndarray:
            # n = v = r: h halves r and l, n.h = sqrt((1 + c) / 2); weight D(n.h) n.l
            nh2 = np.clip((1 + c) / 2, 0, 1)
            d = a2 / (np.pi * (nh2 * (a2 - 1) + 1) ** 2)
            return np.where(c > 0, d * c, 0.0)

        layers.append(_convolve(src if k <= 2 else small, ggx))
    out = np.zeros((*lay.shape, 4), np.float32)
    out[..., 3] = 1.0
    for k, layer in enumerate(layers):
        x, y = lay.origin(k)
        n = lay.side(k)
        # rounded to the texture's shared-exponent format (environment/rgb9e5.py)
        out[y : y + n, x : x + n, :3] = rgb9e5.round_trip(with_border(layer))
    sd, sw = texel_directions(SRC_W, SRC_H)
    return out, fit(src.reshape(-1, 3), sd, sw)
