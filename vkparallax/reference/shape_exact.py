"""The exact hit on a closed shape (spec §6): the smallest t >= 0 at which the eye ray enters
the displaced solid S = {p inside the base shape : depth(p) >= (1 - h(uv(p))) * height_scale * R},
h the bilinear filter of the height map's level 0 with repeat addressing.

Along the ray f(t) = depth(p(t)) - (1 - h(uv(p(t)))) * height_scale * R is >= 0 exactly inside
S (outside the base shape depth < 0, so f < 0 there: no special case for leaving and
re-entering the torus). f is sampled from the ray's entry into the base shape to its entry
into the inset by height_scale * R (where f >= 0 for certain) or, if it misses the inset, to
its last point on the base shape. Each step is STEP_TEXELS of the smallest world length of a
texel at the current point (shorter where the mapping squeezes texels: the sphere's poles, the
torus' inner equator), so the bilinear patches of h, which the ray crosses one texel at a time,
are each sampled several times. The first sample with f >= 0 brackets the entry with the one
before it, and BISECT_STEPS bisections take it to ~1e-9 of a step. The search is vectorised:
all rays advance together, CHUNK samples per round."""

from __future__ import annotations

import numpy as np

from .sampling import Sampler
from .shape_rays import entry, span
from .shapes import locate, uv_lengths

STEP_TEXELS = 0.25
"""A step is at most this fraction of a texel (the shortest texel side at the current point)."""

MIN_SQUEEZE = 1.0 / 16.0
"""A texel is taken as no shorter than this fraction of its length on the reference line
(bounds the work near the sphere's poles, where u-texels shrink to nothing)."""

CHUNK = 16
"""Samples per ray per round of the vectorised search."""

BISECT_STEPS = 32
"""Bisections of a bracketed entry: the bracket shrinks to 2^-32 of a step."""

INSIDE_EPS = 1e-12
"""f >= -INSIDE_EPS counts as inside S (a ray entering on a height-1 texel hits at the base
surface despite rounding in depth)."""


def exact_hits(
    shape: str,
    eye: np.ndarray,
    dirs: np.ndarray,
    t_base: np.ndarray,
    height: Sampler,
    tiling: float,
    shell: float,
    repeat: float,
) -> np.ndarray:
    """(N,) the t of each ray's entry into S (NaN where the ray crosses the shell without
    entering it). dirs (N, 3) unit directions of rays that enter the base shape at t_base (N,);
    shell = height_scale * R (world units); repeat = R."""
    n = len(dirs)
    if shell <= 0:
        return t_base.copy()
    t_inset = entry(shape, shell, eye, dirs)
    _, t_last = span(shape, eye, dirs)
    t_end = np.where(np.isfinite(t_inset), t_inset, t_last)
    tw, th = height.size
    texel = repeat / max(tw, th)
    h0 = np.asarray(height.level0[..., 0], np.float64)

    def f(t: np.ndarray, rows: np.ndarray) -> np.ndarray:
        dr = dirs[rows].reshape((len(rows),) + (1,) * (t.ndim - 1) + (3,))
        p = eye + t[..., None] * dr
        loc = locate(shape, p.reshape(-1, 3), tiling)
        h = _bilinear(h0, loc.uv)
        return (loc.depth - (1.0 - h) * shell).reshape(t.shape)

    def step(t: np.ndarray, rows: np.ndarray) -> np.ndarray:
        p = eye + t[:, None] * dirs[rows]
        loc = locate(shape, p, tiling)
        lengths = uv_lengths(shape, p, loc.region, tiling) / np.array([tw, th], np.float64)
        return STEP_TEXELS * np.maximum(lengths.min(-1), MIN_SQUEEZE * texel)

    out = np.full(n, np.nan)
    rows = np.flatnonzero(np.isfinite(t_base))
    t = t_base[rows]
    first = f(t, rows) >= -INSIDE_EPS
    out[rows[first]] = t[first]
    rows, t = rows[~first], t[~first]
    lo_all, hi_all, hit_rows = [], [], []
    k = np.arange(1, CHUNK + 1, dtype=np.float64)
    while len(rows):
        end = t_end[rows]
        ts = np.minimum(t[:, None] + step(t, rows)[:, None] * k, end[:, None])
        vals = f(ts, rows)
        at_end = ts >= end[:, None]
        inset_end = at_end & np.isfinite(t_inset[rows])[:, None]
        inside = (vals >= -INSIDE_EPS) | inset_end
        any_in = inside.any(-1)
        kk = np.argmax(inside, axis=-1)
        prev = np.where(kk > 0, ts[np.arange(len(rows)), kk - 1], t)
        lo_all.append(prev[any_in])
        hi_all.append(ts[np.arange(len(rows)), kk][any_in])
        hit_rows.append(rows[any_in])
        done = any_in | at_end[:, -1]
        rows, t = rows[~done], ts[~done, -1]
    if hit_rows:
        rows = np.concatenate(hit_rows)
        lo, hi = np.concatenate(lo_all), np.concatenate(hi_all)
        for _ in range(BISECT_STEPS):
            mid = 0.5 * (lo + hi)
            ins = f(mid, rows) >= -INSIDE_EPS
            hi = np.where(ins, mid, hi)
            lo = np.where(ins, lo, mid)
        out[rows] = hi
    return out


def _bilinear(h: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear filter of level-0 heights (H, W) at uv (..., 2), repeat addressing (float64)."""
    th, tw = h.shape
    x = uv[:, 0] * tw - 0.5
    y = uv[:, 1] * th - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = x - x0, y - y0
    i0 = np.mod(x0, tw).astype(np.int64)
    j0 = np.mod(y0, th).astype(np.int64)
    i1 = np.where(i0 + 1 == tw, 0, i0 + 1)
    j1 = np.where(j0 + 1 == th, 0, j0 + 1)
    top = h[j0, i0] * (1 - fx) + h[j0, i1] * fx
    bottom = h[j1, i0] * (1 - fx) + h[j1, i1] * fx
    return top * (1 - fy) + bottom * fy
