#version 450
#extension GL_GOOGLE_include_directive : require
// vkparallax: one invocation per pixel. The host lists the row segments of SEG_WIDTH pixels
// that cover the quad (per row, the exact interval of pixels whose rays can meet it) and fills
// the output with the background where it must, so pixels off the quad cost nothing: lavapipe
// runs every line of a shader for every lane, an early return saves nothing. A segment is one
// 8-lane subgroup on lavapipe; a work group runs local_size / SEG_WIDTH segments. Pixels go as
// packed RGBA8 straight into the buffer the host reads (no image, no copy). The feature flags
// and the marching method are specialization constants (dead code is removed before the JIT).

#include "params.glsl"
#include "sampling.glsl"
#include "camera.glsl"
#include "march_pom.glsl"
#include "march_offset.glsl"
#include "march_steep.glsl"
#include "march_layers.glsl"
#include "march_relief.glsl"
#include "march_secant.glsl"
#include "march_cells.glsl"
#include "march_cone.glsl"
#include "march_exact.glsl"
#include "march_shadow.glsl"
#include "shade.glsl"

layout(local_size_x_id = SPEC_LOCAL) in;  // RENDER_LOCAL / PIXELS
layout(constant_id = SPEC_PIXELS) const int PIXELS = 1;

layout(std430, set = 0, binding = 4) writeonly buffer Pixels { uint pixels[]; };  // RGBA8
#include "pbr.glsl"
#include "passes.glsl"  // F_PASSES: binding 24
layout(std430, set = 0, binding = 5) writeonly buffer Aux { vec4 aux[]; };  // F_AUX: uv, depth, 1 + taps
// The dispatch lists of glsl/classify.comp, one after the other in seg[]; this dispatch's
// own record (its category's band, start and count) is bound at its offset in the records.
layout(std430, set = 0, binding = 6) readonly buffer Lists { ivec2 seg[]; };
layout(std430, set = 0, binding = 12) readonly buffer Band {
    uvec4 band_dispatch;
    uint band_index;
    uint band_start;
    uint band_count;
    uint band_pad;
};

// spec §3's sample count for a ray at cos_angle to the normal that shifts uv by `offset`
// over the full depth: n = ceil(1 / step_size) with a fixed step; else, with --samples-from
// footprint, one sample per pixel its path covers on screen (its length in height-map texels
// over the pixel's footprint, 2^lod texels), else the view-angle rule mix(max, min, cos);
// the last two clamped to [min_samples, max_samples].
int sample_count(float cos_angle, vec2 offset, float lod) {
    if (has(F_FIXED_STEP)) return max(int(ceil(1.0 / P.step_size - 1e-4)), 1);
    float n;
    if (has(F_SAMPLES_FOOTPRINT)) {
        n = ceil(length(offset * P.height_size) * exp2(-lod));
        n = clamp(n, float(P.min_samples), float(P.max_samples));
    } else {
        n = floor(mix(float(P.max_samples), float(P.min_samples), cos_angle) + 0.5);
    }
    return max(int(n), 1);
}

// The method's hit as a depth fraction f (depth = f * height_scale); n = 0 or live = false:
// no march (the pixel is past the LOD threshold).
float march(vec2 uv0, vec2 offset_max, float ez, int n, float lod, bool live) {
    if (METHOD == M_OFFSET) return march_offset(uv0, ez, lod);
    if (METHOD == M_STEEP) return march_steep(uv0, offset_max, n, lod);
    if (METHOD == M_RELIEF) return march_relief(uv0, offset_max, n, P.refine_steps, lod);
    if (METHOD == M_SECANT) return march_secant(uv0, offset_max, n, P.refine_steps, lod);
    if (METHOD == M_CONE) return march_cone(uv0, offset_max, live);
    if (METHOD == M_EXACT) return march_exact(uv0, offset_max, P.mip_levels, live);
    return march_pom(uv0, offset_max, n, lod);
}

// One pixel: dx, dy and ok are its quad's ray differentials (camera.glsl).
void shade_pixel(ivec2 pix, vec2 dx, vec2 dy, bool ok) {
    vec2 xy = vec2(pix) + 0.5;
    vec2 uv0;
    bool hit = plane_uv(xy, uv0) && all(greaterThanEqual(uv0, vec2(0.0)))
        && all(lessThanEqual(uv0, vec2(P.tiling))) && pix.x < P.width && pix.y < P.height;
    if (!hit) return;  // the background is there already
    uint idx = uint(pix.y * P.width + pix.x);

    vec3 ew = normalize(P.eye - plane_point(uv0));
    vec3 e = vec3(ew.x, ew.z, ew.y);  // tangent space: T = +x, B = +z, N = +y

    float f = 0.0;
    vec2 uv = uv0;
    float vis = 1.0;
    // F_MAG: every pixel's LOD is <= 0 (classify.comp, which also needs lod_threshold >= 1):
    // the level-0 views ignore it and the LOD fade is 0, so only --samples-from footprint
    // still needs it. (F_BAND needs it: the blend weight.)
    bool need_lod = !has(F_MAG) || has(F_SAMPLES_FOOTPRINT);
    float lod_h = !need_lod ? -1.0 : ok ? lod_for(dx, dy, P.height_size) : P.max_lod;
    if (has(F_PARALLAX)) {
        vec2 offset_max = -e.xy / e.z * P.height_scale;
        // LOD fade (Tatarchuk): full parallax up to lod_threshold - 1, then a linear blend to
        // the plane point (bump mapping) at lod_threshold; past it no march at all.
        float fade = clamp(lod_h - P.lod_threshold + 1.0, 0.0, 1.0);
        bool live = fade < 1.0;
        int n = live ? sample_count(e.z, offset_max, lod_h) : 0;
        f = march(uv0, offset_max, e.z, n, lod_h, live) * (1.0 - fade);
        uv = uv0 + f * offset_max;
        if (has(F_SHADOW_HARD) || has(F_SHADOW_SOFT)) {
            vec3 l = P.light;
            float h0 = max(1.0 - f, height_at(uv, lod_h));
            int nl = live ? sample_count(l.z, l.xy / max(l.z, 1e-6) * P.height_scale, lod_h) : 0;
            vis = mix(shadow_visibility(uv, h0, l, nl, lod_h, has(F_SHADOW_SOFT)), 1.0, fade);
        }
        // --silhouette: a ray that leaves the quad's texture range before its hit is a miss.
        // (Written as background: the host fills only pixels off the quad.)
        if (has(F_SILHOUETTE)
            && (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(P.tiling))))) {
            // (with --background environment the host drew this pixel before the submit)
            if ((P.flags & F_HOST_BACKGROUND) == 0) pixels[idx] = packUnorm4x8(vec4(P.background, 1.0));
            if (has(F_AUX)) aux[idx] = vec4(0.0);
            if (has(F_RADIANCE)) radiance[idx] = vec4(0.0);
            return;
        }
    }

    float lod_c = has(F_SHARED_LOD) ? lod_h : ok ? lod_for(dx, dy, P.color_size) : P.max_lod;
    vec3 albedo = color_at(uv, lod_c);
    vec3 ns = vec3(0.0, 0.0, 1.0);
    if (has(F_BUMP)) {
        float lod_n = has(F_SHARED_LOD) ? lod_h : ok ? lod_for(dx, dy, P.normal_size) : P.max_lod;
        ns = normal_at(uv, lod_n);
    }
    vec3 c;
    if (has(F_PBR)) {
        float lod_o = has(F_SHARED_LOD) ? lod_h : ok ? lod_for(dx, dy, P.orm_size) : P.max_lod;
        // the quad's tangent frame in world space: T = +x, B = +z, N = +y
        mat3 tbn = mat3(vec3(1.0, 0.0, 0.0), vec3(0.0, 0.0, 1.0), vec3(0.0, 1.0, 0.0));
        vec4 orm = orm_at(uv, lod_o);  // (A: the relief's visibility of the environment)
        float sky = has(F_ENV_OCCLUSION) ? orm.a : 1.0;
        c = shade_pbr(albedo, orm.rgb, ns, P.light, e, vis, tbn, sky);
        if (has(F_PASSES)) store_passes(idx, albedo, ns, tbn, orm.r, sky);
    } else {
        c = shade(albedo, ns, P.light, e, vis);
        if (has(F_PASSES)) store_passes(idx, albedo, ns.xzy, mat3(1.0), 1.0, 1.0);
    }
    store_pixel(idx, c);
    if (has(F_AUX)) aux[idx] = vec4(uv, f * P.height_scale, 1.0 + float(TAPS));  // w > 0: a hit
}

// PIXELS pixels per invocation, side by side in one 2x2 quad (segments start at even x), so
// they share the ray differentials and, without a march, the invocation's fixed cost:
// PIXELS = 2 for modes without parallax (the renderer's choice, docs/performance.md).
void main() {
    P = params_block.params;  // before any branch: see params.glsl
    uint start = band_start, count = band_count;
    BAND = float(band_index);
    uint i = gl_LocalInvocationIndex * uint(PIXELS);  // the group's pixel, 0..RENDER_LOCAL-1
    uint k = gl_WorkGroupID.x * (RENDER_LOCAL / SEG_WIDTH) + i / SEG_WIDTH;  // segment
    ivec2 s = ivec2(0, P.height);  // (past the list's end: no pixel)
    if (k < count) s = seg[start + k];
    ivec2 pix = s + ivec2(i % SEG_WIDTH, 0);
    vec2 dx, dy;
    bool ok = quad_differentials(pix, dx, dy);
    shade_pixel(pix, dx, dy, ok);
    if (PIXELS == 2) shade_pixel(pix + ivec2(1, 0), dx, dy, ok);
}
