#ifndef VKPARALLAX_MARCH_EXACT
#define VKPARALLAX_MARCH_EXACT
#include "params.glsl"
#include "sampling.glsl"
#include "march_cells.glsl"
// The exact hit of spec §1 on the GPU: a maximum-mipmap (quadtree) traversal of the height
// field (Tevs, Ihrke & Seidel 2008), ending in the exact bilinear cell test. A node whose max
// the ray passes above (its height at the node's exit, the lowest point it has there, is above
// the node's max) is skipped whole and the walk goes up a level; otherwise it skips to where
// the ray reaches the node's max and goes down; at level 0 the cell's patch is intersected
// exactly (cell_hit). Returns f (depth = f * height_scale); with `live` false none (LOD
// fade: f = 0). The quad's walk (march.glsl says why a shape's differs).
float march_exact(vec2 uv0, vec2 offset_max, int levels, bool live) {
    ivec2 isize = ivec2(P.height_size);
    vec2 size = P.height_size;
    vec2 p0 = uv0 * size - 0.5;
    vec2 dir = offset_max * size;
    vec2 dir_s = mix(dir, vec2(1e-30), lessThan(abs(dir), vec2(1e-20)));  // no 1/0, no NaN
    vec2 side = vec2(greaterThanEqual(dir_s, vec2(0.0)));
    vec2 inv_dir = 1.0 / dir_s;
    float dlen = length(dir);
    float nudge = 1e-4 / max(dlen, 1.0);
    int cap = live ? 2 * (int(abs(dir.x) + abs(dir.y)) + 4) + 4 * levels : 0;
    int top_level = levels - 1;
    int k = top_level;
    float f = 0.0;
    for (int it = 0; it < cap; ++it) {
        TAPS += 1;  // one cell or node fetch
        float extent = float(1 << k);
        vec2 node = floor((p0 + (f + nudge) * dir) / extent);
        ivec2 dims = isize >> k;
        ivec2 ni = ivec2(mod(node, vec2(dims)));
        float f_exit = box_exit(node * extent, extent, p0, side, inv_dir);
        uvec4 c;
        float top;
        if (k == 0) {
            c = cells[ni.y * isize.x + ni.x];
            top = cell_top(c);
        } else {
            top = nodes[node_offset(k, isize) + ni.y * dims.x + ni.x];
        }
        if (1.0 - f_exit > top) {  // the ray passes above this node
            f = max(f_exit, f + nudge);
            k = min(k + 1, top_level);
        } else if (k > 0) {
            f = max(f, 1.0 - top);
            k -= 1;
        } else {
            float f_end = min(f_exit, 1.0);
            float fh = cell_hit(cell_corners(c), node, p0, dir, f, f_end);
            if (fh >= 0.0) return fh;
            f = max(f_exit, f + nudge);
            k = min(1, top_level);
        }
        if (f >= 1.0) return 1.0;
    }
    return f;
}
#endif
