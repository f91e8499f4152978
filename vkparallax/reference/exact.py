"""`exact`: the exact hit of spec §1, the point every marching method approximates.

The smallest d >= 0 with d >= (1 - h(uv(d))) * height_scale, uv(d) = uv0 - (ex, ey)/ez * d,
h the bilinear filter of the height map's level 0 (no mip). It is found without sampling
steps, so no feature however thin is skipped: the ray is walked over the bilinear cells it
crosses (a cell spans four texel centres, where h is one bilinear patch); along a straight line
the patch is a quadratic in d, so within each cell the first crossing is a root of a quadratic,
solved in closed form (float64). All pixels walk together, one cell per iteration."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .march import MarchInput, MarchResult, register


@register("exact")
def march_exact(inp: MarchInput) -> MarchResult:
    """Exact first intersection of each pixel's ray with the height field."""
    hs = inp.height_scale
    step = -inp.e_ts[:, :2] / inp.e_ts[:, 2:3]  # d(uv)/d(depth)
    n = inp.count
    d, _ = first_crossing(
        inp.height.level0[..., 0],
        inp.uv0,
        step,
        np.zeros(n),
        np.full(n, hs),
        hs,
        advance=inp.advance,
    )
    return MarchResult(uv=inp.uv0 + d[:, None] * step, depth=d)


def first_crossing(
    heights: np.ndarray,
    uv0: np.ndarray,
    step: np.ndarray,
    d_start: np.ndarray,
    d_end: np.ndarray,
    height_scale: float,
    *,
    solid: bool = True,
    margin: float = 0.0,
    advance: Callable[[int], None] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Smallest d in [d_start, d_end] where the ray point uv0 + d*step (N, 2) at depth d is
    inside the solid (solid=True: d - (1 - h)*height_scale + margin >= 0) or in the air above
    it (solid=False: (1 - h)*height_scale - d - margin >= 0), h the bilinear filter of
    `heights` (H, W) with repeat addressing.

    Returns (d, found): d (N,) and found (N,) bool; where not found d = d_end."""
    th, tw = heights.shape
    n = len(uv0)
    sign = 1.0 if solid else -1.0
    # Texel-centre coordinates: cell (i, j) spans s in [i, i+1], t in [j, j+1].
    s0 = uv0[:, 0] * tw - 0.5
    t0 = uv0[:, 1] * th - 0.5
    ds = step[:, 0] * tw
    dt = step[:, 1] * th
    out_d = np.array(d_end, dtype=np.float64, copy=True)
    found = np.zeros(n, bool)

    idx = np.arange(n)
    d_in = np.asarray(d_start, np.float64).copy()
    s_in = s0 + ds * d_in
    t_in = t0 + dt * d_in
    ci = np.floor(s_in)
    cj = np.floor(t_in)
    # A start exactly on a cell edge while moving backwards belongs to the cell behind it.
    ci = np.where((s_in == ci) & (ds < 0), ci - 1, ci)
    cj = np.where((t_in == cj) & (dt < 0), cj - 1, cj)
    dend = np.asarray(d_end, np.float64).copy()
    sgn_s = np.sign(ds)
    sgn_t = np.sign(dt)

    while len(idx):
        s0_, t0_, ds_, dt_ = s0[idx], t0[idx], ds[idx], dt[idx]
        ns = _next_edge(ci, s0_, ds_)
        nt = _next_edge(cj, t0_, dt_)
        d_out = np.minimum(np.minimum(ns, nt), dend)
        d_out = np.maximum(d_out, d_in)
        length = d_out - d_in

        # The bilinear patch of this cell, along the ray: local a = s - ci, b = t - cj.
        i0 = np.mod(ci, tw).astype(np.int64)
        j0 = np.mod(cj, th).astype(np.int64)
        i1 = i0 + 1
        i1[i1 == tw] = 0
        j1 = j0 + 1
        j1[j1 == th] = 0
        h00 = heights[j0, i0].astype(np.float64)
        h10 = heights[j0, i1].astype(np.float64)
        h01 = heights[j1, i0].astype(np.float64)
        h11 = heights[j1, i1].astype(np.float64)
        a0 = np.clip(s0_ + ds_ * d_in - ci, 0.0, 1.0)
        b0 = np.clip(t0_ + dt_ * d_in - cj, 0.0, 1.0)
        k1 = h10 - h00
        k2 = h01 - h00
        k3 = h00 - h10 - h01 + h11
        # f(tau) = sign*(d_in + tau - hs + hs*h(tau) + margin), tau in [0, length]
        h_at = h00 + k1 * a0 + k2 * b0 + k3 * a0 * b0
        qa = sign * height_scale * k3 * ds_ * dt_
        qb = sign * (1.0 + height_scale * (k1 * ds_ + k2 * dt_ + k3 * (a0 * dt_ + b0 * ds_)))
        qc = sign * (d_in - height_scale + height_scale * h_at + margin)
        tau = _first_root(qa, qb, qc, length)
        hit = np.isfinite(tau)
        done = hit | (d_out >= dend)

        rows = idx[hit]
        out_d[rows] = d_in[hit] + tau[hit]
        found[rows] = True
        if advance is not None:
            advance(int(done.sum()))

        keep = ~done
        # Step into the next cell: across whichever edge comes first (both at a corner).
        cross_s = keep & (ns <= d_out)
        cross_t = keep & (nt <= d_out)
        ci = (ci + np.where(cross_s, sgn_s[idx], 0.0))[keep]
        cj = (cj + np.where(cross_t, sgn_t[idx], 0.0))[keep]
        d_in = d_out[keep]
        dend = dend[keep]
        idx = idx[keep]
    return out_d, found


def _next_edge(c: np.ndarray, x0: np.ndarray, dx: np.ndarray) -> np.ndarray:
    """Depth at which x0 + dx*d leaves the cell [c, c+1] (inf if dx = 0); computed from the
    ray origin each time, so no error accumulates along long walks."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(dx != 0, (c + (dx > 0) - x0) / dx, np.inf)


def _first_root(a: np.ndarray, b: np.ndarray, c: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Smallest tau in [0, length] with a*tau^2 + b*tau + c >= 0, NaN if none (vectorised).

    c >= 0 gives 0. Otherwise f starts negative and the answer is its smallest root in the
    interval; roots come from the cancellation-free form q = -(b + sign(b) sqrt(disc))/2,
    roots q/a and c/q (which also covers a = 0). If rounding loses a root that the end value
    f(length) >= 0 proves, the end is returned."""
    out = np.full(a.shape, np.nan)
    out[c >= 0] = 0.0
    neg = c < 0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        disc = b * b - 4.0 * a * c
        sq = np.sqrt(np.maximum(disc, 0.0))
        q = -0.5 * (b + np.copysign(sq, b))
        r1 = q / a
        r2 = c / q
        ok = disc >= 0
        eps = 1e-12 * np.maximum(length, 1e-300)
        best = np.full(a.shape, np.inf)
        for r in (r1, r2):
            good = ok & np.isfinite(r) & (r >= -eps) & (r <= length + eps)
            best = np.where(good & (r < best), r, best)
        end = a * length * length + b * length + c
        best = np.where(
            np.isfinite(best), np.clip(best, 0.0, length), np.where(end >= 0, length, np.nan)
        )
    out[neg] = best[neg]
    return out
