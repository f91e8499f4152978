#version 450
#extension GL_GOOGLE_include_directive : require
// vkparallax: one invocation per pixel. The host lists the tiles that the quad covers (rows of
// pixels whose rays can meet it) and clears the image to the background first, so pixels off
// the quad cost nothing: lavapipe runs every line of a shader for every lane, an early return
// saves nothing. Each work group is one tile; the tile shape is a specialization constant, and
// so are the feature flags and the marching method (dead code is removed before the JIT).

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

layout(local_size_x_id = SPEC_TILE_W, local_size_y_id = SPEC_TILE_H) in;

layout(set = 0, binding = 4, rgba8) uniform writeonly image2D out_image;
layout(set = 0, binding = 5, rgba32f) uniform writeonly image2D aux_image;
layout(std430, set = 0, binding = 6) readonly buffer Tiles { ivec2 tile_origin[]; };

// SPEC §3's sample count for a ray at cos_angle to the normal that shifts uv by `offset`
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

void main() {
    P = params_block.params;  // before any branch: see params.glsl
    ivec2 pix = tile_origin[gl_WorkGroupID.x] + ivec2(gl_LocalInvocationID.xy);
    vec2 xy = vec2(pix) + 0.5;
    vec2 uv0;
    bool hit = plane_uv(xy, uv0) && all(greaterThanEqual(uv0, vec2(0.0)))
        && all(lessThanEqual(uv0, vec2(P.tiling))) && pix.x < P.width && pix.y < P.height;
    if (!hit) return;  // the background was cleared in

    // Ray differentials: where the neighbouring pixels' rays meet the plane.
    vec2 uvx, uvy;
    bool okx = plane_uv(xy + vec2(1.0, 0.0), uvx);
    bool oky = plane_uv(xy + vec2(0.0, 1.0), uvy);
    vec2 dx = uvx - uv0, dy = uvy - uv0;
    bool ok = okx && oky;

    vec3 ew = normalize(P.eye - plane_point(uv0));
    vec3 e = vec3(ew.x, ew.z, ew.y);  // tangent space: T = +x, B = +z, N = +y

    float f = 0.0;
    vec2 uv = uv0;
    float vis = 1.0;
    if (has(F_PARALLAX)) {
        float lod_h = ok ? lod_for(dx, dy, P.height_size) : P.max_lod;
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
        if (has(F_SILHOUETTE)
            && (any(lessThan(uv, vec2(0.0))) || any(greaterThan(uv, vec2(P.tiling))))) return;
    }

    float lod_c = ok ? lod_for(dx, dy, P.color_size) : P.max_lod;
    vec3 albedo = textureLod(color_map, uv, lod_c).rgb;
    vec3 ns = vec3(0.0, 0.0, 1.0);
    if (has(F_BUMP)) {
        float lod_n = ok ? lod_for(dx, dy, P.normal_size) : P.max_lod;
        ns = normalize(textureLod(normal_map, uv, lod_n).xyz * 2.0 - 1.0);
    }
    vec3 c = shade(albedo, ns, P.light, e, vis);
    imageStore(out_image, pix, vec4(clamp(c, 0.0, 1.0), 1.0));
    if (has(F_AUX)) imageStore(aux_image, pix, vec4(uv, f * P.height_scale, 1.0));
}
