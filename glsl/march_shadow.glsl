// Self-shadowing: march from the hit toward the light through the height field (Policarpo's
// relief-mapping shadows; soft as in Tatarchuk's POM sample). The light ray leaves the hit at
// height h0 and climbs to the polygon (height 1) while its uv moves by l.xy / l.z *
// height_scale per unit of height; m samples, m = ceil(n * (1 - h0)) with n the sample count
// of spec §3 taken at the light's angle (a steep light needs few, a grazing one many).
//   hard: visibility 0 if any sample's height exceeds the ray's by more than SHADOW_BIAS;
//   soft: 1 - clamp(softening * max_i (h_i - r_i) * (1 - t_i)), t_i the height climbed so
//         far: an occluder close to the point casts a sharp shadow, a distant one a soft
//         penumbra (Tatarchuk's weights, which fall linearly along the light ray).
// Returns the visibility in [0, 1]; it scales diffuse and specular only (spec §2).
const float SHADOW_BIAS = 1.0 / 255.0;  // one 8-bit height step: no self-shadow acne

float shadow_visibility(vec2 uv, float h0, vec3 l, int n, float lod, bool soft) {
    if (l.z <= 0.0) return 0.0;  // light below the horizon: the whole surface is in shadow
    vec2 duv = l.xy / l.z * P.height_scale;  // uv shift per unit of height climbed
    float span = 1.0 - h0;
    int m = int(ceil(float(n) * span));
    float dt = span / float(max(m, 1));
    float occl = 0.0;
    for (int i = 1; i <= m; ++i) {
        float t = float(i) * dt;
        float excess = height_at(uv + t * duv, lod) - (h0 + t);
        if (soft) {
            occl = max(occl, excess * (1.0 - t));
        } else if (excess > SHADOW_BIAS) {
            return 0.0;
        }
    }
    return soft ? 1.0 - clamp(P.shadow_softening * occl, 0.0, 1.0) : 1.0;
}
