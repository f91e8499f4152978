#version 450
#extension GL_GOOGLE_include_directive : require
// The cone map of a height field, once per height map (vkparallax/render/fields.py caches it): per
// bilinear cell C a ratio c (texels per unit height) with h(y) <= top_C + dist(C, y) / c for
// every point y, written into the cells' CELL_CONE word. The numpy twin is vkparallax/reference/cone.py
// (cone_map), whose docstring proves each bound; this is the same sum, ring by ring, with an
// early exit once nothing farther away can narrow the cone.
#include "abi.glsl"
#include "cell_words.glsl"
layout(local_size_x = CONE_LOCAL, local_size_y = CONE_LOCAL) in;

layout(std140, set = 0, binding = B_CONE_PARAMS) uniform ConeParams { CONE_PARAMS_MEMBERS } C;  // (abi.glsl, from render/abi.py)

layout(std430, set = 0, binding = B_CONE_HEIGHT_CELLS) buffer HeightCells { uvec4 cells[]; };
layout(std430, set = 0, binding = B_CONE_MAX_MIP) readonly buffer MaxMip { float nodes[]; };

uvec4 cell_at(ivec2 c) {
    ivec2 w = ivec2(mod(vec2(c), vec2(C.size)));
    return cells[w.y * C.size.x + w.x];
}

float node_top(int k, ivec2 n) {
    if (k == 0) return cell_top(cell_at(n));
    ivec2 dims = C.size >> k;
    ivec2 w = ivec2(mod(vec2(n), vec2(dims)));
    int all = C.size.x * C.size.y;
    int off = (all - (C.size.x >> (k - 1)) * (C.size.y >> (k - 1))) / 3;
    return nodes[off + w.y * dims.x + w.x];
}

void main() {
    ivec2 id = ivec2(gl_GlobalInvocationID.xy);
    if (id.x >= C.size.x || id.y >= C.size.y) return;
    float top = cell_top(cells[id.y * C.size.x + id.x]);
    float k = 1.0 / C.cone_max;  // rise per unit distance: the inverse ratio

    // The 8 neighbours: the patch rises from the shared edge/corner (<= top) by at most its
    // positive corner differences away from this cell.
    for (int dj = -1; dj <= 1; ++dj) {
        for (int di = -1; di <= 1; ++di) {
            if (di == 0 && dj == 0) continue;
            uvec4 c = cell_at(id + ivec2(di, dj));
            if (cell_top(c) <= top) continue;
            vec4 h = cell_corners(c);  // h00, h10, h01, h11
            float sx = 0.0, sy = 0.0;
            if (di > 0) sx = max(h.y - h.x, h.w - h.z);
            if (di < 0) sx = max(h.x - h.y, h.z - h.w);
            if (dj > 0) sy = max(h.z - h.x, h.w - h.y);
            if (dj < 0) sy = max(h.x - h.z, h.y - h.w);
            k = max(k, length(max(vec2(sx, sy), vec2(0.0))));
        }
    }

    // Rings of cells, then of coarser nodes, each skipping the nodes the finer ring covered.
    ivec2 lo_prev = ivec2(0), hi_prev = ivec2(0);  // the covered window, in cells: [lo, hi)
    bool done = false;
    for (int lev = 0; lev < C.levels; ++lev) {
        if (lev > 0) {
            ivec2 a = id - lo_prev, b = hi_prev - (id + 1);
            float out_gap = float(min(min(a.x, a.y), min(b.x, b.y)));
            if ((C.global_top - top) <= k * out_gap) { done = true; break; }
        }
        int s = 1 << lev;
        ivec2 n = id >> lev;
        for (int dj = -C.ring; dj <= C.ring; ++dj) {
            for (int di = -C.ring; di <= C.ring; ++di) {
                if (lev == 0 && max(abs(di), abs(dj)) <= 1) continue;
                ivec2 c0 = (n + ivec2(di, dj)) * s, c1 = c0 + s;
                if (lev > 0 && all(greaterThanEqual(c0, lo_prev)) && all(lessThanEqual(c1, hi_prev)))
                    continue;
                float rise = node_top(lev, n + ivec2(di, dj)) - top;
                if (rise <= 0.0) continue;
                ivec2 g = max(ivec2(0), max(c0 - (id + 1), id - c1));
                k = max(k, rise / length(vec2(g)));
            }
        }
        lo_prev = (n - C.ring) * s;
        hi_prev = (n + C.ring + 1) * s;
    }
    if (!done) {
        ivec2 a = id - lo_prev, b = hi_prev - (id + 1);
        float out_gap = float(min(min(a.x, a.y), min(b.x, b.y)));
        k = max(k, max(C.global_top - top, 0.0) / max(out_gap, 1e-9));
    }
    cells[id.y * C.size.x + id.x].CELL_CONE = floatBitsToUint((1.0 - C.safety) / k);
}
