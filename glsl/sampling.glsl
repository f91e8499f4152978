#ifndef VKPARALLAX_SAMPLING
#define VKPARALLAX_SAMPLING
#include "params.glsl"
#include "lod.glsl"
// Texture access with an explicit LOD from analytic ray differentials (compute shaders have
// no implicit derivatives). One LOD per texture per pixel: isotropic rho = max(|dx|, |dy|);
// with F_SHARED_LOD (the three maps have one size) one LOD serves all three.
layout(set = 0, binding = B_COLOR_MAP) uniform sampler2D color_map;
layout(set = 0, binding = B_NORMAL_MAP) uniform sampler2D normal_map;
layout(set = 0, binding = B_HEIGHT_MAP) uniform sampler2D height_map;
// Single-level textures of the same maps: `lo` is level b, `hi` level min(b + 1, levels - 1)
// of this dispatch's band b (level 0 and 1 for F_MAG and the general dispatch). On lavapipe
// a texture whose view ends at level 0 is sampled by inlined code, one with mips by a call
// that selects and blends levels lane by lane (docs/performance.md §4): level 0 is a view of
// the mip chain, every other level a one-level copy (a view of level b alone still ends at
// level b). classify.comp sorts the row segments by LOD: F_MAG's (every LOD <= 0) sample
// level 0, where trilinear filtering is bilinear filtering of level 0: the same image;
// F_BAND's (every LOD in [b, b + 1)) blend levels b and b + 1 as lavapipe's trilinear does.
layout(set = 0, binding = B_COLOR_LO) uniform sampler2D color_lo;
layout(set = 0, binding = B_NORMAL_LO) uniform sampler2D normal_lo;
layout(set = 0, binding = B_HEIGHT_LO) uniform sampler2D height_lo;
layout(set = 0, binding = B_COLOR_HI) uniform sampler2D color_hi;
layout(set = 0, binding = B_NORMAL_HI) uniform sampler2D normal_hi;
layout(set = 0, binding = B_HEIGHT_HI) uniform sampler2D height_hi;

float BAND = 0.0;  // F_BAND: this dispatch's band b (render.comp main() sets it)
int TAPS = 0;  // height taps of this pixel's march (F_AUX reports them: the bench's tap ceiling)

// The weight of level b + 1: the LOD's fraction within the band, clamped to it, not
// fract(lod): where classify.comp and this shader round an integer LOD differently, the
// clamp gives the level the band has (continuous) instead of a wrong one.
float band_weight(float lod) {
    return clamp(lod - BAND, 0.0, 1.0);
}

// lavapipe's trilinear blend of two 8-bit bilinear results (lp_bld_sample_aos.c: weight
// trunc(f * 256), lerp rounded to 8 bits as floor((a * (256 - w) + b * w + 128) / 256),
// the 0..255 result times 1/255), so a band gives the general path's texels.
vec4 blend8(vec4 a, vec4 b, float f) {
    float w = floor(f * 256.0);
    vec4 ia = round(a * 255.0), ib = round(b * 255.0);
    return floor((ia * (256.0 - w) + ib * w + 128.0) * (1.0 / 256.0)) * (1.0 / 255.0);
}

float height_at(vec2 uv, float lod) {
    TAPS += 1;
    if (has(F_MAG)) return textureLod(height_lo, uv, 0.0).r;
    if (has(F_BAND)) {
        float a = textureLod(height_lo, uv, 0.0).r, b = textureLod(height_hi, uv, 0.0).r;
        float f = band_weight(lod);
        // (R16: lavapipe filters in float, a + f * (b - a))
        return has(F_HEIGHT16) ? a + f * (b - a) : blend8(vec4(a), vec4(b), f).r;
    }
    return textureLod(height_map, uv, lod).r;
}

vec4 color_tex(vec2 uv, float lod) {
    if (has(F_MAG)) return textureLod(color_lo, uv, 0.0);
    if (has(F_BAND)) {
        vec4 a = textureLod(color_lo, uv, 0.0), b = textureLod(color_hi, uv, 0.0);
        // (RGBA16, a 16-bit colour file: lavapipe filters in float)
        return has(F_COLOR16) ? mix(a, b, band_weight(lod)) : blend8(a, b, band_weight(lod));
    }
    return textureLod(color_map, uv, lod);
}

vec3 color_at(vec2 uv, float lod) {
    return color_tex(uv, lod).rgb;
}

vec3 normal_at(vec2 uv, float lod) {
    vec4 t;
    if (has(F_MAG)) {
        t = textureLod(normal_lo, uv, 0.0);
    } else if (has(F_BAND)) {
        vec4 a = textureLod(normal_lo, uv, 0.0), b = textureLod(normal_hi, uv, 0.0);
        t = blend8(a, b, band_weight(lod));
    } else {
        t = textureLod(normal_map, uv, lod);
    }
    return normalize(t.xyz * 2.0 - 1.0);
}
#endif
