#ifndef VKPARALLAX_PBR
#define VKPARALLAX_PBR
#include "params.glsl"
#include "constants.glsl"
#include "sampling.glsl"  // band_weight, blend8: the ORM map's single-level views
#include "outputs.glsl"  // store_pixel's pixels and radiance
#include "occlusion.glsl"  // F_ENV_OCCLUSION: the relief's occlusion of the environment
// --shading pbr (spec §7): the glTF 2.0 metallic-roughness BRDF (Appendix B) for the
// directional light and the environment, and the output of a pixel (display transform,
// packed RGBA8, and with F_RADIANCE the linear radiance). vkparallax/reference/pbr.py is the
// same maths in numpy; docs/pbr.md explains the choices.
//
// Environment: one RGB9E5 (shared-exponent) texture of ENV_LEVELS specular layers (the environment convolved
// with the GGX lobe for roughness k / (levels - 1); layer 0 the source itself at about its
// resolution), each an octahedral map with a one-texel border (vkparallax/environment/prefilter.py); the diffuse term
// (irradiance / pi) a polynomial in the normal, P.env_irr (environment/irradiance.py); the
// split-sum table (A, B, C) over (n.v, roughness) (environment/dfg.py).
layout(set = 0, binding = B_ENV_MAP) uniform sampler2D env_map;
layout(set = 0, binding = B_DFG_LUT) uniform sampler2D dfg_lut;
layout(set = 0, binding = B_ORM_MAP) uniform sampler2D orm_map;  // R occlusion, G roughness, B metal
layout(set = 0, binding = B_ORM_LO) uniform sampler2D orm_lo;  // single levels, as sampling.glsl's
layout(set = 0, binding = B_ORM_HI) uniform sampler2D orm_hi;
// The sRGB curves as polynomial fits, no pow (a log2 and an exp2 per channel on lavapipe):
// vkparallax/tonemap.py's DECODE_POLY (relative error <= 3.7e-4) and ENCODE_POLY (in c^(1/4),
// absolute error <= 3.5e-5), the same coefficients.
vec3 srgb_decode(vec3 c) {
    vec3 p = ((((0.116615877 * c - 0.369002759) * c + 0.7104038) * c + 0.507544816) * c
        + 0.0339232758) * c + 0.000883272442;
    return mix(c * (1.0 / 12.92), p, greaterThan(c, vec3(0.04045)));
}

// No clamp to [0, 1] first: store_pixel's packUnorm4x8 clamps, the fit rises monotonically
// past 1 (its derivative is positive for every t >= 0) and below 0.0031308 (a negative c
// included, whose root is NaN in the lane the select drops) the linear segment is taken.
vec3 srgb_encode(vec3 c) {
    vec3 t = sqrt(sqrt(c));
    vec3 p = (((0.0813289732 * t - 0.335497111) * t + 1.1226759) * t + 0.196138665) * t
        - 0.0646119863;
    return mix(12.92 * c, p, greaterThan(c, vec3(0.0031308)));
}

// Narkowicz's ACES fit (with his 0.6 pre-exposure) and Khronos PBR Neutral: vkparallax/tonemap.py.
vec3 tone_aces(vec3 x) {
    x *= 0.6;
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}

vec3 tone_neutral(vec3 c) {
    const float start = 0.8 - 0.04;
    const float desat = 0.15;
    float x = min(c.r, min(c.g, c.b));
    float offset = x < 0.08 ? x - 6.25 * x * x : 0.04;
    c -= offset;
    float peak = max(c.r, max(c.g, c.b));
    if (peak < start) return c;
    const float d = 1.0 - start;
    float new_peak = 1.0 - d * d / (peak + d - start);
    c *= new_peak / peak;
    float g = 1.0 - 1.0 / (desat * (peak - new_peak) + 1.0);
    return mix(c, vec3(new_peak), g);
}

vec3 display(vec3 c) {
    // the curve is a specialization constant (F_TONE_*):
    // lavapipe would run both curves for every pixel under a uniform branch
    // (without one no max: a negative c stays negative through the positive exposure
    // scale, and srgb_encode's linear segment and the packing make it 0)
    if (!has(F_TONE_ACES) && !has(F_TONE_NEUTRAL)) return srgb_encode(c * P.exposure_scale);
    c = max(c, vec3(0.0)) * P.exposure_scale;
    if (has(F_TONE_ACES)) c = tone_aces(c);
    else c = tone_neutral(c);
    return srgb_encode(c);
}

// Octahedral coordinates in [0, 1]^2 of a direction: (x, z) / (|x| + |y| + |z|), the lower
// hemisphere folded out over the square's corners (prefilter.py's direction_octa).
vec2 octa(vec3 d) {
    vec2 p = d.xz * (1.0 / (abs(d.x) + abs(d.y) + abs(d.z)));
    vec2 f = (1.0 - abs(p.yx)) * (step(0.0, p) * 2.0 - 1.0);
    return d.y < 0.0 ? f : p;  // in [-1, 1]^2
}

// Octahedral p in [-1, 1]^2 of a direction (any length), the direction first turned about +Y
// by --environment-rotation.
vec2 env_octa(vec3 d) {
    return octa(vec3(P.env_cos * d.x + P.env_sin * d.z, d.y, -P.env_sin * d.x + P.env_cos * d.z));
}

// Irradiance / pi at the unit world normal n: environment/irradiance.py's TERMS (y at most
// once: y^2 = 1 - x^2 - z^2), clamped at 0.
vec3 env_irradiance(vec3 n) {
    float x = n.x, y = n.y, z = n.z;
    vec3 e = P.env_irr[0].rgb + x * P.env_irr[1].rgb + z * P.env_irr[2].rgb
        + y * P.env_irr[3].rgb + (x * x) * P.env_irr[4].rgb + (x * z) * P.env_irr[5].rgb
        + (z * z) * P.env_irr[6].rgb + (x * y) * P.env_irr[7].rgb + (y * z) * P.env_irr[8].rgb;
#if ENV_DEGREE >= 4
    float x2 = x * x, z2 = z * z, xz = x * z;
    e += (x2 * x) * P.env_irr[9].rgb + (x2 * z) * P.env_irr[10].rgb
        + (xz * z) * P.env_irr[11].rgb + (z2 * z) * P.env_irr[12].rgb
        + (x2 * y) * P.env_irr[13].rgb + (xz * y) * P.env_irr[14].rgb
        + (z2 * y) * P.env_irr[15].rgb + (x2 * x2) * P.env_irr[16].rgb
        + (x2 * xz) * P.env_irr[17].rgb + (x2 * z2) * P.env_irr[18].rgb
        + (xz * z2) * P.env_irr[19].rgb + (z2 * z2) * P.env_irr[20].rgb
        + (x2 * x * y) * P.env_irr[21].rgb + (x2 * z * y) * P.env_irr[22].rgb
        + (xz * z * y) * P.env_irr[23].rgb + (z2 * z * y) * P.env_irr[24].rgb;
#endif
    return max(e, vec3(0.0));
}

// The layers around the roughness, blended: layer 0 (the mirror, sized from the source HDRI)
// at the texture's top left, layers 1.. side by side below it (prefilter.py's Layout; the
// coordinate of layer k is P.env_rough's moved by (k - 1) env_step, of layer 0 P.env_mirror's).
vec3 env_specular(vec3 d, float rough) {
    float x = rough * (ENV_LEVELS - 1.0);  // (the host's P.env_levels: a constant)
    float k0 = min(floor(x), ENV_LEVELS - 2.0);
    vec2 p = env_octa(d);  // one mapping for both layers
    vec2 one = P.env_rough.zw + p * P.env_rough.xy;
    vec2 a = vec2(one.x + (k0 - 1.0) * P.env_step, one.y);
    // (F_NO_MIRROR: the material keeps every lobe at or above layer 1, so k0 >= 1)
    a = has(F_NO_MIRROR) ? a : k0 < 0.5 ? P.env_mirror.zw + p * P.env_mirror.xy : a;
    vec2 b = vec2(one.x + k0 * P.env_step, one.y);
    return mix(textureLod(env_map, a, 0.0).rgb, textureLod(env_map, b, 0.0).rgb, x - k0);
}

vec3 dfg(float nv, float rough) {
    // texel i holds the value at i / (n - 1)
    // (a product: on llvmpipe a division by a constant is a real one, docs/performance.md §6)
    vec2 c = (vec2(min(nv, 1.0), rough) * (DFG_N - 1.0) + 0.5) * (1.0 / DFG_N);  // (both >= 0)
    return textureLod(dfg_lut, c, 0.0).rgb;
}

// The ORM texel at uv (R occlusion, G roughness, B metallic, and with F_ENV_OCCLUSION A the
// relief's visibility of the environment; a material without the map has a 1x1 white one)
// at its LOD, through the single-level views as sampling.glsl's maps.
vec4 orm_at(vec2 uv, float lod) {
    if (has(F_MAG)) return textureLod(orm_lo, uv, 0.0);
    if (has(F_BAND)) {
        vec4 a = textureLod(orm_lo, uv, 0.0), b = textureLod(orm_hi, uv, 0.0);
        float f = band_weight(lod);
        return has(F_ORM16) ? mix(a, b, f) : blend8(a, b, f);
    }
    return textureLod(orm_map, uv, lod);
}

// Outgoing radiance in tangent space: base colour as stored (sRGB), the ORM texel, shading
// normal ns, unit directions to the light l and to the eye e, the light's visibility `vis`
// (self-shadowing, direct light only), the tangent frame in world space (for the
// environment lookups) and, with F_ENV_OCCLUSION, the relief's visibility of the
// environment `sky` (the ORM texel's alpha; occlusion.glsl). AO scales the environment
// term only.
vec3 shade_pbr(vec3 base_srgb, vec3 orm, vec3 ns, vec3 l, vec3 e, float vis, mat3 tbn,
               float sky) {
    vec3 base = srgb_decode(base_srgb);
    float rough = clamp(orm.g * P.roughness, 0.0, 1.0);
    // (F_DIELECTRIC: metallic is 0 at every texel, f0 and the diffuse colour constants of base)
    float metal = has(F_DIELECTRIC) ? 0.0 : clamp(orm.b * P.metallic, 0.0, 1.0);
    float a = max(rough * rough, ALPHA_MIN);
    float a2 = a * a;
    vec3 f0 = mix(vec3(0.04), base, metal);
    vec3 cdiff = base * (1.0 - metal);
    float nv = max(dot(ns, e), 1e-4);
    // No branches (lavapipe runs both sides of one for every pixel anyway): the direct term
    // is 0 where n.l <= 0 through nl (every factor is finite), and without an environment
    // its texture is a black stand-in and P.env_irr is 0, so the environment term is 0.
    float nl = max(dot(ns, l), 0.0);
    vec3 h = normalize(l + e);
    float nh = max(dot(ns, h), 0.0), vh = max(dot(e, h), 0.0);
    float m = 1.0 - vh, m2 = m * m;
    vec3 F = f0 + (1.0 - f0) * (m2 * m2 * m);
    float q = nh * nh * (a2 - 1.0) + 1.0;
    // D V in one division: a2 / (pi q^2) times 0.5 / (n.l sqrt(...) + n.v sqrt(...))
    float DV = (0.5 / PI) * a2 / (q * q * (nl * sqrt(nv * nv * (1.0 - a2) + a2)
        + nv * sqrt(nl * nl * (1.0 - a2) + a2)));
    // (scalars first: every vec3 product is three on lavapipe)
    vec3 c = (vis * P.light_intensity * nl) * P.light_color
        * (cdiff * ((1.0 - F) * (1.0 / PI)) + F * DV);
    vec3 nw = normalize(tbn * ns), ew = tbn * e;
    vec3 abc = dfg(nv, rough);
    // Frostbite's dominant direction: rough lobes lean from the mirror direction toward the
    // normal (halves the split sum's error on rough metals, docs/pbr.md); not normalised:
    // the octahedral lookup is the same for every positive multiple of a direction
    vec3 r = mix(nw, reflect(-ew, nw), (1.0 - a) * (sqrt(1.0 - a) + a));
    vec3 spec = env_specular(r, rough) * (f0 * abc.x + abc.y);
    vec3 diff = env_irradiance(nw) * cdiff * ((1.0 - f0) * abc.z);
    if (has(F_ENV_OCCLUSION)) {  // occlusion.glsl: the relief hides part of the sky
        spec *= specular_occlusion(sky, nv, a);
        diff *= diffuse_occlusion(sky, cdiff);
    }
    return c + orm.r * P.env_intensity * (spec + diff);
}

// Store pixel idx's colour c: lab writes it clamped (spec §2), pbr through the display
// transform; with F_RADIANCE also c itself (alpha 1 marks a pixel on the surface).
void store_pixel(uint idx, vec3 c) {
    vec3 shown = has(F_PBR) ? display(c) : clamp(c, 0.0, 1.0);
    pixels[idx] = packUnorm4x8(vec4(shown, 1.0));
    if (has(F_RADIANCE)) radiance[idx] = vec4(c, 1.0);
}
#endif
