"""`relief`: relief mapping's search (Policarpo, Oliveira & Comba 2005), as
glsl/march.glsl's refine_relief: pom's linear layer search brackets the first hit between the last
layer outside (lo) and the first inside (hi); then `refine_steps` bisections keep the
bracket around the crossing: mid = (lo + hi)/2 replaces hi if h(mid) >= 1 - mid, else lo.
The hit is the final hi, the deepest-known point still inside (as Policarpo's best_depth):
never in the air above the sampled surface."""

from __future__ import annotations

import numpy as np

from .layers import height_at, linear_search
from .march import MarchInput, MarchResult, register


@register("relief")
def march_relief(inp: MarchInput) -> MarchResult:
    br = linear_search(inp, advance=False)
    rows = np.flatnonzero(br.found)
    lo, hi = br.lo[rows].astype(np.float32), br.hi[rows].astype(np.float32)
    for _ in range(inp.scene.refine_steps):
        mid = np.float32(0.5) * (lo + hi)
        inside = height_at(inp, rows, mid) >= np.float32(1.0) - mid
        hi = np.where(inside, mid, hi)
        lo = np.where(inside, lo, mid)
    f = np.where(br.top, 0.0, 1.0)
    f[rows] = hi
    inp.advance(inp.count)
    return MarchResult(uv=inp.uv0 + f[:, None] * inp.offset_max, depth=f * inp.height_scale)
