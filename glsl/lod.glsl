#ifndef VKPARALLAX_LOD
#define VKPARALLAX_LOD
// The texture LOD of a pixel from its ray differentials (the uv steps to the next pixel right
// and down, compute shaders have no implicit derivatives): isotropic, rho = max(|dx|, |dy|) in
// texels of a map of `size`. render.comp samples with it, classify.comp sorts segments by it.
float lod_for(vec2 duvdx, vec2 duvdy, vec2 size) {
    vec2 a = duvdx * size;
    vec2 b = duvdy * size;
    return 0.5 * log2(max(dot(a, a), dot(b, b)));
}
#endif
