#version 450
#extension GL_GOOGLE_include_directive : require
// vkparallax: one invocation per pixel. The host lists the tiles that the quad covers (rows of
// pixels whose rays can meet it) and clears the image to the background first, so pixels off
// the quad cost nothing: lavapipe runs every line of a shader for every lane, an early return
// saves nothing. Each work group is one tile; the tile shape is a specialization constant.
layout(local_size_x_id = 2, local_size_y_id = 3) in;

#include "params.glsl"
#include "sampling.glsl"
#include "camera.glsl"
#include "march_pom.glsl"
#include "shade.glsl"

layout(set = 0, binding = 4, rgba8) uniform writeonly image2D out_image;
layout(set = 0, binding = 5, rgba32f) uniform writeonly image2D aux_image;
layout(std430, set = 0, binding = 6) readonly buffer Tiles { ivec2 tile_origin[]; };

void main() {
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
    if (has(F_PARALLAX)) {
        float lod_h = ok ? lod_for(dx, dy, P.height_size) : P.max_lod;
        vec2 offset_max = -e.xy / e.z * P.height_scale;
        int n;
        if (has(F_FIXED_STEP)) {
            n = int(ceil(1.0 / P.step_size - 1e-4));
        } else {
            n = int(floor(mix(float(P.max_samples), float(P.min_samples), e.z) + 0.5));
        }
        n = max(n, 1);
        f = march_pom(uv0, offset_max, n, lod_h);
        uv = uv0 + f * offset_max;
    }

    float lod_c = ok ? lod_for(dx, dy, P.color_size) : P.max_lod;
    vec3 albedo = textureLod(color_map, uv, lod_c).rgb;
    vec3 ns = vec3(0.0, 0.0, 1.0);
    if (has(F_BUMP)) {
        float lod_n = ok ? lod_for(dx, dy, P.normal_size) : P.max_lod;
        ns = normalize(textureLod(normal_map, uv, lod_n).xyz * 2.0 - 1.0);
    }
    vec3 c = shade(albedo, ns, P.light, e);
    imageStore(out_image, pix, vec4(clamp(c, 0.0, 1.0), 1.0));
    if (has(F_AUX)) imageStore(aux_image, pix, vec4(uv, f * P.height_scale, 1.0));
}
