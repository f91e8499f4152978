#ifndef VKPARALLAX_CELL_WORDS
#define VKPARALLAX_CELL_WORDS
#include "abi.glsl"
// One cell of the height field, as every kernel that reads the cells decodes it. Its words
// are abi.glsl's CELL_* (generated from vkparallax/render/abi.py CELL_DTYPE, which
// render/fields.py writes): the four 16-bit corners, the cone ratio, the top.

vec4 cell_corners(uvec4 c) {  // (h00, h10, h01, h11)
    uint a = c.CELL_CORNERS_TOP, b = c.CELL_CORNERS_BOTTOM;
    return vec4(uvec4(a & 0xffffu, a >> 16, b & 0xffffu, b >> 16)) / 65535.0;
}

float cell_top(uvec4 c) { return uintBitsToFloat(c.CELL_TOP); }

float cell_cone(uvec4 c) { return uintBitsToFloat(c.CELL_CONE); }
#endif
