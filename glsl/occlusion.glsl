#ifndef VKPARALLAX_OCCLUSION
#define VKPARALLAX_OCCLUSION
// Environment occlusion from the height field (spec §7.4, docs/pbr.md "Environment
// occlusion"): what the relief's visibility of the sky does to the environment's diffuse
// and specular terms. Included by pbr.glsl (so by render.comp and shape.comp);
// vkparallax/reference/pbr.py applies the same factors.
//
// The visibility v itself (the cosine-weighted fraction of the hemisphere above the
// horizons, 1: the whole sky) is the alpha of the ORM texel the shading fetches anyway
// (vkparallax/textures/occlusion.py writes it there, with mips, from the horizons of
// glsl/horizon.comp and the height scale): no fetch of its own, which on lavapipe would
// cost every lane (measured: 7 % of a 1080p pbr frame for one nearest texel).

// The diffuse term's factor: v with Jimenez et al. 2016's multi-bounce fit (the light the
// crevice's walls pass on, a cubic in v per channel of the diffuse albedo), never above 1
// (so v = 1 gives exactly 1). The cubic ((a v + b) v + c) v, its coefficients linear in the
// albedo, is albedo * s(v) + t(v): two cubics in the scalar v, one multiply-add a channel.
vec3 diffuse_occlusion(float v, vec3 albedo) {
    float s = ((2.0404 * v - 4.7951) * v + 2.7552) * v;
    float t = ((-0.3324 * v + 0.6417) * v + 0.6903) * v;
    return max(vec3(v), min(albedo * s + t, vec3(1.0)));
}

// The specular term's factor: Lagarde and de Rousiers 2014 (Moving Frostbite to PBR,
// §4.10.2) from v, n.v and the GGX alpha: a smooth lobe facing out of the crevice stays
// seen unless v is low; a grazing or rough one is hidden sooner. 1 where v = 1.
float specular_occlusion(float v, float nv, float alpha) {
    return clamp(pow(nv + v, exp2(-16.0 * alpha - 1.0)) - 1.0 + v, 0.0, 1.0);
}
#endif
