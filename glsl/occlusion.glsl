// Environment occlusion from the height field (spec §7.4, docs/pbr.md "Environment
// occlusion"): how much of the sky a point of the relief sees, and what that does to the
// environment's diffuse and specular terms. Included by pbr.glsl (so by render.comp and
// shape.comp); vkparallax/reference/occlusion.py is the same model in numpy.
//
// horizons[]: per height-map texel the steepest rise s_k in 8 azimuths (height per uv unit,
// 8 halves in a uvec4; glsl/horizon.comp, once per height map). At height scale D the
// horizon in azimuth k stands atan(D s_k) above the tangent plane, and the cosine-weighted
// fraction of the hemisphere above it is cos^2 = 1 / (1 + (D s_k)^2): the visibility is
// their mean. One 16-byte load a pixel (the texel under uv, no filtering), no atan or sqrt.
layout(std430, set = 0, binding = 24) readonly buffer Horizons { uvec4 horizons[]; };

// The cosine-weighted visibility of the environment at uv (1: the whole hemisphere).
float env_visibility(vec2 uv) {
    // fract: the map repeats; the product can round up to the size itself
    ivec2 t = min(ivec2(fract(uv) * P.height_size), ivec2(P.height_size) - 1);
    uvec4 w = horizons[t.y * int(P.height_size.x) + t.x];
    vec4 a = vec4(unpackHalf2x16(w.x), unpackHalf2x16(w.y));
    vec4 b = vec4(unpackHalf2x16(w.z), unpackHalf2x16(w.w));
    float d2 = P.height_scale * P.height_scale;
    vec4 v = 1.0 / (1.0 + d2 * (a * a)) + 1.0 / (1.0 + d2 * (b * b));
    return dot(v, vec4(0.125));
}

// The diffuse term's factor: visibility v with Jimenez et al. 2016's multi-bounce fit (the
// light the crevice's walls pass on, a cubic in v per channel of the diffuse albedo),
// never above 1 (so v = 1 gives exactly 1).
vec3 diffuse_occlusion(float v, vec3 albedo) {
    vec3 a = 2.0404 * albedo - 0.3324;
    vec3 b = -4.7951 * albedo + 0.6417;
    vec3 c = 2.7552 * albedo + 0.6903;
    return max(vec3(v), min(((v * a + b) * v + c) * v, vec3(1.0)));
}

// The specular term's factor: Lagarde and de Rousiers 2014 (Moving Frostbite to PBR,
// eq. 7.5) from the visibility, n.v and the GGX alpha: a smooth lobe near the normal is
// seen unless v is low; a grazing one is hidden sooner. 1 where v = 1.
float specular_occlusion(float v, float nv, float alpha) {
    return clamp(pow(nv + v, exp2(-16.0 * alpha - 1.0)) - 1.0 + v, 0.0, 1.0);
}
