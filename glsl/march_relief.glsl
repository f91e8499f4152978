// Relief mapping's search (Policarpo, Oliveira & Comba 2005): the layer search brackets the
// first hit, then `steps` bisections keep the bracket around the crossing. The hit is the
// final hi, the deepest-known point still inside (Policarpo's best_depth): never in the air
// above the sampled surface. Needs march_layers.glsl.
float march_relief(vec2 uv0, vec2 offset_max, int n, int steps, float lod) {
    float f, lo, hi, g_lo, g_hi;
    if (!layer_search(uv0, offset_max, n, lod, f, lo, hi, g_lo, g_hi)) return f;
    for (int i = 0; i < steps; ++i) {
        float mid = 0.5 * (lo + hi);
        if (height_at(uv0 + mid * offset_max, lod) >= 1.0 - mid) hi = mid; else lo = mid;
    }
    return hi;
}
