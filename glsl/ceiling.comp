#version 450
#extension GL_GOOGLE_include_directive : require
// The tap ceiling (vkparallax/bench/ceiling.py): what the device can do at all with the march's
// one kind of work, dependent bilinear taps of the height map. One invocation per pixel of a
// W x H grid (the march's own work-group size), each `taps` taps in a chain: every tap's uv
// depends on the previous tap's height, so no tap can start before the last one ended (as in
// the march, whose next sample depends on the last comparison). The uv walks about one texel
// per tap like a march at a few samples per texel, so the taps stay in cache as the march's do.
// Two textures: the mip chain sampled at `lod` (the general path) and the level-0 view (the
// path of magnified pixels, inlined by lavapipe); the specialization constant LEVEL0 picks one
// (a uniform choice would run both taps: lavapipe executes both sides of a branch).
#include "abi.glsl"
layout(local_size_x = RENDER_LOCAL) in;

layout(std140, set = 0, binding = B_CEILING_PARAMS) uniform CeilingParams { CEILING_PARAMS_MEMBERS } C;  // (abi.glsl, from render/abi.py)
layout(constant_id = SPEC_LEVEL0) const int LEVEL0 = 1;  // 1: the level-0 view, 0: the mip chain at lod
layout(set = 0, binding = B_CEILING_HEIGHT_MAP) uniform sampler2D height_map;
layout(set = 0, binding = B_CEILING_HEIGHT_LEVEL0) uniform sampler2D height_level0;
layout(std430, set = 0, binding = B_CEILING_SINK) writeonly buffer Sink { float sink[]; };

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= uint(C.size.x * C.size.y)) return;
    vec2 pix = vec2(float(i % uint(C.size.x)), float(i / uint(C.size.x)));
    vec2 uv = (pix + 0.5) / vec2(C.size);
    vec2 step = vec2(0.71, 0.43) / C.texels;
    float acc = 0.0;
    for (int k = 0; k < C.taps; ++k) {
        float h = LEVEL0 != 0 ? textureLod(height_level0, uv, 0.0).r
                              : textureLod(height_map, uv, C.lod).r;
        acc += h;
        uv += step * (1.0 + h);  // the next address depends on this tap
    }
    sink[i] = acc;
}
