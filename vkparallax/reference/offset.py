"""`offset`: parallax mapping with offset limiting (Welsh 2004), as glsl/march.glsl's march_offset.

One height tap h0 at the plane point. Plain parallax mapping would take the depth there,
(1 - h0) * height_scale, as the hit depth, shifting uv by offset_max * (1 - h0), which
explodes at grazing angles (offset_max grows as 1/ez). Offset limiting drops the 1/ez: the uv
shift is -(ex, ey) * (1 - h0) * height_scale, i.e. the point of the eye ray at depth fraction
f = ez * (1 - h0). The reported hit is that point of the ray (uv and depth agree)."""

from __future__ import annotations

import numpy as np

from .march import MarchInput, MarchResult, register


@register("offset")
def march_offset(inp: MarchInput) -> MarchResult:
    h0 = inp.height.trilinear(inp.uv0, inp.height_lod)[:, 0].astype(np.float32)
    f = (np.float32(1.0) - h0).astype(np.float64) * inp.e_ts[:, 2]
    inp.advance(inp.count)
    return MarchResult(uv=inp.uv0 + f[:, None] * inp.offset_max, depth=f * inp.height_scale)
