#ifndef VKPARALLAX_SHADOW_PLANE
#define VKPARALLAX_SHADOW_PLANE
#include "params.glsl"
#include "sampling.glsl"
// The light ray from the hit at uv (height h0) toward the tangent-space light l: uv moves
// by l.xy / l.z * height_scale per unit of height climbed; sample i is t = i * dt higher,
// weighted 1 - t.
struct LightRay {
    vec2 uv, duv;
    float h0, dt, lod;
};
#define LIGHT_RAY

float light_tap(LightRay r, int i, out float w) {
    float t = float(i) * r.dt;
    w = 1.0 - t;
    return height_at(r.uv + t * r.duv, r.lod) - (r.h0 + t);
}
#include "march_shadow.glsl"

// The light's visibility at the hit uv (height h0) for the tangent-space light l with the
// light's sample count n: the light ray climbs 1 - h0 in m = ceil(n * (1 - h0)) samples.
float shadow_visibility(vec2 uv, float h0, vec3 l, int n, float lod, bool soft) {
    if (l.z <= 0.0) return 0.0;  // light below the horizon: the whole surface is in shadow
    LightRay r;
    r.uv = uv;
    r.duv = l.xy / l.z * P.height_scale;  // uv shift per unit of height climbed
    r.h0 = h0;
    r.lod = lod;
    float span = 1.0 - h0;
    int m = int(ceil(float(n) * span));
    r.dt = span / float(max(m, 1));
    return light_visibility(r, m, soft);
}
#endif
