#version 450
#extension GL_GOOGLE_include_directive : require
// The horizons of a height field for environment occlusion (glsl/occlusion.glsl), once per
// height map (vkparallax/render/fields.py caches them beside the cone map). Per texel centre
// and per azimuth k of HORIZON_AZIMUTHS (k * 45 degrees in uv space) the steepest rise
// s_k = max(0, max_m (h(p + t_m d_k) - h(p)) / t_m): height (0..1) per uv unit, along
// t_m = first * growth^m (geometric: a far occluder needs a coarser step for the same angle),
// the height the bilinear patch of march_cells.glsl (the level-0 field the exact hit is
// defined on), repeat addressing (the map tiles). The horizon's elevation at height scale D
// is then atan(D s_k): the slopes do not depend on D, so a new --height costs nothing.
// Written as 8 halves in a uvec4 per texel (packHalf2x16, azimuth 2i in the low half of
// component i / 2 ...). vkparallax/reference/occlusion.py (horizon_slopes) is the numpy twin.
#include "abi.glsl"
#include "cell_words.glsl"
layout(local_size_x = CONE_LOCAL, local_size_y = CONE_LOCAL) in;

layout(std140, set = 0, binding = B_HORIZON_PARAMS) uniform HorizonParams { HORIZON_PARAMS_MEMBERS } C;  // (abi.glsl, from render/abi.py)

layout(std430, set = 0, binding = B_HORIZON_HEIGHT_CELLS) readonly buffer HeightCells { uvec4 cells[]; };
layout(std430, set = 0, binding = B_HORIZON_HORIZONS) writeonly buffer Horizons { uvec4 horizons[]; };

// The bilinear height at texel-centre coordinates q (texel i's centre at i), wrapped.
float height_at(vec2 q) {
    vec2 c = floor(q), f = q - c;
    ivec2 w = ivec2(mod(c, vec2(C.size)));
    vec4 h = cell_corners(cells[w.y * C.size.x + w.x]);
    return mix(mix(h.x, h.y, f.x), mix(h.z, h.w, f.x), f.y);
}

void main() {
    ivec2 id = ivec2(gl_GlobalInvocationID.xy);
    if (id.x >= C.size.x || id.y >= C.size.y) return;
    vec2 q0 = vec2(id);
    vec2 size = vec2(C.size);
    float h0 = height_at(q0);
    float s[8];
    for (int k = 0; k < 8; ++k) {
        float a = float(k) * (3.14159265358979 / 4.0);
        vec2 d = vec2(cos(a), sin(a)) * size;  // texels per uv unit along the azimuth
        float best = 0.0, t = C.first;
        for (int m = 0; m < C.steps; ++m) {
            best = max(best, (height_at(q0 + t * d) - h0) / t);
            t *= C.growth;
        }
        s[k] = best;
    }
    horizons[id.y * C.size.x + id.x] = uvec4(packHalf2x16(vec2(s[0], s[1])),
        packHalf2x16(vec2(s[2], s[3])), packHalf2x16(vec2(s[4], s[5])),
        packHalf2x16(vec2(s[6], s[7])));
}
