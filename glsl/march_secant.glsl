// Layer search, then bracketed secant (false-position) refinement with early exit: at most
// `steps` iterations take the secant point of the bracket, stop there if |h - r| <= EPS, else
// replace the end of the same sign. After the last iteration the hit is the secant point of
// the final bracket (steps = 0 is exactly pom). Needs march_layers.glsl.
const float SECANT_EPS = 1.0 / 1024.0;  // height units; vkparallax/reference/secant.py

float march_secant(vec2 uv0, vec2 offset_max, int n, int steps, float lod) {
    float f, lo, hi, g_lo, g_hi;
    if (!layer_search(uv0, offset_max, n, lod, f, lo, hi, g_lo, g_hi)) return f;
    for (int i = 0; i < steps; ++i) {
        float fm = lo + g_lo / (g_lo - g_hi) * (hi - lo);
        float gm = height_at(uv0 + fm * offset_max, lod) - (1.0 - fm);
        if (abs(gm) <= SECANT_EPS) return fm;
        if (gm >= 0.0) { hi = fm; g_hi = gm; } else { lo = fm; g_lo = gm; }
    }
    return lo + g_lo / (g_lo - g_hi) * (hi - lo);
}
