#ifndef VKPARALLAX_MARCH_PLANE
#define VKPARALLAX_MARCH_PLANE
#include "params.glsl"
#include "sampling.glsl"
// The quad's rays for march.glsl and march_shadow.glsl (spec §3): in tangent space the eye
// ray enters the height field's box at the plane point uv0 (ray height 1) and reaches the
// floor (ray height 0) at uv0 + offset_max; its parameter is the depth fraction f (depth =
// f * height_scale, uv = uv0 + f * offset_max). The layers are n equal steps in f, the uv
// advanced by one step per sample (the seed's march, step for step as
// vkparallax/reference/pom.py emulates it); a march always ends on the floor (f = 1).
struct MarchRay {
    int n;
    float s_in, s_floor, s_out, s_depth;
    vec2 uv0, offset_max, duv, uv;
    float step, lod;
};
#define MARCH_RAY

MarchRay plane_ray(vec2 uv0, vec2 offset_max, float ez, int n, float lod) {
    MarchRay r;
    r.n = n;
    r.s_in = 0.0; r.s_floor = 1.0; r.s_out = 1.0;
    r.s_depth = ez;  // offset limiting: f = ez * (1 - h0), the 1 / ez of plain parallax dropped
    r.uv0 = uv0; r.offset_max = offset_max;
    r.step = 1.0 / float(n);
    r.duv = offset_max * r.step;
    r.uv = uv0;
    r.lod = lod;
    return r;
}

float ray_tap0(inout MarchRay r) {
    return height_at(r.uv0, r.lod) - 1.0;
}

float ray_tap(inout MarchRay r, int k) {
    r.uv += r.duv;
    return height_at(r.uv, r.lod) - (1.0 - float(k) * r.step);
}

void ray_layer(MarchRay r, int k, out float lo, out float hi) {
    lo = float(k - 1) * r.step; hi = float(k) * r.step;
}

float ray_split(MarchRay r, int k, float lo, float hi, float w) {
    return (float(k - 1) + w) * r.step;
}

float ray_g(MarchRay r, float f) {
    return height_at(r.uv0 + f * r.offset_max, r.lod) - (1.0 - f);
}

float ray_h0(MarchRay r) {
    return height_at(r.uv0, r.lod);
}

#include "march.glsl"
#endif
