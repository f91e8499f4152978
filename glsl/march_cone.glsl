#ifndef VKPARALLAX_MARCH_CONE
#define VKPARALLAX_MARCH_CONE
#include "params.glsl"
#include "sampling.glsl"
#include "march_cells.glsl"
// Conservative cone step mapping on the bilinear field (docs/methods.md; reference/cone.py).
// The cone map bounds the field around each cell: h(y) <= top + dist(cell, y) / ratio. Per
// iteration, in the ray's cell: if the ray dips to the cell's top before leaving it, the patch
// is intersected exactly (cell_hit); if not hit, advance to the farther of the cell's exit and
// the cone bound f + ratio * (r - top) / (ratio + |dir|). Both advances are safe, so no
// crossing is ever skipped; each iteration leaves a cell, so it ends within |dir| + 4.
// (A separate loop of cone jumps alone before this one was measured slower on lavapipe: every
// iteration there costs about what one here does.) Returns f (depth = f * height_scale); with
// `live` false none (LOD fade: f = 0). The quad's walk (march.glsl says why a shape's differs).
float march_cone(vec2 uv0, vec2 offset_max, bool live) {
    ivec2 isize = ivec2(P.height_size);
    vec2 size = P.height_size;
    vec2 p0 = uv0 * size - 0.5;
    vec2 dir = offset_max * size;  // texels per unit of f
    vec2 dir_s = mix(dir, vec2(1e-30), lessThan(abs(dir), vec2(1e-20)));  // no 1/0, no NaN
    vec2 side = vec2(greaterThanEqual(dir_s, vec2(0.0)));
    vec2 inv_dir = 1.0 / dir_s;
    float dlen = length(dir);
    float nudge = 1e-4 / max(dlen, 1.0);  // locate cells a hair ahead: edges belong forward
    int cap = live ? int(abs(dir.x) + abs(dir.y)) + 4 : 0;
    float f = 0.0;
    for (int it = 0; it < cap; ++it) {
        vec2 cell = floor(p0 + (f + nudge) * dir);
        ivec2 ci = ivec2(mod(cell, size));
        uvec4 c = cells[ci.y * isize.x + ci.x];
        TAPS += 1;  // one cell: the four texels of a bilinear tap
        float top = cell_top(c), ratio = cell_cone(c);
        float f_exit = box_exit(cell, 1.0, p0, side, inv_dir);
        float f_end = min(f_exit, 1.0);
        if (1.0 - f_end <= top) {
            float fh = cell_hit(cell_corners(c), cell, p0, dir, f, f_end);
            if (fh >= 0.0) return fh;
        }
        float f_cone = f + ratio * max(1.0 - f - top, 0.0) / (ratio + dlen);
        f = max(max(f_exit, f_cone), f + nudge);
        if (f >= 1.0) return 1.0;
    }
    return f;
}
#endif
