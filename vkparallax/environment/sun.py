"""`--sun auto` (spec §7.4, docs/pbr.md "Light from the HDRI"): the dominant light of an
environment -- its brightest compact region -- taken out of the image and made the
shadow-casting directional light, so that the POM self-shadows fall where the HDRI's sun
says and its energy is not counted twice.

The extraction (`extract`, host numpy, shared by both renderers):

1. luminance Y = 0.2126 R + 0.7152 G + 0.0722 B per equirect pixel, each pixel's solid angle
   its row's;
2. the threshold: the larger of the solid-angle-weighted 99.9th percentile of Y (on a copy
   at most QUANTILE_W wide) and SUN_FRACTION of the brightest pixel's Y;
3. the region: the pixels above the threshold connected (8 neighbours, columns wrapping) to
   the brightest pixel, then grown by FRINGE pixels (the disc's anti-aliased edge);
   not compact -- more than MAX_SOLID_ANGLE steradians -- means no sun;
4. the surrounding level: the per-channel median of a RING-pixel ring around the region;
5. the sun: irradiance E (RGB) = sum over the region of (L - level) dw, the direction the
   unit vector of sum (Y - Y_level) w dw (the excess-luminance-weighted centroid);
6. the environment without it: the region's pixels set to the level, before the prefilter
   and the irradiance fit, so environment + sun irradiance on any plane equals the
   original's up to the region's spread about its centroid (tests/test_sun.py).

The connected component is grown here in numpy (a frontier of pixel indices, each step its
8 neighbours under the mask) because the project has no image-processing dependency
(scipy.ndimage.label would do it) and the region is small: the work is proportional to it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scene import Scene
from .equirect import uv_direction

LUMA = np.array([0.2126, 0.7152, 0.0722])
QUANTILE = 0.999
QUANTILE_W = 1024
SUN_FRACTION = 0.02
MAX_SOLID_ANGLE = 0.1
"""Steradians (a cone of about 10 degrees' radius): a larger bright region is not a sun."""
FRINGE = 1
RING = 2


@dataclass(frozen=True)
class Sun:
    """The extracted light in the environment's own frame: unit direction toward it, its
    RGB irradiance on a plane facing it, and the region's solid angle (sr)."""

    direction: tuple[float, float, float]
    irradiance: tuple[float, float, float]
    solid_angle: float

    @property
    def intensity(self) -> float:
        """The irradiance's luminance (the light's --light-intensity)."""
        return float(np.dot(self.irradiance, LUMA))


def _grow(mask: np.ndarray, seeds: np.ndarray, limit: int | None = None) -> np.ndarray:
    """Flat indices of the pixels of `mask` (H, W) 8-connected to `seeds` (columns wrap,
    rows stop at the poles); stops early once more than `limit` pixels are found."""
    h, w = mask.shape
    flat = mask.ravel()
    seen = np.zeros(h * w, bool)
    seen[seeds] = True
    frontier = np.asarray(seeds, np.int64)
    found = [frontier]
    count = len(frontier)
    offsets = [(dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx]
    while len(frontier):
        y, x = np.divmod(frontier, w)
        nxt = []
        for dy, dx in offsets:
            yy = y + dy
            ok = (yy >= 0) & (yy < h)
            idx = yy[ok] * w + (x[ok] + dx) % w
            nxt.append(idx)
        cand = np.unique(np.concatenate(nxt))
        cand = cand[flat[cand] & ~seen[cand]]
        seen[cand] = True
        found.append(cand)
        count += len(cand)
        frontier = cand
        if limit is not None and count > limit:
            break
    return np.concatenate(found)


def _row_solid_angles(w: int, h: int) -> np.ndarray:
    """(h,) the solid angle of one pixel of each row of a w x h equirect map (as
    equirect.texel_directions, without the directions of every pixel)."""
    t = np.pi * np.arange(h + 1) / h
    return (2 * np.pi / w) * (np.cos(t[:-1]) - np.cos(t[1:]))


def _quantile(lum: np.ndarray) -> float:
    """The solid-angle-weighted QUANTILE of an (H, W) luminance map, taken on a copy at most
    QUANTILE_W wide (block means: a threshold needs no more, and a sort of every pixel of an
    8K HDRI takes seconds)."""
    h, w = lum.shape
    f = max(1, w // QUANTILE_W)
    if f > 1 and h % f == 0 and w % f == 0:
        lum = lum.reshape(h // f, f, w // f, f).mean(axis=(1, 3))
    elif f > 1:
        lum = lum[::f, ::f]
    hh, ww = lum.shape
    flat = lum.ravel()
    order = np.argsort(flat)
    cum = np.cumsum(np.repeat(_row_solid_angles(ww, hh), ww)[order])
    return float(flat[order][min(int(np.searchsorted(cum, QUANTILE * cum[-1])), len(flat) - 1)])


def _dilate(h: int, w: int, idx: np.ndarray, steps: int) -> np.ndarray:
    """`idx` grown by `steps` pixels (8 neighbours, columns wrapping)."""
    out = np.asarray(idx, np.int64)
    for _ in range(steps):
        y, x = np.divmod(out, w)
        parts = [out]
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                yy = y + dy
                ok = (yy >= 0) & (yy < h)
                parts.append(yy[ok] * w + (x[ok] + dx) % w)
        out = np.unique(np.concatenate(parts))
    return out


def extract(image: np.ndarray) -> tuple[Sun | None, np.ndarray]:
    """(the sun, or None where the environment has no compact bright region; the (H, W, 3)
    float32 environment with the region replaced by its surrounding level) of an equirect
    radiance image."""
    img = np.asarray(image, np.float32)[..., :3]
    h, w = img.shape[:2]
    lum = img.astype(np.float64) @ LUMA
    row_sw = _row_solid_angles(w, h)
    sw = np.repeat(row_sw, w)
    flat = lum.ravel()
    top = int(np.argmax(flat))
    if not flat[top] > 0:
        return None, img
    thr = max(_quantile(lum), SUN_FRACTION * float(flat[top]))
    limit_px = int(MAX_SOLID_ANGLE / row_sw.min()) + 1  # (an upper bound on the pixel count)
    core = _grow(lum >= thr, np.array([top]), limit_px)
    region = _dilate(h, w, core, FRINGE)
    if sw[region].sum() > MAX_SOLID_ANGLE:
        return None, img
    ring = np.setdiff1d(_dilate(h, w, region, RING), region)
    pix = img.reshape(-1, 3).astype(np.float64)
    level = np.median(pix[ring], axis=0) if len(ring) else np.zeros(3)
    excess = pix[region] - level
    e = (excess * sw[region, None]).sum(0)
    y, x = np.divmod(region, w)
    dirs = uv_direction((x + 0.5) / w, (y + 0.5) / h)
    wl = np.maximum(excess @ LUMA, 0.0) * sw[region]
    c = (dirs * wl[:, None]).sum(0)
    if not (float(e @ LUMA) > 0 and np.linalg.norm(c) > 0):
        return None, img
    d = c / np.linalg.norm(c)
    out = img.copy().reshape(-1, 3)
    out[region] = level.astype(np.float32)
    sun = Sun(
        (float(d[0]), float(d[1]), float(d[2])),
        (float(e[0]), float(e[1]), float(e[2])),
        float(sw[region].sum()),
    )
    return sun, out.reshape(h, w, 3)


def world_direction(scene: Scene, d: tuple[float, float, float]) -> tuple[float, float, float]:
    """A direction in the environment's frame turned into the world's: the inverse of the
    lookup's --environment-rotation (r = (c x + s z, y, -s x + c z))."""
    a = math.radians(scene.environment_rotation)
    c, s = math.cos(a), math.sin(a)
    return (c * d[0] - s * d[2], d[1], s * d[0] + c * d[2])


def uses_sun(scene: Scene) -> bool:
    """Whether the scene's environment is prefiltered without its sun (`--sun auto` under
    pbr with an environment)."""
    return scene.sun == "auto" and scene.shading == "pbr" and scene.environment != "none"
