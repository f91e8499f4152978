#ifndef VKPARALLAX_SURFACE
#define VKPARALLAX_SURFACE
#include "params.glsl"
#include "outputs.glsl"
#include "sampling.glsl"
#include "shade.glsl"
#include "pbr.glsl"
#include "passes.glsl"
// The surface stage both kernels end in (render.comp for the quad, shape.comp for the
// shapes): where the eye ray met the displaced surface it picks each map's LOD from the ray
// differentials, fetches the albedo, the bump normal and (pbr) the ORM texel, shades (lab:
// shade.glsl, pbr: pbr.glsl) and stores the pixel, its passes and its aux record. A ray that
// misses the displaced surface is stored by store_miss.

// A hit as the kernel found it.
struct SurfaceHit {
    vec2 uv;      // where the maps are read
    mat3 tbn;     // the tangent frame at the hit in world space (T, B, N)
    vec3 e, l;    // unit directions to the eye and to the light in that frame
    float vis;    // the light's visibility from the self-shadowing march (1 without)
    float lod_h;  // the height map's LOD (with F_SHARED_LOD every map's)
    bool ok;      // dx and dy are valid (else every map is read at P.max_lod)
    vec2 dx, dy;  // the uv steps to the next pixel right and down (ray differentials)
    vec4 aux;     // F_AUX's record: uv, depth, w > 0 (outputs.glsl)
};

// The LOD of a map of `size` at the hit.
float surface_lod(SurfaceHit h, vec2 size) {
    return has(F_SHARED_LOD) ? h.lod_h : h.ok ? lod_for(h.dx, h.dy, size) : P.max_lod;
}

// Shade hit h and store pixel idx (its colour, and with the flags its radiance, passes, aux).
void shade_surface(uint idx, SurfaceHit h) {
    vec3 albedo = color_at(h.uv, surface_lod(h, P.color_size));
    vec3 ns = vec3(0.0, 0.0, 1.0);
    if (has(F_BUMP)) ns = normal_at(h.uv, surface_lod(h, P.normal_size));
    vec3 c;
    if (has(F_PBR)) {  // the environment is looked up in world space: through tbn
        vec4 orm = orm_at(h.uv, surface_lod(h, P.orm_size));  // (A: the relief's sky visibility)
        float sky = has(F_ENV_OCCLUSION) ? orm.a : 1.0;
        c = shade_pbr(albedo, orm.rgb, ns, h.l, h.e, h.vis, h.tbn, sky);
        if (has(F_PASSES)) store_passes(idx, albedo, ns, h.tbn, orm.r, sky);
    } else {
        c = shade(albedo, ns, h.l, h.e, h.vis);
        if (has(F_PASSES)) store_passes(idx, albedo, ns, h.tbn, 1.0, 1.0);
    }
    store_pixel(idx, c);
    if (has(F_AUX)) aux[idx] = h.aux;
}

// Pixel idx as a miss: the background colour (unless the host drew the environment there
// before the submit, F_HOST_BACKGROUND), aux 0, radiance alpha 0. (The host's fill wrote the
// same into the pixels off the surface's screen area; this is for rays that reach the
// surface's bounds and miss the displaced surface.)
void store_miss(uint idx) {
    if ((P.flags & F_HOST_BACKGROUND) == 0) pixels[idx] = packUnorm4x8(vec4(P.background, 1.0));
    if (has(F_AUX)) aux[idx] = vec4(0.0);
    if (has(F_RADIANCE)) radiance[idx] = vec4(0.0);
}
#endif
