#ifndef VKPARALLAX_PARAMS
#define VKPARALLAX_PARAMS
// The parameter block shared with Python (vkparallax/render/params.py mirrors it: PARAMS_DTYPE).
// std140; a test checks every member offset against the SPIR-V reflection.
#include "abi.glsl"
// A readonly STORAGE buffer, not a uniform buffer, on purpose: Mesa 22.3's lavapipe inlines
// uniform-buffer values that branch conditions depend on, recompiles the shader at every
// submit and never frees it (native memory +110-420 KB per frame, +1-115 ms per frame;
// docs/performance.md, "The leak"). It never inlines storage-buffer loads. main() copies the
// block into `P` before any branch: llvmpipe loads a storage buffer with one scalar load only
// outside control flow (inside, one lane at a time).
struct Params {
    vec3 eye;           float height_scale;     // height_scale in UV units
    vec3 hom_u;         float tiling;           // homography rows, see camera.glsl
    vec3 hom_v;         float ambient;
    vec3 hom_w;         float diffuse;
    vec3 light;         float specular_strength;  // light: tangent space, normalised
    vec3 background;    float shininess;
    vec2 color_size;    vec2 normal_size;
    vec2 height_size;   float step_size;        float lod_threshold;
    float shadow_softening; float max_lod;      int width;          int height;
    int min_samples;    int max_samples;        int refine_steps;   int flags;
    int mip_levels;     int pad0;               int pad1;           int pad2;  // mip_levels: max-mip levels of the height cells (exact)
    // --shading pbr (glsl/pbr.glsl): light irradiance, roughness/metallic factors, exposure
    // as a factor 2^EV; the environment's intensity, rotation (cos, sin) and specular layers
    // (without an environment its texture is a black stand-in, P.env_irr 0); the ORM map's size, tone curve (0 none, 1 aces, 2 neutral), the
    // step between rough layers in x (not textureSize: a query per pixel costs
    // lavapipe ~15 %); env_irr: irradiance / pi as a polynomial in the world normal
    // (environment/irradiance.py's TERMS, rotation folded in; rgb)
    float light_intensity; float roughness;     float metallic;     float exposure_scale;
    float env_intensity; float env_cos;         float env_sin;      float env_levels;
    vec2 orm_size;      int tonemap;            float env_step;
    vec4 env_irr[ENV_TERMS];
    // where the specular layers are in env_map (environment/prefilter.py's Layout): a
    // layer's coordinate of octahedral p is zw + p xy, env_mirror for layer 0, env_rough for
    // layer 1 (layer k: env_rough's moved by (k - 1) env_step in x); light_color: the
    // directional light's colour, a factor on light_intensity (--light-color, --sun auto)
    vec4 env_mirror;
    vec4 env_rough;
    vec3 light_color;   float pad3;
};
layout(std140, set = 0, binding = 0) readonly buffer ParamsBlock { Params params; } params_block;
Params P;  // = params_block.params, copied first thing in main()

// Feature switches are specialization constants, not uniforms: lavapipe executes both sides
// of every branch under a lane mask, so only code removed at pipeline creation is free.
// (Measured at 1920x1080 on llvmpipe: mode 0 with uniform flags 178 CPU-ms per frame, with
// the same flags as constants 102.) `P.flags` carries the same bits for reference only.
layout(constant_id = SPEC_FLAGS) const int FLAGS = 0;
layout(constant_id = SPEC_METHOD) const int METHOD = 0;

bool has(int f) { return (FLAGS & f) != 0; }
#endif
