// Texture access with an explicit LOD from analytic ray differentials (compute shaders have
// no implicit derivatives). One LOD per texture per pixel: isotropic rho = max(|dx|, |dy|).
layout(set = 0, binding = 1) uniform sampler2D color_map;
layout(set = 0, binding = 2) uniform sampler2D normal_map;
layout(set = 0, binding = 3) uniform sampler2D height_map;

float lod_for(vec2 duvdx, vec2 duvdy, vec2 size) {
    vec2 a = duvdx * size;
    vec2 b = duvdy * size;
    return 0.5 * log2(max(dot(a, a), dot(b, b)));
}

float height_at(vec2 uv, float lod) { return textureLod(height_map, uv, lod).r; }
