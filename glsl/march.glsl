#ifndef VKPARALLAX_MARCH
#define VKPARALLAX_MARCH
#include "params.glsl"
#include "constants.glsl"
// The marching methods of spec §3 that sample the height map along the eye ray (pom, steep,
// relief, secant, offset), written once for both kernels over a ray parameter s: the quad's
// depth fraction f (march_plane.glsl: depth = f * height_scale) and a shape's ray parameter t
// in its shell (shape_march.glsl). Along the ray the "ray height" r(s) falls from 1 at the
// entry to 0 on the floor (the inset); a sample is inside the displaced solid where
// g = h - r >= 0. The includer describes its ray before including this file: a struct
// MarchRay with the members
//   int n;          the layer samples after the entry (sample k = 0 .. n, k = n on the floor)
//   float s_in;     the entry's parameter (the hit where the entry is already inside)
//   float s_floor;  the result when no sample is inside: the floor's parameter, or -1 where
//                   the ray leaves the solid's bounds there (a shape's rim)
//   float s_out;    the largest parameter offset limiting may return (else s_floor)
//   float s_depth;  the parameter's change per unit of (1 - h) (offset limiting)
// and the functions (s: a parameter, k: a sample)
//   float ray_tap0(inout MarchRay r)         g at the entry, sample 0 (called first)
//   float ray_tap(inout MarchRay r, int k)   g at sample k (k = 1, 2, ... in order: the ray
//                                            may carry state from one sample to the next)
//   void ray_layer(MarchRay r, int k, out float lo, out float hi)  samples k - 1 and k's s
//   float ray_split(MarchRay r, int k, float lo, float hi, float w)  the s a fraction w of
//                                            the way from sample k - 1 (lo) to k (hi)
//   float ray_g(MarchRay r, float s)         g at any s (the refinements)
//   float ray_h0(MarchRay r)                 the height at the entry (offset limiting)
// and #define MARCH_RAY. cone and exact walk the height field's bilinear cells instead
// (march_cells.glsl): on the quad uv is linear in f, so the ray crosses the cells along a
// straight line in texel space and a walk visits them exactly (march_cone.glsl,
// march_exact.glsl); on a shape uv(t) is curved and the walk steps in t (shape_march.glsl:
// shell_fine). Both end in the same cell data.
#ifndef MARCH_RAY
#error "march.glsl: define MarchRay and its functions (#define MARCH_RAY) first"
#endif

// spec §3's sample count for a ray at cos_angle to the normal whose path through the shell
// covers `texels` height-map texels (level 0): n = ceil(1 / step_size) with a fixed step;
// else, with --samples-from footprint, one sample per pixel the path covers on screen (its
// texels over the pixel's footprint, 2^lod texels), else the view-angle rule mix(max, min,
// cos); the last two clamped to [min_samples, max_samples].
int sample_count(float cos_angle, float texels, float lod) {
    if (has(F_FIXED_STEP)) return max(int(ceil(1.0 / P.step_size - 1e-4)), 1);
    float n;
    if (has(F_SAMPLES_FOOTPRINT)) {
        n = ceil(texels * exp2(-lod));
        n = clamp(n, float(P.min_samples), float(P.max_samples));
    } else {
        n = floor(mix(float(P.max_samples), float(P.min_samples), clamp(cos_angle, 0.0, 1.0)) + 0.5);
    }
    return max(int(n), 1);
}

// The linear layer search (pom, steep, relief, secant): the samples from the entry on; the
// first inside (g >= 0), sample k, and the one before it bracket the hit: [lo, hi] with g_lo
// < 0 <= g_hi. false when no refinement is needed: then s is the answer (s_in: the entry is
// inside; s_floor: no sample is).
bool layer_search(inout MarchRay r, out float s, out int k_hit, out float lo, out float hi,
                  out float g_lo, out float g_hi) {
    lo = r.s_in; hi = r.s_in; g_lo = 0.0; g_hi = 0.0; k_hit = 0;
    s = r.s_in;
    float prev = ray_tap0(r);
    if (prev >= 0.0) return false;
    for (int k = 1; k <= r.n; ++k) {
        float g = ray_tap(r, k);
        if (g >= 0.0) {
            ray_layer(r, k, lo, hi);
            g_lo = prev; g_hi = g; k_hit = k;
            return true;
        }
        prev = g;
    }
    s = r.s_floor;
    return false;
}

// Relief mapping (Policarpo, Oliveira & Comba 2005): `steps` bisections keep the bracket
// around the crossing; the hit is the final hi, the deepest-known point still inside
// (Policarpo's best_depth): never in the air above the sampled surface.
float refine_relief(MarchRay r, float lo, float hi, int steps) {
    for (int i = 0; i < steps; ++i) {
        float mid = 0.5 * (lo + hi);
        if (ray_g(r, mid) >= 0.0) hi = mid; else lo = mid;
    }
    return hi;
}

// Bracketed secant (false-position) refinement with early exit: at most `steps` iterations
// take the bracket's secant point, stop there if |g| <= SECANT_EPS, else replace the end of
// the same sign; after the last one the hit is the final bracket's secant point.
float refine_secant(MarchRay r, float lo, float hi, float g_lo, float g_hi, int steps) {
    for (int i = 0; i < steps; ++i) {
        float sm = lo + g_lo / (g_lo - g_hi) * (hi - lo);
        float gm = ray_g(r, sm);
        if (abs(gm) <= SECANT_EPS) return sm;
        if (gm >= 0.0) { hi = sm; g_hi = gm; } else { lo = sm; g_lo = gm; }
    }
    return lo + g_lo / (g_lo - g_hi) * (hi - lo);
}

// Parallax mapping with offset limiting (Welsh 2004): one height tap at the entry; plain
// parallax would go (1 - h0) / cos further, which explodes at grazing angles; offset
// limiting drops the 1 / cos: the ray's point (1 - h0) deeper (s_depth per unit), a hit if
// within s_out.
float march_offset(MarchRay r) {
    float s = r.s_in + (1.0 - ray_h0(r)) * r.s_depth;
    return s <= r.s_out ? s : r.s_floor;
}

// The METHOD's hit parameter (not cone or exact: see above).
//   pom     (the seed's / Zink's) the layers, then the linear intersection of the last two
//           samples (secant with no steps, at the ray's own split of the layer)
//   steep   (McGuire & McGuire 2005) the layers, the first sample inside
//   relief  the layers, then refine_steps bisections
//   secant  the layers, then at most refine_steps false-position steps
//   offset  march_offset
float march_ray(inout MarchRay r) {
    if (METHOD == M_OFFSET) return march_offset(r);
    float s, lo, hi, g_lo, g_hi;
    int k;
    if (!layer_search(r, s, k, lo, hi, g_lo, g_hi)) return s;
    if (METHOD == M_STEEP) return hi;
    if (METHOD == M_RELIEF) return refine_relief(r, lo, hi, P.refine_steps);
    if (METHOD == M_SECANT) return refine_secant(r, lo, hi, g_lo, g_hi, P.refine_steps);
    return ray_split(r, k, lo, hi, g_lo / (g_lo - g_hi));  // pom
}
#endif
