"""`cone`: conservative cone step mapping against the *bilinear* height field, emulated as
glsl/march_cone.glsl does it, and the cone map itself as glsl/cone.comp computes it (the
numpy twin that the device's map is tested against). Definitions: docs/methods.md.

Cells. In texel-centre coordinates (s, t) = uv * size - 0.5, cell (i, j) spans
[i, i+1] x [j, j+1]; the height there is the bilinear patch of its four corner texels, so
it never exceeds their maximum `top` (the cell's "max-mip level 0").

Cone map. Per cell C, a ratio c (texels of horizontal distance per unit of height, height
in [0, 1]) such that the height field lies below the cone with its apex plateau at C:
h(y) <= top_C + dist(C, y) / c for every point y (dist to the cell's square). The bound is
assembled from three sound pieces, each an upper bound on the rise per distance:
  * the 8 neighbours whose top exceeds top_C: from the shared edge or corner (whose heights
    are C's corners, so <= top_C) the patch rises at most by its positive corner-difference
    slopes (Sx+, Sy+) away from C: rise/dist <= Sx+ (edge neighbour along x), <= |(Sx+, Sy+)|
    (diagonal neighbour);
  * farther cells, then coarser max-mip nodes in rings: rise/dist <= (top' - top_C) / gap,
    gap the distance between C's square and the cell's / node's square;
  * beyond the last ring: rise/dist <= (global max - top_C) / (distance to the ring's edge).
c = min(CONE_MAX, 1 / max(those)). A cell's rings stop as soon as nothing outside its window
can lower c: every point not yet covered lies at least the window's inner distance away, and
no height exceeds the global max. (A node straddling the window's edge is bounded by its whole
square, so it may narrow the cone more than needed, never less.)

March. At depth fraction f the ray is at p0 + f*D (texels, D = offset_max * size) with
height 1 - f. Per iteration, in the ray's current cell: if the ray dips to the cell's top
before leaving the cell, the bilinear patch is intersected exactly (a quadratic, as the
reference's exact hit); otherwise, and if no hit, advance to the farther of the cell exit and
the cone bound f + c (r - top) / (c + |D|). Both advances are safe, so no crossing is ever
skipped; the cell exit guarantees progress, so the loop ends within |D| + 2 cells."""

from __future__ import annotations

import numpy as np

from ..heightfield import CONE_MAX, RING, SAFETY, cell_tops, max_pyramid
from .exact import _first_root
from .march import MarchInput, MarchResult, register
from .sampling import Sampler


def _slopes(h: np.ndarray) -> tuple[np.ndarray, ...]:
    """Per cell the largest corner rise in each direction: (+x, -x, +y, -y), >= 0."""
    r = np.roll(h, -1, axis=1)
    d = np.roll(h, -1, axis=0)
    dr = np.roll(r, -1, axis=0)
    px = np.maximum(r - h, dr - d)  # rising toward +x (from the x = 0 edge)
    py = np.maximum(d - h, dr - r)
    return tuple(
        np.maximum(v, 0.0) for v in (px, -np.minimum(r - h, dr - d), py, -np.minimum(d - h, dr - r))
    )


def _out_gap(ii: np.ndarray, jj: np.ndarray, lo: tuple, hi: tuple) -> np.ndarray:
    """Distance from each cell's square to the outside of its window [lo, hi) (in cells)."""
    return np.minimum(
        np.minimum(ii - lo[0], hi[0] - (ii + 1)), np.minimum(jj - lo[1], hi[1] - (jj + 1))
    ).astype(np.float64)


def cone_map(heights: np.ndarray, *, ring: int = RING, cone_max: float = CONE_MAX) -> np.ndarray:
    """(H, W, 2) float32: per cell (top, cone ratio), see the module docstring."""
    h = np.asarray(heights, np.float32)
    th, tw = h.shape
    top = cell_tops(h)
    levels = max_pyramid(top)
    hglob = float(top.max())
    ii = np.arange(tw)[None, :].repeat(th, 0)
    jj = np.arange(th)[:, None].repeat(tw, 1)
    # rise per unit distance (the inverse cone ratio), float64 while assembling
    k = np.full((th, tw), 1.0 / cone_max)
    tc = top.astype(np.float64)

    # neighbours: slope bounds from the shared edge or corner
    px, nx, py, ny = (s.astype(np.float64) for s in _slopes(h))
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di == dj == 0:
                continue
            sl = [np.roll(np.roll(s, -dj, 0), -di, 1) for s in (px, nx, py, ny, tc)]
            sx = sl[0] if di > 0 else sl[1] if di < 0 else 0.0
            sy = sl[2] if dj > 0 else sl[3] if dj < 0 else 0.0
            k = np.where(sl[4] > tc, np.maximum(k, np.hypot(sx, sy)), k)

    # rings of cells (level 0) then nodes (level >= 1), skipping what the finer ring covered
    lo_prev = hi_prev = None  # the previous level's window, in cells, per axis: [lo, hi)
    done = np.zeros((th, tw), bool)
    for lev, a in enumerate(levels):
        if lo_prev is not None and hi_prev is not None:
            # early exit: nothing outside the covered window can narrow the cone any more
            done |= np.maximum(hglob - tc, 0.0) <= k * _out_gap(ii, jj, lo_prev, hi_prev)
        size = 1 << lev
        ni, nj = ii // size, jj // size
        nh, nw = a.shape
        win_lo_i, win_hi_i = (ni - ring) * size, (ni + ring + 1) * size
        win_lo_j, win_hi_j = (nj - ring) * size, (nj + ring + 1) * size
        for dj in range(-ring, ring + 1):
            for di in range(-ring, ring + 1):
                if lev == 0 and max(abs(di), abs(dj)) <= 1:
                    continue  # the cell itself and its neighbours: done above
                ci0, cj0 = (ni + di) * size, (nj + dj) * size  # node's first cell
                ci1, cj1 = ci0 + size, cj0 + size
                if lo_prev is not None and hi_prev is not None:
                    inside = (
                        (ci0 >= lo_prev[0])
                        & (ci1 <= hi_prev[0])
                        & (cj0 >= lo_prev[1])
                        & (cj1 <= hi_prev[1])
                    )
                else:
                    inside = np.zeros(ii.shape, bool)
                gx = np.maximum(0, np.maximum(ci0 - (ii + 1), ii - ci1))
                gy = np.maximum(0, np.maximum(cj0 - (jj + 1), jj - cj1))
                gap = np.hypot(gx, gy)
                node = a[np.mod(nj + dj, nh), np.mod(ni + di, nw)].astype(np.float64)
                rise = node - tc
                with np.errstate(divide="ignore", invalid="ignore"):
                    kk = np.where((rise > 0) & ~inside & ~done, rise / gap, 0.0)
                k = np.maximum(k, kk)
        lo_prev = (win_lo_i, win_lo_j)
        hi_prev = (win_hi_i, win_hi_j)
    # beyond the last window
    assert lo_prev is not None and hi_prev is not None  # (levels has level 0)
    out_gap = _out_gap(ii, jj, lo_prev, hi_prev)
    beyond = np.maximum(hglob - tc, 0.0) / np.maximum(out_gap, 1e-9)
    k = np.where(done, k, np.maximum(k, beyond))
    # a hair narrower than computed, so float32 rounding (here and on the device) never
    # widens a cone
    ratio = (1.0 - SAFETY) / k
    return np.dstack([top, ratio]).astype(np.float32)


def cell_hit(
    heights: np.ndarray,
    cell: np.ndarray,
    p0: np.ndarray,
    dvec: np.ndarray,
    f_in: np.ndarray,
    f_out: np.ndarray,
) -> np.ndarray:
    """(N,) the first f in [f_in, f_out] where the ray p0 + f*dvec (texel-centre coords) at
    height 1 - f is at or below the bilinear patch of `cell` (N, 2) ints; NaN if none.
    (glsl/march_exact.glsl `cell_hit`, in float64 here.)"""

    th, tw = heights.shape
    i0 = np.mod(cell[:, 0], tw).astype(np.int64)
    j0 = np.mod(cell[:, 1], th).astype(np.int64)
    i1 = np.where(i0 + 1 == tw, 0, i0 + 1)
    j1 = np.where(j0 + 1 == th, 0, j0 + 1)
    h00 = heights[j0, i0].astype(np.float64)
    h10 = heights[j0, i1].astype(np.float64)
    h01 = heights[j1, i0].astype(np.float64)
    h11 = heights[j1, i1].astype(np.float64)
    ds, dt = dvec[:, 0], dvec[:, 1]
    a0 = np.clip(p0[:, 0] + ds * f_in - cell[:, 0], 0.0, 1.0)
    b0 = np.clip(p0[:, 1] + dt * f_in - cell[:, 1], 0.0, 1.0)
    k1, k2, k3 = h10 - h00, h01 - h00, h00 - h10 - h01 + h11
    qa = k3 * ds * dt
    qb = 1.0 + k1 * ds + k2 * dt + k3 * (a0 * dt + b0 * ds)
    qc = f_in - 1.0 + h00 + k1 * a0 + k2 * b0 + k3 * a0 * b0
    tau = _first_root(qa, qb, qc, f_out - f_in)
    return f_in + tau


def cell_of(p: np.ndarray, dvec: np.ndarray) -> np.ndarray:
    """The cell (N, 2) of points p: a point on an edge belongs to the cell it moves into."""
    c = np.floor(p)
    return np.where((p == c) & (dvec < 0), c - 1, c)


def cell_exit(cell: np.ndarray, p0: np.ndarray, dvec: np.ndarray) -> tuple[np.ndarray, ...]:
    """(f_exit (N,), crosses (N, 2) bool): where the ray p0 + f*dvec leaves `cell`, computed
    from the ray origin (no drift), and which edges it crosses there (both at a corner)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        edge = np.where(dvec != 0, (cell + (dvec > 0) - p0) / dvec, np.inf)
    f_exit = edge.min(axis=1)
    return f_exit, edge <= f_exit[:, None]


@register("cone")
def march_cone(inp: MarchInput) -> MarchResult:
    """All pixels step together; each leaves the active set at its hit (module docstring).

    State per ray: f and its cell. A cone jump past the cell's exit re-locates the cell from
    the new point; otherwise the ray walks into the next cell across the edge it crosses
    (a DDA step), so every iteration makes progress whatever the rounding."""
    heights = inp.height.level0[..., 0]
    th, tw = heights.shape
    cmap = cone_map_cached(inp.height)
    size = np.array([tw, th], np.float64)
    p0_all = inp.uv0 * size - 0.5
    d_all = inp.offset_max * size
    dlen_all = np.linalg.norm(d_all, axis=1)
    f_all = np.ones(inp.count)
    active = np.arange(inp.count)
    f = np.zeros(inp.count)
    cell = cell_of(p0_all, d_all)
    while len(active):
        p0, dvec, dlen = p0_all[active], d_all[active], dlen_all[active]
        f_exit, cross = cell_exit(cell, p0, dvec)
        f_end = np.minimum(f_exit, 1.0)
        ci = np.mod(cell[:, 0], tw).astype(np.int64)
        cj = np.mod(cell[:, 1], th).astype(np.int64)
        top, ratio = cmap[cj, ci, 0].astype(np.float64), cmap[cj, ci, 1].astype(np.float64)
        test = 1.0 - f_end <= top
        fh = np.full(len(active), np.nan)
        if test.any():
            fh[test] = cell_hit(heights, cell[test], p0[test], dvec[test], f[test], f_end[test])
        hit = np.isfinite(fh)
        f_all[active[hit]] = fh[hit]
        r = 1.0 - f
        f_cone = f + np.where(r > top, ratio * (r - top) / (ratio + dlen), 0.0)
        jump = f_cone > f_exit
        f_new = np.where(jump, f_cone, f_exit)
        walked = cell + np.where(cross, np.sign(dvec), 0.0)
        jumped = cell_of(p0 + dvec * f_new[:, None], dvec)
        cell = np.where(jump[:, None], jumped, walked)
        done = hit | (f_new >= 1.0)
        inp.advance(int(done.sum()))
        keep = ~done
        active, f, cell = active[keep], f_new[keep], cell[keep]
    return MarchResult(uv=inp.uv0 + f_all[:, None] * inp.offset_max, depth=f_all * inp.height_scale)


_CACHE: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def cone_map_cached(sampler: Sampler) -> np.ndarray:
    """cone_map of a Sampler's level 0, computed once per sampler's texel array."""
    key = id(sampler.level0)
    hit = _CACHE.get(key)
    if hit is None or hit[0] is not sampler.level0:
        _CACHE.clear()
        hit = _CACHE[key] = (sampler.level0, cone_map(sampler.level0[..., 0]))
    return hit[1]
