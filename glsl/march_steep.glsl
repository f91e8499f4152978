// Steep parallax mapping (McGuire & McGuire 2005): pom's n equal layers from ray height 1
// down, no refinement. The hit is the first layer k with h_k >= r_k, f = k / n.
float march_steep(vec2 uv0, vec2 offset_max, int n, float lod) {
    float step = 1.0 / float(n);
    vec2 duv = offset_max * step;
    if (height_at(uv0, lod) >= 1.0) return 0.0;
    vec2 uv = uv0;
    for (int k = 1; k <= n; ++k) {
        uv += duv;
        if (height_at(uv, lod) >= 1.0 - float(k) * step) return float(k) * step;
    }
    return 1.0;
}
