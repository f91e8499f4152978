// The seed's / Zink's parallax occlusion mapping (spec §3): march from ray height 1 down in
// n equal steps; at the first sample whose height >= the ray height, intersect the last two
// samples linearly. Returns the depth fraction f in [0, 1] (depth = f * height_scale).
float march_pom(vec2 uv0, vec2 offset_max, int n, float lod) {
    float step = 1.0 / float(n);
    vec2 duv = offset_max * step;
    float prev_r = 1.0;
    float prev_h = height_at(uv0, lod);
    if (prev_h >= 1.0) return 0.0;
    vec2 uv = uv0;
    for (int k = 1; k <= n; ++k) {
        uv += duv;
        float r = 1.0 - float(k) * step;
        float h = height_at(uv, lod);
        if (h >= r) {
            float d2 = prev_r - prev_h;
            float t = d2 / (d2 + (h - r));
            return (float(k - 1) + t) * step;
        }
        prev_r = r;
        prev_h = h;
    }
    return 1.0;
}
