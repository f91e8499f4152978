"""Equirectangular directions (the input files, the built-ins, `--background environment` and
the source of the prefilter and of the irradiance fit; world +Y up): u = 0.5 + atan2(d.x,
-d.z) / 2pi (the image's centre column looks along -Z, away from the default camera), v =
acos(d.y) / pi (row 0 is the zenith)."""

from __future__ import annotations

import numpy as np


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


def bilinear(img: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Bilinear samples of an (H, W, C) equirect image at (u, v) of any shape (columns wrap,
    rows clamp): the prefilter's source lookups and `--background environment`."""
    h, w = img.shape[:2]
    x = u * w - 0.5
    y = np.clip(v * h - 0.5, 0, h - 1)
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[..., None], (y - y0)[..., None]
    i0 = np.mod(x0, w).astype(int)
    i1 = (i0 + 1) % w
    j0 = y0.astype(int)
    j1 = np.minimum(j0 + 1, h - 1)
    top = img[j0, i0] * (1 - fx) + img[j0, i1] * fx
    bottom = img[j1, i0] * (1 - fx) + img[j1, i1] * fx
    return top * (1 - fy) + bottom * fy
