#ifndef VKPARALLAX_MARCH_SHADOW
#define VKPARALLAX_MARCH_SHADOW
#include "params.glsl"
#include "constants.glsl"
// Self-shadowing: march from the hit toward the light through the height field (Policarpo's
// relief-mapping shadows; soft as in Tatarchuk's POM sample), written once for both kernels.
// The light ray leaves the hit at its height and climbs to the surface (ray height 1) in m
// samples, m = ceil(n * the depth to climb) with n the sample count of spec §3 taken at the
// light's angle (a steep light needs few, a grazing one many; the caller's choice).
//   hard: visibility 0 if any sample's height exceeds the ray's by more than SHADOW_BIAS;
//   soft: 1 - clamp(softening * max_i excess_i * w_i), w_i falling linearly along the light
//         ray: an occluder close to the point casts a sharp shadow, a distant one a soft
//         penumbra (Tatarchuk's weights).
// The visibility in [0, 1] scales diffuse and specular only (spec §2). The includer
// describes its light ray first: a struct LightRay and
//   float light_tap(LightRay r, int i, out float w)  sample i's excess h - r, its weight w
// and #define LIGHT_RAY (march_plane.glsl, shape_march.glsl).
#ifndef LIGHT_RAY
#error "march_shadow.glsl: define LightRay and light_tap (#define LIGHT_RAY) first"
#endif

float light_visibility(LightRay r, int m, bool soft) {
    float occl = 0.0;
    for (int i = 1; i <= m; ++i) {
        float w;
        float excess = light_tap(r, i, w);
        if (soft) {
            occl = max(occl, excess * w);
        } else if (excess > SHADOW_BIAS) {
            return 0.0;
        }
    }
    return soft ? 1.0 - clamp(P.shadow_softening * occl, 0.0, 1.0) : 1.0;
}
#endif
