// Every method of spec §3 on a closed shape, marching the eye ray in the shell between the
// base shape and its inset by D = height_scale * R (world units; docs/shapes.md). Along the
// ray the quad's "ray height" becomes r(t) = 1 - depth(p(t)) / D, and a sample is inside the
// displaced solid where g = h(uv(p)) - r >= 0, with (uv, depth) from the inverse mapping
// (shape_geom.glsl). A shell segment [ta, tb] runs from where the ray enters the base shape
// to where it meets the inset (`floor`: g >= 0 there, so a march that gets there always
// hits, as the quad's reaches f = 1) or leaves the base shape again (a ray that passes the
// rim: no hit in this segment, the background shows past it). Each method is the quad's
// on that segment:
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
    top = uintBitsToFloat(cc.w);
    ratio = uintBitsToFloat(cc.z);
    return mix(mix(h.x, h.y, fr.x), mix(h.z, h.w, fr.x), fr.y);
}

float g_exact(vec3 p, out float top, out float ratio, out int region) {
    region = shape_region(p);
    vec2 uv = shape_uv(p, region);
    return height_exact(uv, top, ratio) - ray_height(p);
}

// Layers (pom, steep, relief, secant): the bracket [lo, hi] of the first sample inside
// (false: no sample inside; `first` true when the entry itself is inside). Sample k is at
// ta + k dt (k = n: tb). The loop maps sample k + 1 while it fetches sample k's height:
// the mapping (square roots, divisions, the angles) is a long chain of dependent
// instructions that would otherwise stall each step; beside the fetch it costs little
// (1080p sphere on llvmpipe: 60 -> 53 ms; docs/performance.md §6). The extra mapping past
// the last sample is unused.
bool shell_layers(vec3 ro, vec3 rd, float ta, float tb, int n, float lod,
                  out float lo, out float hi, out float g_lo, out float g_hi, out bool first) {
    float dt = (tb - ta) / float(n);
    Mapped next = map_at(ro + ta * rd);
    float prev = -1.0;
    lo = ta; hi = ta; g_lo = prev; g_hi = prev; first = false;
    for (int k = 0; k <= n; ++k) {
        float t = k >= n ? tb : ta + float(k) * dt;
        float g = height_march(next.uv) - next.r;
        next = map_at(ro + (k + 1 >= n ? tb : ta + float(k + 1) * dt) * rd);
        if (g >= 0.0) {
            lo = t - dt; hi = t; g_lo = prev; g_hi = g; first = k == 0;
            return true;
        }
        prev = g;
    }
    return false;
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

// The method's hit in the segment, or -1.
float shell_march(vec3 ro, vec3 rd, float ta, float tb, bool floor_hit, int n, float lod) {
    if (METHOD == M_EXACT || METHOD == M_CONE) {
        return shell_fine(ro, rd, ta, tb, floor_hit, METHOD == M_CONE);
    }
    vec2 uv;
    if (METHOD == M_OFFSET) {
        float h0 = height_at(shape_uv(ro + ta * rd, shape_region(ro + ta * rd)), lod);
        float t = ta + (1.0 - h0) * D_WORLD;
        if (t <= tb) return t;
        return floor_hit ? tb : -1.0;
    }
    float lo, hi, g_lo, g_hi;
    bool first;
    // no layer inside: the floor (the quad's f = 1), where g >= 0 but for rounding
    if (!shell_layers(ro, rd, ta, tb, n, lod, lo, hi, g_lo, g_hi, first)) {
        return floor_hit ? tb : -1.0;
    }
    if (first) return ta;
    if (METHOD == M_STEEP) return hi;
    if (METHOD == M_RELIEF) {
        for (int i = 0; i < P.refine_steps; ++i) {
            float mid = 0.5 * (lo + hi);
            if (g_at(ro + mid * rd, lod, uv) >= 0.0) hi = mid; else lo = mid;
        }
        return hi;
    }
    if (METHOD == M_SECANT) {
        for (int i = 0; i < P.refine_steps; ++i) {
            float tm = lo + g_lo / (g_lo - g_hi) * (hi - lo);
            float gm = g_at(ro + tm * rd, lod, uv);
            if (abs(gm) <= SECANT_EPS) return tm;
            if (gm >= 0.0) { hi = tm; g_hi = gm; } else { lo = tm; g_lo = gm; }
        }
    }
    return lo + g_lo / (g_lo - g_hi) * (hi - lo);  // pom (and secant's last step)
}

// Self-shadowing toward the light (world l) from the hit p at ray height 1 - depth / D, as
// the quad's: m = ceil(n * depth / D) samples up to where the light ray leaves the base
// shape; hard: 0 if a sample is inside by more than SHADOW_BIAS, soft: Tatarchuk's weights.
float shape_shadow(vec3 p, vec3 l, vec3 N, int n, float lod, bool soft) {
    if (dot(l, N) <= 0.0) return 0.0;
    float t0, t1;
    if (!shape_interval(p, l, 0.0, 0.0, t0, t1)) return 1.0;
    float span = clamp(shape_depth(p) / D_WORLD, 0.0, 1.0);
    int m = max(int(ceil(float(n) * span)), 1);
    float dt = t1 / float(m);
    float occl = 0.0;
    vec2 uv;
    for (int i = 1; i <= m; ++i) {
        float excess = g_at(p + float(i) * dt * l, lod, uv);
        if (soft) {
            occl = max(occl, excess * (1.0 - float(i) / float(m)));
        } else if (excess > SHADOW_BIAS) {
            return 0.0;
        }
    }
    return soft ? 1.0 - clamp(P.shadow_softening * occl, 0.0, 1.0) : 1.0;
}
