"""`steep`: steep parallax mapping (McGuire & McGuire 2005), as glsl/march.glsl: pom's
layers without the final intersection. The hit is the first layer k with h_k >= r_k, at
f = k/n (f = 0 when the plane point is already inside, f = 1 if no layer hits)."""

from __future__ import annotations

import numpy as np

from .layers import linear_search
from .march import MarchInput, MarchResult, register


@register("steep")
def march_steep(inp: MarchInput) -> MarchResult:
    br = linear_search(inp)
    f = np.where(br.top, 0.0, np.where(br.found, br.hi, 1.0))
    return MarchResult(uv=inp.uv0 + f[:, None] * inp.offset_max, depth=f * inp.height_scale)
