"""`pom`: parallax occlusion mapping (spec §3), emulated step for step as glsl/march.glsl
does it, so the Vulkan image can be checked against it pixel by pixel.

n samples (march.angle_sample_count), step = 1/n, ray height r_k = 1 - k*step at
uv_k = uv0 + k*step*offset_max, k = 0..n. The first k with h_k >= r_k is the hit: k = 0 gives
f = 0, else the last two samples are intersected linearly,
t = (r_{k-1} - h_{k-1}) / ((r_{k-1} - h_{k-1}) + (h_k - r_k)), f = (k - 1 + t)*step.
Final uv = uv0 + f*offset_max, depth = f*height_scale. The decisions h_k >= r_k are taken in
float32 like the shader's, so ties (an 8-bit height exactly on a ray height, e.g. n = 17 and
h = 15k/255) fall the same way."""

from __future__ import annotations

import numpy as np

from .march import MarchInput, MarchResult, angle_sample_count, register


@register("pom")
def march_pom(inp: MarchInput) -> MarchResult:
    """All pixels marched together; pixels leave the active set as they hit."""
    n = angle_sample_count(inp.scene, inp.e_ts[:, 2])
    step32 = np.float32(1.0) / n.astype(np.float32)
    off = inp.offset_max
    f = np.ones(inp.count)  # the shader's fallback if no sample hits (float error only)

    h = inp.height.trilinear(inp.uv0, inp.height_lod)[:, 0].astype(np.float32)
    top = h >= np.float32(1.0)
    f[top] = 0.0
    inp.advance(int(top.sum()))
    active = np.nonzero(~top)[0]
    prev_r = np.ones(len(active), np.float32)
    prev_h = h[active]
    k = 0
    while len(active):
        k += 1
        st = step32[active]
        r = np.float32(1.0) - np.float32(k) * st
        uv = inp.uv0[active] + (k * st.astype(np.float64))[:, None] * off[active]
        h = inp.height.trilinear(uv, inp.height_lod[active])[:, 0].astype(np.float32)
        last = k >= n[active]
        hit = (h >= r) | last
        real = hit & (h >= r)
        d2 = (prev_r - prev_h)[real].astype(np.float64)
        t = d2 / (d2 + (h[real] - r[real]).astype(np.float64))
        f[active[real]] = (k - 1 + t) * st[real]
        inp.advance(int(hit.sum()))
        keep = ~hit
        active, prev_r, prev_h = active[keep], r[keep], h[keep]
    return MarchResult(uv=inp.uv0 + f[:, None] * off, depth=f * inp.height_scale)
