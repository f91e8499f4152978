#ifndef VKPARALLAX_PASSES
#define VKPARALLAX_PASSES
#include "params.glsl"
#include "outputs.glsl"
#include "pbr.glsl"  // srgb_decode
// --passes (docs/spec.md §7.7): with F_PASSES the shading also writes what it used at the hit
// into Passes, two vec4 per pixel: (linear base colour, AO) and (world-space shading normal,
// the environment's visibility). The depth and the coverage are the aux buffer's (F_PASSES
// comes with F_AUX: Renderer.render_hits asks for both): the host masks this buffer with it,
// so a miss writes nothing here.
// vkparallax/reference/passes.py is the same in numpy. (The buffer: outputs.glsl.)

// Pixel idx's passes: the colour texel as the shading takes it (pbr decodes sRGB, lab uses
// it as is), the tangent-space shading normal ns in the world frame tbn, the ORM texel's AO
// (1 under lab: it shades without one) and the environment-occlusion visibility `sky`.
void store_passes(uint idx, vec3 albedo, vec3 ns, mat3 tbn, float ao, float sky) {
    vec3 base = has(F_PBR) ? srgb_decode(albedo) : albedo;
    passes[2u * idx] = vec4(base, ao);
    passes[2u * idx + 1u] = vec4(normalize(tbn * ns), sky);
}
#endif
