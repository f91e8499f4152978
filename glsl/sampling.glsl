// Texture access with an explicit LOD from analytic ray differentials (compute shaders have
// no implicit derivatives). One LOD per texture per pixel: isotropic rho = max(|dx|, |dy|);
// with F_SHARED_LOD (the three maps have one size) one LOD serves all three.
layout(set = 0, binding = 1) uniform sampler2D color_map;
layout(set = 0, binding = 2) uniform sampler2D normal_map;
layout(set = 0, binding = 3) uniform sampler2D height_map;
// Level 0 alone of the same three images (image views of one mip level). On lavapipe a
// texture without mips is sampled by inlined code, one with mips by a call that selects and
// blends levels lane by lane (docs/performance.md). The host dispatches the row segments
// whose every pixel is magnified (LOD <= 0 for all three maps) with F_MAG: there trilinear
// filtering is bilinear filtering of level 0, so the image is the same.
layout(set = 0, binding = 9) uniform sampler2D color_l0;
layout(set = 0, binding = 10) uniform sampler2D normal_l0;
layout(set = 0, binding = 11) uniform sampler2D height_l0;

#include "lod.glsl"

float height_at(vec2 uv, float lod) {
    return has(F_MAG) ? textureLod(height_l0, uv, 0.0).r : textureLod(height_map, uv, lod).r;
}

vec3 color_at(vec2 uv, float lod) {
    return has(F_MAG) ? textureLod(color_l0, uv, 0.0).rgb : textureLod(color_map, uv, lod).rgb;
}

vec3 normal_at(vec2 uv, float lod) {
    vec4 t = has(F_MAG) ? textureLod(normal_l0, uv, 0.0) : textureLod(normal_map, uv, lod);
    return normalize(t.xyz * 2.0 - 1.0);
}
