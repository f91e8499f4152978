// The linear layer search that relief and secant share with pom (spec §3): n equal steps
// from ray height 1 down. Brackets the first hit between the last layer outside (lo, where
// g = h - r < 0) and the first inside (hi, g >= 0). Returns false when no refinement is
// needed: then f is the answer (0: the plane point is inside; 1: no layer hit).
bool layer_search(vec2 uv0, vec2 offset_max, int n, float lod, out float f,
                  out float lo, out float hi, out float g_lo, out float g_hi) {
    float step = 1.0 / float(n);
    vec2 duv = offset_max * step;
    lo = 0.0; hi = 1.0; g_lo = 0.0; g_hi = 0.0;
    float prev_g = height_at(uv0, lod) - 1.0;
    f = 0.0;
    if (prev_g >= 0.0) return false;
    vec2 uv = uv0;
    for (int k = 1; k <= n; ++k) {
        uv += duv;
        float r = 1.0 - float(k) * step;
        float g = height_at(uv, lod) - r;
        if (g >= 0.0) {
            lo = float(k - 1) * step; hi = float(k) * step;
            g_lo = prev_g; g_hi = g;
            return true;
        }
        prev_g = g;
    }
    f = 1.0;
    return false;
}
