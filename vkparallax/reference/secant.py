"""`secant`: pom's linear layer search, then secant (false-position) refinement with early
exit, as glsl/march.glsl's refine_secant (the iteration of Risser et al.'s "interval mapping" and of
Tatarchuk's POM refinement, kept bracketed so it cannot leave the interval).

With the bracket [lo, hi] and g = h - r at its ends (g_lo < 0 <= g_hi), each of at most
`refine_steps` iterations takes the secant point fm = lo + g_lo/(g_lo - g_hi)*(hi - lo),
samples g(fm), and stops there if |g(fm)| <= SECANT_EPS; otherwise fm replaces the end of
the same sign. After the last iteration the hit is the secant point of the final bracket
(with refine_steps 0 this is exactly pom)."""

from __future__ import annotations

import numpy as np

from .layers import height_at, linear_search
from .march import MarchInput, MarchResult, register

SECANT_EPS = 1.0 / 1024.0
"""|h - r| (height units) at which a secant point is accepted as the hit (glsl/constants.glsl)."""


def _secant_point(lo: np.ndarray, hi: np.ndarray, g_lo: np.ndarray, g_hi: np.ndarray):
    t = g_lo / (g_lo - g_hi)
    return lo + t * (hi - lo)


@register("secant")
def march_secant(inp: MarchInput) -> MarchResult:
    br = linear_search(inp, advance=False)
    rows = np.flatnonzero(br.found)
    lo, hi = br.lo[rows].astype(np.float32), br.hi[rows].astype(np.float32)
    g_lo, g_hi = br.g_lo[rows].astype(np.float32), br.g_hi[rows].astype(np.float32)
    out = np.full(len(rows), np.nan, np.float32)
    live = np.arange(len(rows))
    for _ in range(inp.scene.refine_steps):
        if not len(live):
            break
        fm = _secant_point(lo[live], hi[live], g_lo[live], g_hi[live])
        gm = height_at(inp, rows[live], fm) - (np.float32(1.0) - fm)
        stop = np.abs(gm) <= np.float32(SECANT_EPS)
        out[live[stop]] = fm[stop]
        inside = gm >= 0
        sel = live[inside]
        hi[sel], g_hi[sel] = fm[inside], gm[inside]
        sel = live[~inside]
        lo[sel], g_lo[sel] = fm[~inside], gm[~inside]
        live = live[~stop]
    out[live] = _secant_point(lo[live], hi[live], g_lo[live], g_hi[live])
    f = np.where(br.top, 0.0, 1.0)
    f[rows] = out
    inp.advance(inp.count)
    return MarchResult(uv=inp.uv0 + f[:, None] * inp.offset_max, depth=f * inp.height_scale)
