#ifndef VKPARALLAX_SHAPE_MARCH
#define VKPARALLAX_SHAPE_MARCH
#include "params.glsl"
#include "sampling.glsl"
#include "march_cells.glsl"
#include "shape_geom.glsl"
// Every method of spec §3 on a closed shape, marching the eye ray in the shell between the
// base shape and its inset by D = height_scale * R (world units; docs/shapes.md). Along the
// ray the quad's "ray height" becomes r(t) = 1 - depth(p(t)) / D, and a sample is inside the
// displaced solid where g = h(uv(p)) - r >= 0, with (uv, depth) from the inverse mapping
// (shape_geom.glsl). A shell segment [ta, tb] runs from where the ray enters the base shape
// to where it meets the inset (`floor`: g >= 0 there, so a march that gets there always
// hits, as the quad's reaches f = 1) or leaves the base shape again (a ray that passes the
// rim: no hit in this segment, the background shows past it). Each method is the quad's
// on that segment (march.glsl's, on the ray this file describes; exact and cone its own walk):
//   pom     n equal steps in t from ta to tb, n by the view-angle rule with the entry
//           normal; the linear intersection of the last two samples.
//   steep   the same layers, the first sample inside.
//   relief  the layers, then `refine_steps` bisections (the hit: the last point inside).
//   secant  the layers, then at most `refine_steps` false-position steps (early exit).
//   offset  one tap at the entry: the point (1 - h0) * D further along the ray (the quad's
//           offset limiting: the depth it reaches is the tap's), a hit if within the segment.
//   exact   steps of half a level-0 texel (the local metric's smaller side), heights
//           bilinear at level 0 from the cells (spec §6's solid), the first crossing then
//           bisected to float precision.
//   cone    exact's march, but each step the larger of the texel step and the cone map's
//           safe step s = (r - top) c / (c rate_n / D + K rate_t) (c: the cell's cone ratio
//           in texels per unit height; rate_n, rate_t: bounds over the step on how fast the
//           ray's depth and its footprint along the surface change per unit of t, from the
//           ray's angle to the local normal and the shape's curvature; K: texels per world
//           unit along the surface): over s, r falls by at most s rate_n / D while h can rise
//           by at most K rate_t s / c above the cell's top, so no crossing is skipped that
//           exact would see. A step that would change region (a cube edge, a cylinder rim)
//           is the texel step.
// Samples lie within a segment of the base shape, so depth < 0 there is rounding: it is
// clamped to 0 (a height of 1 is then the base surface itself, as in mode 2).
float D_WORLD = 0.0;  // height_scale * R (main() sets it)
float INV_D = 0.0;  // 1 / D_WORLD: a division in a loop is a real one on llvmpipe (§6)
const float CONE_CAP = 0.1;  // longest cone step (world units; bounds the normal's turn)
const int FINE_ITERS = 4096;  // exact / cone steps at most per shell segment

// The march's height: level 0 (the solid of spec §6 is defined there), through the level-0
// view, which lavapipe samples with inlined code (a mipmapped fetch selects the level lane
// by lane; docs/shapes.md, speed). Colour and normal are mipmapped at the pixel's LOD.
float height_march(vec2 uv) {
    return textureLod(height_lo, uv, 0.0).r;
}

// The ray height at p: r = 1 - depth / D (1 on the base shape, 0 on the inset).
float ray_height(vec3 p) {
    return 1.0 - max(shape_depth(p), 0.0) * INV_D;
}

// One sample's mapping: the point's uv and ray height.
struct Mapped { vec2 uv; float r; };

Mapped map_at(vec3 p) {
    return Mapped(shape_uv(p, shape_region(p)), ray_height(p));
}

float g_at(vec3 p, float lod, out vec2 uv) {
    Mapped m = map_at(p);
    uv = m.uv;
    return height_march(uv) - m.r;
}

// The level-0 bilinear height at uv from the cells (march_cells.glsl), with the cell's top
// and cone ratio.
float height_exact(vec2 uv, out float top, out float ratio) {
    vec2 q = uv * P.height_size - 0.5;
    vec2 c = floor(q), fr = q - c;
    ivec2 ci = ivec2(mod(c, P.height_size));
    uvec4 cc = cells[ci.y * int(P.height_size.x) + ci.x];
    vec4 h = cell_corners(cc);
    top = cell_top(cc);
    ratio = cell_cone(cc);
    return mix(mix(h.x, h.y, fr.x), mix(h.z, h.w, fr.x), fr.y);
}

float g_exact(vec3 p, out float top, out float ratio, out int region) {
    region = shape_region(p);
    vec2 uv = shape_uv(p, region);
    return height_exact(uv, top, ratio) - ray_height(p);
}

// exact's step: FINE_STEP of the smallest world length of one level-0 texel around p
// (along T or B): a crossing of the bilinear field is bracketed unless the ray enters and
// leaves the solid within half a texel.
const float FINE_STEP = 0.5;

float texel_step(vec3 p, int region) {
    vec2 w = shape_metric(p, region) / P.height_size;
    return max(FINE_STEP * min(w.x, w.y), 1e-5 * repeat_length());
}

// exact and cone: the first crossing in [ta, tb]; else tb on a segment that ends on the
// inset (where g >= 0 up to rounding), else -1.
float shell_fine(vec3 ro, vec3 rd, float ta, float tb, bool floor_hit, bool cone) {
    float top, ratio;
    int region;
    float t = ta;
    float g = g_exact(ro + t * rd, top, ratio, region);
    if (g >= 0.0) return ta;
    float t_prev = ta;
    float R = repeat_length();
    float kmax = max(P.height_size.x, P.height_size.y) / R;  // texels per world unit, metric 1
    for (int it = 0; it < FINE_ITERS; ++it) {
        vec3 p = ro + t * rd;
        float s = texel_step(p, region);
        if (cone && ratio > 0.0) {
            // Over a step of length s <= CONE_CAP the normal turns by at most kappa * s
            // (kappa: the largest curvature of the region's depth levels in the shell), so
            // depth changes at most at rate_n = |rd.N| + kappa * CONE_CAP and the ray's
            // footprint at rate_t = |rd x N| + kappa * CONE_CAP; K bounds texels per world
            // unit along the surface over the step (on the sphere and the cylinder side the
            // metric along T is the horizontal radius, kept above half its value by capping
            // the step at half of it).
            float rho = length(p.xz);
            float m = 1.0, cap = CONE_CAP, kappa = 0.0;
            if (SHAPE == SHAPE_SPHERE || (SHAPE == SHAPE_CYLINDER && region == 0)) {
                m = 0.5 * rho; cap = min(cap, 0.5 * rho);
                if (SHAPE == SHAPE_SPHERE) m = min(m, 1.0 - D_WORLD);
                kappa = 1.0 / (1.0 - D_WORLD);
            } else if (SHAPE == SHAPE_TORUS) {
                m = min(0.6 / 1.4, (TORUS_TUBE - D_WORLD) / TORUS_TUBE);
                kappa = 1.0 / (TORUS_TUBE - D_WORLD);
            }
            vec3 Tn, Bn, Nn;
            shape_frame(p, region, Tn, Bn, Nn);
            float cn = abs(dot(rd, Nn));
            float rate_n = min(1.0, cn + kappa * cap);
            float rate_t = min(1.0, sqrt(max(1.0 - cn * cn, 0.0)) + kappa * cap);
            float K = kmax / max(m, 1e-6);
            float r = 1.0 - shape_depth(p) * INV_D;
            float sc = max(r - top, 0.0) * ratio / (ratio * rate_n * INV_D + K * rate_t);
            sc = min(sc, cap);
            if (sc > s) {
                int r2 = shape_region(ro + min(t + sc, tb) * rd);
                if (r2 == region) s = sc;
            }
        }
        t_prev = t;
        t = min(t + s, tb);
        g = g_exact(ro + t * rd, top, ratio, region);
        if (g >= 0.0) break;
        if (t >= tb) return floor_hit ? tb : -1.0;
    }
    if (g < 0.0) return floor_hit ? tb : -1.0;
    // bisection of [t_prev, t] to float precision
    float lo = t_prev, hi = t;
    for (int i = 0; i < 24; ++i) {
        float mid = 0.5 * (lo + hi);
        if (mid <= lo || mid >= hi) break;
        float tp, rt;
        int rg;
        if (g_exact(ro + mid * rd, tp, rt, rg) >= 0.0) hi = mid; else lo = mid;
    }
    return hi;
}

// The eye ray for march.glsl on the shell segment [ta, tb]: n equal steps in t, sample k at
// ta + k dt (k = n: tb). Each tap maps sample k + 1 while it fetches sample k's height: the
// mapping (square roots, divisions, the angles) is a long chain of dependent instructions
// that would otherwise stall each step; beside the fetch it costs little (1080p sphere on
// llvmpipe: 60 -> 53 ms; docs/performance.md §6). The extra mapping past the last sample
// is unused. No sample inside: the floor (the quad's f = 1) where the segment ends on the
// inset (g >= 0 there but for rounding), else a miss (-1).
struct MarchRay {
    int n;
    float s_in, s_floor, s_out, s_depth;
    vec3 ro, rd;
    float ta, tb, dt, lod;
    Mapped next;  // sample k + 1's mapping, made during sample k's tap
};
#define MARCH_RAY

float sample_t(MarchRay r, int k) {
    return k >= r.n ? r.tb : r.ta + float(k) * r.dt;
}

float ray_tap(inout MarchRay r, int k) {
    float g = height_march(r.next.uv) - r.next.r;
    r.next = map_at(r.ro + sample_t(r, k + 1) * r.rd);
    return g;
}

float ray_tap0(inout MarchRay r) {
    return ray_tap(r, 0);
}

void ray_layer(MarchRay r, int k, out float lo, out float hi) {
    hi = sample_t(r, k);
    lo = hi - r.dt;
}

float ray_split(MarchRay r, int k, float lo, float hi, float w) {
    return lo + w * (hi - lo);
}

float ray_g(MarchRay r, float t) {
    vec2 uv;
    return g_at(r.ro + t * r.rd, r.lod, uv);
}

float ray_h0(MarchRay r) {
    vec3 p = r.ro + r.ta * r.rd;
    return height_at(shape_uv(p, shape_region(p)), r.lod);
}

MarchRay shell_ray(vec3 ro, vec3 rd, float ta, float tb, bool floor_hit, int n, float lod) {
    MarchRay r;
    r.n = n;
    r.s_in = ta; r.s_floor = floor_hit ? tb : -1.0; r.s_out = tb;
    r.s_depth = D_WORLD;  // offset limiting: the point (1 - h0) D further along the ray
    r.ro = ro; r.rd = rd;
    r.ta = ta; r.tb = tb;
    r.dt = (tb - ta) / float(n);
    r.lod = lod;
    r.next = map_at(ro + ta * rd);
    return r;
}
#include "march.glsl"

// The method's hit in the segment, or -1.
float shell_march(vec3 ro, vec3 rd, float ta, float tb, bool floor_hit, int n, float lod) {
    if (METHOD == M_EXACT || METHOD == M_CONE) {
        return shell_fine(ro, rd, ta, tb, floor_hit, METHOD == M_CONE);
    }
    MarchRay r = shell_ray(ro, rd, ta, tb, floor_hit, n, lod);
    return march_ray(r);
}

// The light ray from the hit p toward the world light l, as the quad's: m = ceil(n * depth /
// D) samples up to where it leaves the base shape (t1), sample i at i dt, weighted 1 - i / m.
struct LightRay {
    vec3 p, l;
    float dt, lod;
    int m;
};
#define LIGHT_RAY

float light_tap(LightRay r, int i, out float w) {
    vec2 uv;
    w = 1.0 - float(i) / float(r.m);
    return g_at(r.p + float(i) * r.dt * r.l, r.lod, uv);
}
#include "march_shadow.glsl"

// Self-shadowing toward the light (world l) from the hit p (normal N there).
float shape_shadow(vec3 p, vec3 l, vec3 N, int n, float lod, bool soft) {
    if (dot(l, N) <= 0.0) return 0.0;
    float t0, t1;
    if (!shape_interval(p, l, 0.0, 0.0, t0, t1)) return 1.0;
    float span = clamp(shape_depth(p) / D_WORLD, 0.0, 1.0);
    LightRay r;
    r.p = p; r.l = l; r.lod = lod;
    r.m = max(int(ceil(float(n) * span)), 1);
    r.dt = t1 / float(r.m);
    return light_visibility(r, r.m, soft);
}
#endif
