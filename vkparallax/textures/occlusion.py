"""Environment occlusion into the ORM texture's alpha (spec §7.4, docs/pbr.md): from the
height field's horizons (per texel the steepest rise in 8 azimuths, made on the device by
glsl/horizon.comp, or by the numpy twin in vkparallax/reference/occlusion.py) and the height
scale D, the cosine-weighted visibility of the environment per texel, written into the alpha
channel of the material's ORM texture with its own mips.

Why there: on lavapipe every texture fetch costs every lane (measured: a fetch of its own,
even one nearest RGBA32UI texel, cost 7 % of a 1080p pbr frame), while the ORM texel is
fetched anyway and its alpha was unused. The mips filter the visibility at a distance as
the other maps are filtered; the visibility depends on D, so a new height scale makes a new
texture (milliseconds for a 1K map: the search, the expensive part, is not repeated)."""

from __future__ import annotations

import numpy as np

from .maps import array_map
from .material import TextureData
from .mips import texel_levels


def visibility(slopes: np.ndarray, height_scale: float) -> np.ndarray:
    """(...) float32 the model's visibility from (..., 8) slopes (height per uv unit): in each
    azimuth the horizon stands atan(D s) above the tangent plane and the cosine-weighted
    fraction of the hemisphere above it is cos^2 = 1 / (1 + (D s)^2); their mean."""
    s = np.asarray(slopes, np.float64) * float(height_scale)
    return (1.0 / (1.0 + s * s)).mean(-1).astype(np.float32)


def _resample(sky: np.ndarray, width: int, height: int) -> np.ndarray:
    """(height, width) bilinear lookups of the (h, w) grid at the texel centres of another
    grid covering the same repeat (repeat addressing); the grid itself at its own size."""
    h, w = sky.shape
    if (w, h) == (width, height):
        return sky
    x = (np.arange(width) + 0.5) * (w / width) - 0.5
    y = (np.arange(height) + 0.5) * (h / height) - 0.5
    x0, y0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    fx, fy = (x - x0)[None, :], (y - y0)[:, None]
    i0, i1 = x0 % w, (x0 + 1) % w
    j0, j1 = (y0 % h)[:, None], ((y0 + 1) % h)[:, None]
    top = sky[j0, i0] * (1 - fx) + sky[j0, i1] * fx
    bottom = sky[j1, i0] * (1 - fx) + sky[j1, i1] * fx
    return (top * (1 - fy) + bottom * fy).astype(np.float32)


def orm_with_sky(orm: TextureData | None, sky: np.ndarray) -> TextureData:
    """The ORM texture with the visibility grid `sky` (H, W) in its alpha, every level (RGB
    bit for bit as before); without an ORM map one at the grid's size, RGB 1 (what the 1x1
    white stand-in reads)."""
    if orm is None:
        h, w = sky.shape
        fmt, dtype = "R8G8B8A8_UNORM", np.uint8
        levels = None
    else:
        (w, h), fmt, levels = orm.size, orm.format, orm.levels
        dtype = levels[0].dtype.type
    a = _resample(np.clip(sky, 0.0, 1.0).astype(np.float32), w, h)
    alpha = texel_levels(array_map(a).bands(), w, h, 1, dtype)
    if levels is None:
        top = np.iinfo(dtype).max
        levels = [np.full(lv.shape[:2] + (4,), top, dtype) for lv in alpha]
    out = []
    for lv, al in zip(levels, alpha, strict=True):
        lv = lv.copy()
        lv[..., 3] = al[..., 0]
        out.append(lv)
    return TextureData(fmt, out)
