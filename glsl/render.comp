#version 450
#extension GL_GOOGLE_include_directive : require
// vkparallax: one invocation per pixel. Cast the camera ray onto the quad, march the height
// field, shade, store RGBA8. 16x16 work groups: measured best on lavapipe (see docs).
layout(local_size_x = 16, local_size_y = 16) in;

#include "params.glsl"
#include "sampling.glsl"
#include "camera.glsl"
#include "march_pom.glsl"
#include "shade.glsl"

layout(set = 0, binding = 4, rgba8) uniform writeonly image2D out_image;
layout(set = 0, binding = 5, rgba32f) uniform writeonly image2D aux_image;

void main() {
    ivec2 pix = ivec2(gl_GlobalInvocationID.xy);
    if (pix.x >= P.width || pix.y >= P.height) return;
    vec2 ij = vec2(pix);
    vec3 dir = pixel_dir(ij);
    vec2 uv0;
    vec3 p;
    bool hit = plane_uv(dir, uv0, p) && all(lessThanEqual(abs(p.xz), vec2(1.0)));
    if (!hit) {
        imageStore(out_image, pix, vec4(P.background, 1.0));
        if (has(F_AUX)) imageStore(aux_image, pix, vec4(0.0, 0.0, 0.0, -1.0));
        return;
    }
    // Ray differentials: where the neighbouring pixels' rays meet the plane.
    vec2 uvx, uvy;
    vec3 px;
    bool okx = plane_uv(pixel_dir(ij + vec2(1.0, 0.0)), uvx, px);
    bool oky = plane_uv(pixel_dir(ij + vec2(0.0, 1.0)), uvy, px);
    float lod_c = P.max_lod, lod_n = P.max_lod, lod_h = P.max_lod;
    if (okx && oky) {
        vec2 dx = uvx - uv0, dy = uvy - uv0;
        lod_c = lod_for(dx, dy, P.color_size);
        lod_n = lod_for(dx, dy, P.normal_size);
        lod_h = lod_for(dx, dy, P.height_size);
    }

    vec3 ew = normalize(P.eye - p);
    vec3 e = vec3(ew.x, ew.z, ew.y);  // tangent space: T = +x, B = +z, N = +y

    float f = 0.0;
    vec2 uv = uv0;
    if (has(F_PARALLAX)) {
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

    vec3 albedo = textureLod(color_map, uv, lod_c).rgb;
    vec3 ns = vec3(0.0, 0.0, 1.0);
    if (has(F_BUMP)) ns = normalize(textureLod(normal_map, uv, lod_n).xyz * 2.0 - 1.0);
    vec3 c = shade(albedo, ns, P.light, e);
    imageStore(out_image, pix, vec4(clamp(c, 0.0, 1.0), 1.0));
    if (has(F_AUX)) imageStore(aux_image, pix, vec4(uv, f * P.height_scale, 1.0));
}
