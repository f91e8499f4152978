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
#include "march_plane.glsl"  // pom, offset, steep, relief, secant (march.glsl)
#include "march_cone.glsl"
#include "march_exact.glsl"
#include "shadow_plane.glsl"
#include "surface.glsl"

layout(local_size_x_id = SPEC_LOCAL) in;  // RENDER_LOCAL / PIXELS
layout(constant_id = SPEC_PIXELS) const int PIXELS = 1;

// The dispatch lists of glsl/classify.comp, one after the other in seg[]; this dispatch's
// own record (its category's band, start and count) is bound at its offset in the records.
layout(std430, set = 0, binding = B_LISTS) readonly buffer Lists { ivec2 seg[]; };
layout(std430, set = 0, binding = B_BAND) readonly buffer Band { RECORD_MEMBERS } band;  // (abi.glsl)

// The method's hit as a depth fraction f (depth = f * height_scale); n = 0 or live = false:
// no march (the pixel is past the LOD threshold).
float march(vec2 uv0, vec2 offset_max, float ez, int n, float lod, bool live) {
    if (METHOD == M_CONE) return march_cone(uv0, offset_max, live);
    if (METHOD == M_EXACT) return march_exact(uv0, offset_max, P.mip_levels, live);
    MarchRay r = plane_ray(uv0, offset_max, ez, n, lod);
    return march_ray(r);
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
        int n = live ? sample_count(e.z, length(offset_max * P.height_size), lod_h) : 0;
        f = march(uv0, offset_max, e.z, n, lod_h, live) * (1.0 - fade);
        uv = uv0 + f * offset_max;
        if (has(F_SHADOW_HARD) || has(F_SHADOW_SOFT)) {
            vec3 l = P.light;
            float h0 = max(1.0 - f, height_at(uv, lod_h));
            vec2 l_offset = l.xy / max(l.z, 1e-6) * P.height_scale;
            int nl = live ? sample_count(l.z, length(l_offset * P.height_size), lod_h) : 0;
            vis = mix(shadow_visibility(uv, h0, l, nl, lod_h, has(F_SHADOW_SOFT)), 1.0, fade);
        }
        // --silhouette: a ray that leaves the quad's texture range before its hit is a miss.
        // (Written as background: the host fills only pixels off the quad.)
        if (has(F_SILHOUETTE)
            && (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(P.tiling))))) {
            store_miss(idx);
            return;
        }
    }

    SurfaceHit h;
    h.uv = uv;
    h.tbn = mat3(vec3(1.0, 0.0, 0.0), vec3(0.0, 0.0, 1.0), vec3(0.0, 1.0, 0.0));  // T, B, N
    h.e = e;
    h.l = P.light;  // (tangent space already)
    h.vis = vis;
    h.lod_h = lod_h;
    h.ok = ok;
    h.dx = dx; h.dy = dy;
    h.aux = vec4(uv, f * P.height_scale, 1.0 + float(TAPS));  // w > 0: a hit
    shade_surface(idx, h);
}

// PIXELS pixels per invocation, side by side in one 2x2 quad (segments start at even x), so
// they share the ray differentials and, without a march, the invocation's fixed cost:
// PIXELS = 2 for modes without parallax (the renderer's choice, docs/performance.md).
void main() {
    P = params_block.params;  // before any branch: see params.glsl
    uint start = band.start, count = band.count;
    BAND = float(band.band);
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
