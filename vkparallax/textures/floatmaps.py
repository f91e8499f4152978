"""What the float values of a map file mean (OpenEXR and float TIFF maps are read by
imageio/exr.py and imageio/tiff.py as float32, as stored): a data map is clipped to 0..1, a
signed normal map (any value below 0) is re-encoded as n * 0.5 + 0.5 by `as_encoded_normals`,
a float colour map is linear and is sRGB-encoded to 16 bits by `srgb16`.
"""

from __future__ import annotations

import numpy as np

from ..imageio.bands import band_rows
from ..imageio.images import LoadedImage


def as_encoded_normals(img: LoadedImage) -> LoadedImage:
    """A float normal map holding signed vectors (any value below 0) as n * 0.5 + 0.5, the
    encoding an 8-bit normal map has; a float map already in 0..1 as is."""
    if img.data.dtype != np.float32 or float(img.data[..., :3].min()) >= 0.0:
        return img
    out = img.data.copy()
    out[..., :3] = np.clip(out[..., :3] * 0.5 + 0.5, 0.0, 1.0)
    return LoadedImage(img.path, out, img.mode, img.bits)


def srgb16(img: LoadedImage) -> LoadedImage:
    """A float (linear) colour map sRGB-encoded to uint16, a band at a time; others as is."""
    if img.data.dtype != np.float32:
        return img
    a = img.data
    out = np.empty(a.shape, np.uint16)
    step = band_rows(a.shape[1], a.shape[2])
    colour = min(3, a.shape[2]) if img.mode not in ("L", "LA") else 1
    for r0 in range(0, a.shape[0], step):
        x = np.clip(a[r0 : r0 + step].astype(np.float64), 0.0, 1.0)
        c = x[..., :colour]
        x[..., :colour] = np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)
        out[r0 : r0 + step] = np.rint(x * 65535)
    return LoadedImage(img.path, out, img.mode, 16)
