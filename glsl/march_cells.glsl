#ifndef VKPARALLAX_MARCH_CELLS
#define VKPARALLAX_MARCH_CELLS
#include "abi.glsl"
#include "cell_words.glsl"
// The height field as bilinear cells, for the methods that never skip a hit (cone, exact).
// In texel-centre coordinates p = uv * size - 0.5 cell (i, j) spans [i, i+1] x [j, j+1]; the
// height there is the bilinear patch of its four corner texels (level 0: the field the exact
// hit of spec §1 is defined on), and never exceeds their maximum, the cell's `top`.
// Built once per height map (vkparallax/render/fields.py): cells[j * W + i], its words
// CELL_* (abi.glsl, from render/abi.py CELL_DTYPE), decoded in cell_words.glsl.
// nodes[]: the max-mip levels 1.. of `top` (level k+1 = 2x2 max of level k, while both sides
// stay even), level k at node_offset(k), row-major (W >> k) x (H >> k).
layout(std430, set = 0, binding = B_HEIGHT_CELLS) readonly buffer HeightCells { uvec4 cells[]; };
layout(std430, set = 0, binding = B_MAX_MIP) readonly buffer MaxMip { float nodes[]; };

int node_offset(int k, ivec2 size) {  // k >= 1; sum of the sizes of levels 1 .. k-1
    int all = size.x * size.y;
    return (all - (size.x >> (k - 1)) * (size.y >> (k - 1))) / 3;
}

// Where the ray p0 + f * dir leaves the box [lo, lo + extent]^2, from the ray's origin (so
// nothing drifts along long walks). side = step(0, dir), inv_dir = 1 / dir with dir = 0
// replaced by a tiny number: an axis the ray does not move on gives a huge exit.
float box_exit(vec2 lo, float extent, vec2 p0, vec2 side, vec2 inv_dir) {
    vec2 e = (lo + extent * side - p0) * inv_dir;
    return min(e.x, e.y);
}

// The first f in [f_in, f_out] where the ray p0 + f * dir (texel-centre coordinates) at
// height 1 - f is at or below the bilinear patch of `cell` (corners h); -1 if none. Along a
// line the patch is a quadratic in f, so the crossing is a root, solved in closed form
// (cancellation-free), as the reference's exact hit does it in float64.
float cell_hit(vec4 h, vec2 cell, vec2 p0, vec2 dir, float f_in, float f_out) {
    float a0 = clamp(p0.x + dir.x * f_in - cell.x, 0.0, 1.0);
    float b0 = clamp(p0.y + dir.y * f_in - cell.y, 0.0, 1.0);
    float k1 = h.y - h.x, k2 = h.z - h.x, k3 = h.x - h.y - h.z + h.w;
    float qa = k3 * dir.x * dir.y;
    float qb = 1.0 + k1 * dir.x + k2 * dir.y + k3 * (a0 * dir.y + b0 * dir.x);
    float qc = f_in - 1.0 + h.x + k1 * a0 + k2 * b0 + k3 * a0 * b0;
    if (qc >= 0.0) return f_in;
    float len = f_out - f_in;
    float best = 1e30;
    float disc = qb * qb - 4.0 * qa * qc;
    if (disc >= 0.0) {
        float q = -0.5 * (qb + (qb >= 0.0 ? sqrt(disc) : -sqrt(disc)));
        float eps = 1e-6 * max(len, 1e-30);
        if (qa != 0.0) {
            float r = q / qa;
            if (r >= -eps && r <= len + eps) best = r;
        }
        if (q != 0.0) {
            float r = qc / q;
            if (r >= -eps && r <= len + eps) best = min(best, r);
        }
    }
    if (best < 1e29) return f_in + clamp(best, 0.0, len);
    return (qa * len + qb) * len + qc >= 0.0 ? f_out : -1.0;  // a root lost to rounding
}
#endif
