"""The linear layer search that `steep`, `relief` and `secant` share with `pom` (spec §3's
sample count, ray heights r_k = 1 - k/n, samples at uv0 + (k/n)*offset_max), emulated as the
shaders do it: float32 decisions h_k >= r_k, trilinear lookups at the pixel's height LOD."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .march import MarchInput, angle_sample_count


@dataclass
class Bracket:
    """Per pixel, after the linear search: the first layer k with h_k >= r_k.

    top:  (N,) bool, h_0 >= 1: the hit is the plane point itself (f = 0).
    found:(N,) bool, some layer k >= 1 hit (False: float error only, the shaders use f = 1).
    lo, hi: (N,) depth fractions (k-1)/n and k/n (meaningful where `found`).
    g_lo, g_hi: (N,) h - r at lo (< 0) and at hi (>= 0).
    step: (N,) 1/n.
    """

    top: np.ndarray
    found: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    g_lo: np.ndarray
    g_hi: np.ndarray
    step: np.ndarray


def height_at(inp: MarchInput, rows: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(len(rows),) float32: the height at depth fraction f on the rays of `rows`."""
    uv = inp.uv0[rows] + f.astype(np.float64)[:, None] * inp.offset_max[rows]
    return inp.height.trilinear(uv, inp.height_lod[rows])[:, 0].astype(np.float32)


def linear_search(inp: MarchInput, *, advance: bool = True) -> Bracket:
    """March every pixel's layers until its first hit (pom's loop without the final
    intersection). `advance`: report pixels as resolved here (False when a refinement
    follows that reports them)."""
    n_all = angle_sample_count(inp.scene, inp.e_ts[:, 2])
    step32 = np.float32(1.0) / n_all.astype(np.float32)
    count = inp.count
    br = Bracket(
        top=np.zeros(count, bool),
        found=np.zeros(count, bool),
        lo=np.zeros(count),
        hi=np.ones(count),
        g_lo=np.zeros(count),
        g_hi=np.zeros(count),
        step=step32.astype(np.float64),
    )
    h = height_at(inp, np.arange(count), np.zeros(count))
    br.top = h >= np.float32(1.0)
    if advance:
        inp.advance(int(br.top.sum()))
    active = np.flatnonzero(~br.top)
    prev_g = (h - np.float32(1.0))[active]
    k = 0
    while len(active):
        k += 1
        st = step32[active]
        r = np.float32(1.0) - np.float32(k) * st
        h = height_at(inp, active, k * st.astype(np.float64))
        last = k >= n_all[active]
        real = h >= r
        stop = real | last
        rows = active[real]
        br.found[rows] = True
        br.lo[rows] = (k - 1) * st[real]
        br.hi[rows] = k * st[real]
        br.g_lo[rows] = prev_g[real]
        br.g_hi[rows] = (h - r)[real]
        if advance:
            inp.advance(int(stop.sum()))
        keep = ~stop
        active, prev_g = active[keep], (h - r)[keep]
    return br
